# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% tags=["setup"]
# Colab, Binder or any Jupyter where lsrl_lab is not installed: clone the course and install it, with the
# shipped results (a few minutes, once). Where it is installed, this cell only says which copy runs.
import importlib.util
import os
import subprocess
import sys

REPOSITORY = os.environ.get("LSRL_REPO", "https://github.com/lsrl-lab/lsrl_lab")
CLONE = ["git", "clone", "--depth", "1", REPOSITORY, "lsrl_lab_course"]
INSTALL = [sys.executable, "-m", "pip", "install", "--quiet", "./lsrl_lab_course[course,atari,mujoco]"]
if importlib.util.find_spec("lsrl_lab") is None:
    for command in ([] if os.path.isdir("lsrl_lab_course") else [CLONE]) + [INSTALL]:
        print("$", " ".join(command), flush=True)
        subprocess.run(command, check=True)
    importlib.invalidate_caches()
if "google.colab" in sys.modules:  # Colab draws ipywidgets 8 through its own widget manager
    from google.colab import output
    output.enable_custom_widget_manager()
import lsrl_lab
print(f"lsrl_lab {lsrl_lab.__version__} from {os.path.dirname(lsrl_lab.__file__)}")

# %% [markdown]
# # 06 · From run folders to the paper's tables: RSI two ways, the σ sweep, no-log RSI, t-tests, the findings
#
# Lesson 02 trained Rainbow on GYMIC under the six criteria and printed one RSI table. This lesson
# takes that table apart. It starts from the run folders on disk, rebuilds every number of the
# paper's result tables from them — Table 1 (RSI), appendix C.1 (RSI without the log), appendix C.2
# (RSI for σ_RSI = 0 … 0.9) and the pairwise t-tests of Sec. 5.3 — and shows why the paper's own
# tables are not all on the same scale.
#
# **Objectives.** After this lesson you can
# 1. read run folders back with `load_runs` and turn them into per-run and per-criterion tables
#    with plain Python;
# 2. compute RSI (Eq. 2) with either reference cost Ĉ — the measured cost of the None run, or K env
#    steps after the warm-up — and predict the difference, ln of their ratio;
# 3. explain why the paper's Atari RSIs are not on the same scale as its GYMIC and MuJoCo ones, and
#    reproduce the paper's GYMIC row from its cost ratios;
# 4. run the σ sweep (App. C.2) and the no-log variant (App. C.1) and say what each shows;
# 5. compute and read the Welch t-test p-value matrix on switching costs;
# 6. set the paper's findings against the shipped runs of all three domains, and say where raw
#    game scores and human-normalised ones give Atari's reward test different answers.
#
# **Prerequisites.** Lesson 01 (RSI, Eq. 2); lesson 02 (the GYMIC runs) helps but is not required.
#
# **Run time** (2-core CPU), set by `LSRL_BUDGET`. `smoke` (or `LSRL_SMOKE=1`) and `quick` (the
# default) read the runs this repository ships in `results/gymic/` — the paper's protocol, six
# criteria × 3 seeds, trained once with this library — and, in section 6, the reduced runs of
# `results/mujoco/` and `results/atari/`, and take seconds; the criterion lab at the end
# trains your criterion for one seed under `quick` (about 3–5 min) and only plans it under `smoke`.
# `paper` is an explicit opt-in: it retrains those 18 runs into `runs/lessons-gymic-paper/` (about
# 25 minutes on a 2-core CPU; the cell before training prints an estimate for this machine) and runs
# the lab for all three seeds.
#
# **Library modules used** (read them beside this notebook):
#
# | what | module |
# |---|---|
# | `compare`, `load_runs`, `summarize`, `format_table`, run folders | [`lsrl_lab/runs.py`](../lsrl_lab/runs.py), [`batch.py`](../lsrl_lab/batch.py), [`results.py`](../lsrl_lab/results.py) |
# | `rsi`, `rsi_table`, `sigma_sweep`, `welch_pvalues`, `last_fraction_mean`, `domain_average` | [`lsrl_lab/metrics.py`](../lsrl_lab/metrics.py) |
# | presets and `make_config` | [`lsrl_lab/config.py`](../lsrl_lab/config.py) |
# | criterion labels (None, FIX_n, …) | [`lsrl_lab/plots.py`](../lsrl_lab/plots.py) |

# %% tags=["parameters"]
from lsrl_lab import course

# The budget: LSRL_BUDGET=smoke|quick|paper (LSRL_SMOKE=1 means smoke); quick unless you say otherwise.
BUDGET = course.budget()
LSRL_SMOKE = BUDGET == "smoke"

CRITERIA = ("none", "fix", "policy", "feature", "visitation", "info")
PRESET = "paper"              # the shipped runs' protocol, in every budget
SEEDS = (0, 1, 2)
JOBS = 2                      # runs at a time, when `paper` retrains them
LAB_SEEDS = {"smoke": (), "quick": (0,), "paper": SEEDS}[BUDGET]   # seeds the criterion lab trains
print(f"budget {BUDGET!r}:", "retrains the 18 paper runs (about 25 min on a 2-core CPU)" if BUDGET == "paper"
      else "reads the shipped paper-preset runs in results/gymic (seconds)",
      f"| the criterion lab trains seeds {list(LAB_SEEDS) or 'none (it only plans)'}")

# %%
import json
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import lsrl_lab
from lsrl_lab import metrics, plots
from lsrl_lab.errors import LsrlError

# %matplotlib inline

# %% [markdown]
# ## 1. Run folders
#
# `lsrl_lab.compare` trains each config and writes one folder per run, atomically (built beside the
# target and renamed into place only when complete, so an interrupted run leaves nothing
# half-written). The runs this lesson reads are the shipped ones, `results/gymic/` (trained once with
# `lsrl-lab benchmark --domain gymic --preset paper`; `results/README.md` gives the machine and the
# dates). With the `paper` budget the lesson retrains them into `runs/lessons-gymic-paper/`, lesson
# 02's folder, and loads runs that are already there instead of retraining them.

# %%
configs = [lsrl_lab.make_config(env="gymic", criterion=c, preset=PRESET, seed=s)
           for c in CRITERIA for s in SEEDS]
RUN_DIR = Path("..") / "runs" / "lessons-gymic-paper" if BUDGET == "paper" else \
    lsrl_lab.criterion_lab.shipped_results("gymic")
found = lsrl_lab.runs.load_runs(RUN_DIR) if RUN_DIR.is_dir() else []
if BUDGET != "paper":
    assert all(any(r.config == c for r in found) for c in configs), \
        f"{RUN_DIR} lacks some of the 18 paper runs (results/README.md says how to complete it)"
    print(f"reading the {len(configs)} shipped runs in {RUN_DIR}: {lsrl_lab.reporting.shipped_runs('gymic')[1]}")
elif all(any(r.config == c for r in found) for c in configs):
    print(f"{len(configs)} runs with these configs are already in {RUN_DIR}: loading, not training")
else:
    probe = lsrl_lab.train(lsrl_lab.make_config(env="gymic", criterion="none", preset="smoke", seed=0))
    sps = probe.config.total_steps / probe.wall_time
    steps = sum(c.total_steps for c in configs)
    print(f"a smoke run just ran at {sps:.0f} env steps/s; {len(configs)} runs of {configs[0].total_steps} "
          f"env steps, {JOBS} at a time, should take about {steps / sps / JOBS / 60:.1f} min if {JOBS} cores are "
          "free (longer on a machine shared with other work; a smoke budget also pays process start-up)")
    start = time.perf_counter()
    lsrl_lab.compare(configs, out_dir=RUN_DIR, jobs=JOBS, resume=True)   # keeps finished runs
    print(f"trained in {time.perf_counter() - start:.0f} s")

# %% [markdown]
# What is in a run folder:

# %%
one = sorted(p for p in RUN_DIR.iterdir() if p.is_dir() and not p.name.startswith("."))[0]
print(one.name + "/")
for f in sorted(one.iterdir()):
    print(f"  {f.name:<20} {f.stat().st_size:>8} bytes")
print("\nsummary.json:", (one / "summary.json").read_text())
print("switches.csv, first lines:\n" + "\n".join((one / "switches.csv").read_text().splitlines()[:4]))
print("config.json holds the full config and the versions:", list(json.loads((one / "config.json").read_text())))

# %% [markdown]
# `load_runs(folder)` reads every complete run folder under it back into `RunResult`s (the same
# object `train` returns), sorted by path. Everything below starts from these.

# %%
results = [r for r in lsrl_lab.runs.load_runs(RUN_DIR) if any(r.config == c for c in configs)]
assert len(results) == len(configs)
print(f"{'run':<18} {'cost':>7} {'forced':>6} {'updates':>7} {'R (last 10%)':>12} {'evals':>5} {'wall s':>7}")
for r in sorted(results, key=lambda r: (CRITERIA.index(r.config.criterion), r.config.seed)):
    print(f"{plots.label(r) + ' / seed ' + str(r.config.seed):<18} {r.switching_cost:>7} "
          f"{int(r.switch_forced.sum()):>6} {r.updates:>7} {r.final_reward:>+12.2f} {len(r.eval_curve):>5} "
          f"{r.wall_time:>7.1f}")

# %% [markdown]
# **R and C.** For each run, C is the final switching cost (Eq. 1) and R the mean evaluation return
# over the last 10% of training, `metrics.last_fraction_mean` of the evaluation curve ([protocol §5](../docs/protocol.md)):
# the evaluation points with env step > 0.9 K. Both are then averaged over seeds. By hand, for the
# first run:

# %%
r0 = results[0]
steps, values = r0.eval_curve[:, 0], r0.eval_curve[:, 1]
late = steps > 0.9 * r0.config.total_steps
print(f"{plots.label(r0)} seed {r0.config.seed}: evaluations at env steps {steps.astype(int).tolist()}")
print(f"last 10% (step > {0.9 * r0.config.total_steps:.0f}): {values[late].tolist()} -> mean {values[late].mean():.3f}"
      f" == last_fraction_mean {metrics.last_fraction_mean(steps, values, total_steps=r0.config.total_steps):.3f}")

# %% [markdown]
# Per criterion, `results.summarize` does the averaging and computes RSI; `format_table` prints
# it. Its two RSI columns are the subject of section 2.

# %%
rows = lsrl_lab.results.summarize(results)
print(lsrl_lab.results.format_table(rows))
row = {r["criterion"]: r for r in rows}
table_input = {"gymic": {c: (row[c]["reward"], row[c]["cost"]) for c in CRITERIA}}   # {task: {criterion: (R, C)}}

# %% [markdown]
# ## 2. Which Ĉ? The two conventions of [protocol §1](../docs/protocol.md#the-cost-convention)
#
# Eq. 2 needs the reference cost Ĉ of unconstrained RL. The paper's footnote says it uses Ĉ "instead
# of K since some RL algorithm may not update the policy every timestep" — but its tables do not all
# use the same Ĉ ([protocol §1, the cost convention](../docs/protocol.md#the-cost-convention): from the
# tables' FIX_1000 entries and the authors' released code):
#
# * **GYMIC and MuJoCo: Ĉ counted per env step** (K, after the warm-up);
# * **Atari (the released Rainbow code): Ĉ counted per update**, i.e. the cost a None run actually has.
#
# The library offers both: `reference="none-run"` is the measured cost of the None run (the default;
# the "RSI" column), and "env-steps" is Ĉ = K − warm-up (the "RSI (C=K)" column). Whenever both
# ratios Ĉ/C_J exceed 1, the two RSIs differ by exactly ln(Ĉ_env / Ĉ_run), the same for every
# criterion; where Ĉ_run/C_J ≤ 1 the max(·, 1) clips the first one to 0 and the difference shrinks.

# %%
c_run = row["none"]["cost"]
c_env = float(np.mean([c.total_steps - c.agent.learning_starts for c in configs if c.criterion == "none"]))
shift = np.log(c_env / c_run)
period = configs[0].agent.replay_period
print(f"C_hat (none-run) = {c_run:.1f} switches; C_hat (env-steps) = K - warm-up = {c_env:.0f};"
      f" ratio {c_env / c_run:.3f} (Rainbow updates once per {period} env steps), ln = {shift:.3f}")
by_env = metrics.rsi_table(table_input, reference="none", ref_cost={"gymic": c_env})
print(f"\n{'criterion':<11} {'C':>8} {'RSI none-run':>13} {'RSI env-steps':>14} {'difference':>11}")
for c in CRITERIA:
    a, b = row[c]["rsi"], row[c]["rsi_env_steps"]
    assert abs(b - by_env[c]["average"]) < 1e-12       # summarize and rsi_table agree
    note = "= ln ratio" if abs((b - a) - shift) < 1e-9 else \
        ("reward test failed" if b == 0 else "clipped: C >= C_hat(none-run)")
    print(f"{c:<11} {row[c]['cost']:>8.1f} {a:>13.3f} {b:>14.3f} {b - a:>11.3f}  {note}")

# %% [markdown]
# Note the None and Visitation rows: None scored against itself gets 0 under its own measured cost but
# ln 4 under Ĉ = K − warm-up, and so does any criterion that switches as often as None (on GYMIC,
# Visitation). Under the env-step convention "as bad as unconstrained RL" is not 0.
#
# ### What this does to the paper's tables
#
# The same shift, applied to the paper's numbers. Rainbow updates once per 4 env steps, so a GYMIC or
# Atari RSI moves by ln 4 = 1.39 between the conventions; SAC (MuJoCo) deploys at most once per 50
# env steps under None (50 updates every 50 env steps, App. B.4), so a MuJoCo RSI moves by
# ln 50 = 3.91. The evidence that GYMIC and MuJoCo used per-env-step Ĉ is FIX_1000 itself: it switches
# once per 1000 env steps, and both tables give it exactly Ĉ/C = 1000 (RSI 6.91) — only Ĉ = K gives
# that. With the measured None cost it would have been 250 on GYMIC and 20 on MuJoCo.
#
# First reproduce the paper's GYMIC row of Table 1 from its Ĉ/C ratios (the no-log table of App.
# C.1 *is* Ĉ/C: 15152, 64, 7210, 1, 1000). The paper does not print the rewards; Table 1 (σ = 0.2)
# only needs them within 20% of None's, so all are set to None's here — any such choice gives the
# same row. Then re-express the row with Ĉ counted per update.

# %%
PAPER_RATIOS = {"feature": 15152, "policy": 64, "info": 7210, "visitation": 1, "fix": 1000}   # App. C.1, GYMIC
PAPER_TABLE1 = {"feature": 9.63, "policy": 4.16, "info": 8.88, "visitation": 0.0, "fix": 6.91}
C_HAT = 1_000_000.0            # a notional Ĉ = K env steps; only the ratios matter
R_HAT = 13.0                   # "even a random policy can achieve an average reward of 13"
paper = {"gymic": {"none": (R_HAT, C_HAT), **{c: (R_HAT, C_HAT / k) for c, k in PAPER_RATIOS.items()}}}
paper_log = metrics.rsi_table(paper, reference="none", sigma=0.2)
paper_nolog = metrics.rsi_table(paper, reference="none", sigma=0.2, log=False)
per_update = metrics.rsi_table(paper, reference="none", sigma=0.2, ref_cost={"gymic": C_HAT / period})
SAC_STEPS_PER_SWITCH = 50      # None under SAC: 50 updates every 50 env steps, one deployment
print(f"{'criterion':<11} {'C_hat/C':>8} {'RSI':>6} {'Table 1':>8} {'no-log':>7} {'C.1':>6}"
      f"   {'RSI, C_hat per update':>21}")
for c, k in PAPER_RATIOS.items():
    print(f"{c:<11} {k:>8} {paper_log[c]['average']:>6.2f} {PAPER_TABLE1[c]:>8.2f} {paper_nolog[c]['average']:>7.0f}"
          f" {k:>6}   {per_update[c]['average']:>21.2f}")
    assert abs(paper_log[c]["average"] - PAPER_TABLE1[c]) < 0.005 and np.isclose(paper_nolog[c]["average"], k)
print(f"\nMuJoCo FIX_1000: ln 1000 = {np.log(1000):.2f} as printed; with C_hat = None's measured cost it would be "
      f"ln(1000 / {SAC_STEPS_PER_SWITCH}) = {np.log(1000 / SAC_STEPS_PER_SWITCH):.2f}")

# %% [markdown]
# Every GYMIC entry drops by ln 4 = 1.39 except Visitation, already 0. So "Feature 9.63 on GYMIC vs
# 3.61 on Atari" (Table 1) compares numbers on different scales: put on Atari's per-update scale,
# GYMIC's Feature would be 8.24, and MuJoCo's entries would shrink by up to 3.91. Within a row the
# ranking is unaffected (the shift is the same for every criterion that improves on None), which is
# why the paper's conclusions survive; across rows, compare rankings, not values. A per-task shift
# cannot be undone exactly from Table 1's Atari averages, because each is a mean over 56 games, some
# of which score 0.
#
# ## 3. The σ sweep (App. C.2)
#
# σ_RSI is the tolerated relative reward drop. `metrics.sigma_sweep` recomputes the domain-average RSI
# for σ = 0, 0.1, …, 0.9 (the paper's Table `different_sigma`). On GYMIC the paper's rows are flat
# except at σ = 0, where Feature and Info drop to 0: the indicator is strict (R_J > R̂), so at σ = 0 a
# criterion must *beat* None, and those two were slightly below it. Here is the sweep of this run, with
# both conventions for Ĉ:

# %%
sweep = metrics.sigma_sweep(table_input, reference="none")
sweep_env = metrics.sigma_sweep(table_input, reference="none", ref_cost={"gymic": c_env})
sigmas = list(metrics.DEFAULT_SIGMAS)
print("sigma_RSI   " + " ".join(f"{s:>5.1f}" for s in sigmas))
for c in CRITERIA[1:]:
    print(f"{c:<11} " + " ".join(f"{sweep[c][s]:>5.2f}" for s in sigmas))
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
for ax, sw, name in ((axes[0], sweep, "Ĉ = measured None cost"), (axes[1], sweep_env, "Ĉ = K − warm-up")):
    for c in CRITERIA[1:]:
        ax.plot(sigmas, [sw[c][s] for s in sigmas], "o-", ms=4, color=lsrl_lab.criteria.get(c).color, label=c)
    ax.set(xlabel="σ_RSI", title=f"RSI vs σ_RSI, {name}")
    ax.grid(alpha=0.3)
axes[0].set_ylabel("GYMIC RSI (this run)")
axes[1].legend(fontsize=8, ncol=2)
fig.tight_layout()
plt.show()

# %%
# Which criteria pass the reward test at each sigma, and how far each one's R is from None's.
r_hat = row["none"]["reward"]
for c in CRITERIA[1:]:
    rel = (row[c]["reward"] - r_hat) / abs(r_hat) if r_hat else float("nan")
    zero_at = [s for s in sigmas if sweep[c][s] == 0.0]
    print(f"{c:<11} R - R_hat = {row[c]['reward'] - r_hat:+.2f} ({rel:+.1%} of |R_hat|); RSI is 0 at sigma in "
          f"{zero_at if len(zero_at) < len(sigmas) else 'all'}")

# %% [markdown]
# A criterion's RSI is 0 at σ = 0 whenever its R does not strictly exceed None's — a tie included.
# Above that, on GYMIC the costs decide everything: R hardly moves between criteria, so the sweep is
# flat once σ is larger than the relative reward gaps printed above. (On Atari and MuJoCo, the paper's
# RSI grows with σ, because there rewards do differ.) With preset `smoke` every evaluation may give
# the same +15, so every criterion ties None and the σ = 0 column is 0 throughout.
#
# ## 4. RSI without the log (App. C.1)
#
# The appendix also tried `1[R_J > (1 − sign(R̂)σ) R̂] · max(Ĉ/C_J, 1)`, and rejected it: "these
# numbers have exaggerated the differences among different criteria". `log=False` computes it:

# %%
nolog = metrics.rsi_table(table_input, reference="none", log=False)
nolog_env = metrics.rsi_table(table_input, reference="none", log=False, ref_cost={"gymic": c_env})
print(f"{'criterion':<11} {'no-log, none-run':>17} {'no-log, env-steps':>18} {'log RSI':>8}")
for c in CRITERIA[1:]:
    print(f"{c:<11} {nolog[c]['average']:>17.1f} {nolog_env[c]['average']:>18.1f} {row[c]['rsi']:>8.2f}")
best, worst = max(CRITERIA[1:], key=lambda c: nolog[c]["average"]), min(CRITERIA[1:], key=lambda c: nolog[c]["average"])
print(f"\nno-log: {best} scores {nolog[best]['average'] / max(nolog[worst]['average'], 1e-12):.0f}x {worst}; "
      f"log: {row[best]['rsi']:.2f} vs {row[worst]['rsi']:.2f}")

# %% [markdown]
# Without the log, one criterion that cuts the cost by orders of magnitude dominates every average —
# the paper's GYMIC no-log row spans 1 to 15152. Two more things to see: (i) in the no-log form an
# un-improved criterion scores 1 (not 0) while one that fails the reward test scores 0, so the
# paper's "Visitation 1" says Visitation *passed* the reward test and merely did not improve the cost
# ([`docs/rsi.md`](../docs/rsi.md) works this out); (ii) the convention for Ĉ now multiplies every entry by
# Ĉ_env/Ĉ_run instead of adding a constant.
#
# ## 5. Are the switching costs different? Welch t-tests (Sec. 5.3)
#
# "We apply a t-test for the switching costs among different criteria … over all the experiment
# trials across all the environments and seeds. … For GYMIC, None and Visited is the only pair with no
# significant difference." `metrics.welch_pvalues` runs the two-sided Welch test for every pair, on
# the final switching cost of every run (here: the seeds of the one GYMIC task).

# %%
costs = {c: [r.switching_cost for r in results if r.config.criterion == c] for c in CRITERIA}
names, p = metrics.welch_pvalues(costs)
fig, ax = plt.subplots(figsize=(5.6, 4.6))
im = ax.imshow(p, cmap="viridis_r", vmin=0, vmax=1)
for i in range(len(names)):
    for j in range(len(names)):
        ax.text(j, i, f"{p[i, j]:.2g}", ha="center", va="center", fontsize=8,
                color="white" if p[i, j] > 0.5 else "black", fontweight="bold" if p[i, j] >= 0.05 else None)
ax.set(xticks=range(len(names)), yticks=range(len(names)), xticklabels=names, yticklabels=names,
       title=f"Welch t-test p-values, switching costs\n({len(SEEDS)} seeds per criterion; bold: p ≥ 0.05)")
plt.setp(ax.get_xticklabels(), rotation=45, ha="right")
fig.colorbar(im, ax=ax, shrink=0.8, label="p-value")
fig.tight_layout()
plt.show()
same = [(names[i], names[j]) for i in range(len(names)) for j in range(i + 1, len(names)) if p[i, j] >= 0.05]
print("costs per criterion:", costs)
print("pairs NOT significantly different (p >= 0.05):", same or "none",
      "| paper (GYMIC): only (none, visitation)")

# %% [markdown]
# How to read it. With only a few seeds per criterion the test has little power: a pair can differ by
# a factor of two and still not reach p < 0.05 if the seeds scatter. Some samples have no spread at
# all — None's cost is the number of updates, the same for every seed, and FIX_n's is fixed too. For
# two constant samples the Welch statistic is 0/0; the library defines p = 1 when the constants are
# equal and 0 when they differ (`welch_pvalues` docstring), which is what a t-test "means" there, but
# it is a definition, not a test. In this domain, then, the p-value matrix mostly confirms what the
# cost curves of Fig. 1 already show, and its one interesting cell is None–Visitation.
#
# ## Exercises
#
# 1. **RSI by hand** (`exercises/ex02_rsi`): implement Eq. 2 there; then write its no-log variant
#    yourself (the indicator times max(Ĉ/C, 1); ex02 has no part for it) and check it against
#    `metrics.rsi(..., log=False)` on section 4's table. Recompute the "RSI" and "RSI (C=K)" columns
#    of section 1 from the R and C columns, and check the difference of section 2 against
#    ln(Ĉ_env/Ĉ_run).
# 2. **Which reward?** R is the mean over the last 10% of evaluations. Recompute the table with
#    `metrics.last_fraction_mean(..., fraction=0.3)` on each run's `eval_curve` and `metrics.rsi`. Does
#    any criterion change between passing and failing the reward test?
# 3. **A domain average.** `metrics.rsi_table` takes several tasks. Treat each seed as its own "task"
#    (`{f"seed{s}": {criterion: (R, C)}}`) and compare `domain_average` of the per-seed RSIs with the
#    RSI of the seed-averaged R and C. Which is larger, and why (Jensen's inequality for the log)?
# 4. **Power of the t-test.** How many seeds would a Welch test need to separate Policy from Feature
#    at p < 0.05, given the spread you see? Try `metrics.welch_pvalues` on made-up samples with this
#    run's means and standard deviations.
# 5. **Visitation again** (`exercises/ex03_visitation`): after the exercise, explain in one sentence why
#    Visitation's no-log RSI on GYMIC is 1 and not 0.

# %% [markdown]
# ## 6. The paper's findings, against the shipped runs of all three domains
#
# Everything so far read GYMIC. The repository ships three domains: `results/gymic/` (the paper's
# protocol, complete), and the *reduced* MuJoCo and Atari runs of `results/mujoco/` and `results/atari/`
# (preset `quick`: 100K env or agent steps on two tasks or games, against the paper's 1.5M MuJoCo and
# 3M Atari steps on 6 tasks and 56 games). Every print below names the runs it read, and Table 1
# averages only over tasks that hold every criterion (the `Table 1 leaves out` line names any other).
# `results/README.md` turns these prints into a verdict per finding — holds, does not hold, or cannot
# be judged at this budget — with the reason.
#
# The paper's Table 1 is compared in the convention each of its rows used (section 2): Ĉ = K − warm-up
# for GYMIC and MuJoCo, Ĉ = the None run's cost (per update) for Atari.

# %%
PAPER_ROWS = {"gymic": {"feature": 9.63, "policy": 4.16, "info": 8.88, "visitation": 0.0, "fix": 6.91},
              "atari": {"feature": 3.61, "policy": 2.82, "info": 2.11, "visitation": 1.81, "fix": 3.15},
              "mujoco": {"feature": 8.20, "policy": 3.45, "info": 4.83, "visitation": 1.92, "fix": 6.91}}
PAPER_KEY = {"gymic": "rsi_env_steps", "atari": "rsi", "mujoco": "rsi_env_steps"}
report_dir = Path(tempfile.mkdtemp(prefix="lsrl-06-report-"))
shipped = {}    # domain -> (its shipped runs, their report)
for domain in PAPER_ROWS:
    folder = lsrl_lab.criterion_lab.shipped_results(domain)
    runs = lsrl_lab.runs.load_runs(folder) if folder.is_dir() else []
    try:
        shipped[domain] = (runs, lsrl_lab.report(folder, out=report_dir / domain, figures=False).domains[domain])
    except LsrlError as e:   # no runs yet, or a task whose None runs are still to come
        print(f"{domain}: left out here ({e})")
fig, axes = plt.subplots(1, len(shipped), figsize=(4.2 * len(shipped), 3.6), squeeze=False)
for ax, (domain, (runs, d)) in zip(axes[0], shipped.items()):
    ours = {r["criterion"]: r[PAPER_KEY[domain]] for r in d.rows}
    names = list(PAPER_ROWS[domain])
    x = np.arange(len(names))
    ax.bar(x - 0.2, [PAPER_ROWS[domain][c] for c in names], 0.4, color="0.75", label="paper, Table 1")
    ax.bar(x + 0.2, [ours.get(c, 0.0) for c in names], 0.4, color=[lsrl_lab.criteria.get(c).color for c in names],
           label="these runs")
    for i, c in enumerate(names):
        if c not in ours:   # not yet on a task that holds every criterion
            ax.text(i + 0.2, 0.1, "not yet", rotation=90, ha="center", va="bottom", fontsize=7)
    ax.set(xticks=x, xticklabels=names)
    ax.set_title(f"{domain} ({lsrl_lab.reporting.budget_of(runs, short=True)})", fontsize=9)
    ax.tick_params(axis="x", rotation=45)
    ax.grid(axis="y", alpha=0.3)
    print(f"== {domain} ({d.budget})\n   runs: {lsrl_lab.reporting.coverage(runs)}"
          + (f"\n   Table 1 leaves out, as incomplete: {d.left_out}" if d.left_out else ""))
    print(f"   {'criterion':<11} {'paper':>6} {'these runs':>11}")
    for c in names:
        if c in ours:
            print(f"   {c:<11} {PAPER_ROWS[domain][c]:>6.2f} {ours[c]:>11.2f}")
    missing = [c for c in PAPER_ROWS[domain] if c not in ours]
    if missing:
        print(f"   not shipped yet on a complete task: {', '.join(missing)}")
axes[0][0].set_ylabel("domain-average RSI (σ_RSI = 0.2)")
axes[0][0].legend(fontsize=8)
fig.suptitle("Table 1, the paper's row next to the shipped runs' (same Ĉ convention per domain)")
fig.tight_layout()
plt.show()

# %% [markdown]
# **The text-form ablation.** Each domain also ships an `info-text` row: Info in the paper text's
# form (λ = 1, one Λ_h per timestep, the reference at the last switch; `form="text"`), the runs made
# before the authors' form became the default. It is nearly inert wherever a timestep sees fewer than
# k + 1 = 33 independent ψ: then λ_min(I + Σψψᵀ) = λ exactly, the doubling never comes, nothing is
# deployed, the deployed policy never changes, and so no new ψ direction ever arrives (lesson 03 §3.5
# measures the rank on Pong). On Atari it deployed 0 times, and an RSI that floors the cost at one
# switch then ranks it first although it never learned anything: read that row as "never switched",
# not as "best". On GYMIC's short episodes the same few timesteps are visited thousands of times and
# both forms deploy.

# %%
for domain, (runs, d) in shipped.items():
    ablations = [r for r in d.rows if "-" in r["criterion"]]
    for r in ablations:
        print(f"{domain}: {r['criterion']:<10} RSI {r[PAPER_KEY[domain]]:.2f}, cost {r['cost_vs_reference']:.3g} of None's"
              + ("" if any(x["criterion"] == r["criterion"].partition("-")[0] for x in d.rows)
                 else "  (the authors'-form rerun of this domain is not shipped yet)"))

# %% [markdown]
# Three of the paper's claims can be checked mechanically on any set of runs: which criterion has the
# best RSI (the paper: Feature, in every domain), which has the lowest switching cost (the paper, of
# MuJoCo: Feature), and which pairs of criteria the Welch t-test cannot separate (the paper: only
# None–Visitation on GYMIC, no pair on Atari or MuJoCo).

# %%
for domain, (runs, d) in shipped.items():
    adaptive = [r for r in d.rows if r["criterion"] != "none" and "-" not in r["criterion"]]  # Table 1's five
    if not adaptive:
        print(f"== {domain}: no criterion but None on a complete task yet")
        continue
    top = max(r[PAPER_KEY[domain]] for r in adaptive)
    best = [r["criterion"] for r in adaptive if r[PAPER_KEY[domain]] == top]
    lowest = min(adaptive, key=lambda r: r["cost_vs_reference"])
    print(f"== {domain}: best RSI " + (f"{', '.join(best)} ({top:.2f})" if top > 0 else
                                       "- none of them scores above 0 (the reward test fails or the cost is None's)")
          + f"; lowest cost {lowest['criterion']} ({lowest['cost_vs_reference']:.3g} of None's)")
    if "ttest" in d.tables:
        head, *body = d.tables["ttest"]
        same = [f"{a[0]}–{b}" for i, a in enumerate(body) for j, b in enumerate(head[1:])
                if i < j and float(a[j + 1]) >= 0.05]
        print(f"   pairs with no significant cost difference (p >= 0.05): {', '.join(same) or 'none'}")
    else:
        print("   t-tests: not yet (a criterion has fewer than 2 runs)")

# %% [markdown]
# **Reading the Atari line.** The criterion named best on Atari is not named for learning best: no
# criterion learned Pong at this budget. The cell below prints, per shipped Atari game, each
# criterion's R and switching cost, the reward test's threshold, and the RSI that follows.

# %%
for game, runs in (lsrl_lab.results.group_by_env(shipped["atari"][0]).items() if "atari" in shipped else []):
    by_row = {}
    for r in runs:
        by_row.setdefault(lsrl_lab.results.row_of(r), []).append(r)
    if "none" not in by_row:
        continue
    r_hat = float(np.mean([r.final_reward for r in by_row["none"]]))
    c_hat = float(np.mean([r.switching_cost for r in by_row["none"]]))
    bar = (1 - np.sign(r_hat) * 0.2) * r_hat
    print(f"{game.partition(':')[2]}: None R {r_hat:.2f}, cost {c_hat:,.0f}; the reward test asks R > {bar:.2f}")
    for c, rs in by_row.items():
        R, C = float(np.mean([r.final_reward for r in rs])), float(np.mean([r.switching_cost for r in rs]))
        passes = R > bar
        rsi = np.log(max(c_hat / max(C, 1.0), 1.0)) if passes else 0.0
        print(f"   {c:<11} R {R:>6.2f}  cost {C:>8,.0f}  passes {str(passes):<5}  "
              f"RSI = ln(max({c_hat:,.0f} / max({C:,.0f}, 1), 1)) = {rsi:.2f}")

# %% [markdown]
# Two features of Eq. 2 shape the Atari line, and neither says anything about learning. **The
# reward test is passed trivially on Pong**: at 100K agent steps no criterion wins a point, None
# included, so every run ends at R = −21 and clears the threshold (1 + 0.2)(−21) = −25.2; Pong's RSI
# then ranks costs only (`results/README.md`, "What R can and cannot say at this budget"). **RSI's
# zero-cost floor**: both costs are floored at one switch before the ratio is taken
# ([`docs/rsi.md`](../docs/rsi.md)), so a criterion that never switches scores ln Ĉ, exactly as one
# that switched once. On Pong, Feature deployed 1 time in 100K agent steps and the text-form ablation
# `info-text` never (its deployed network is still the random initialisation), and both score
# ln(22,500 / 1) = 10.02 against None's 22,500 switches; Info in the authors' form switched 426 times
# on Pong and scores ln(22,500 / 426) = 3.97. **Breakout's reward test is real**: Feature's 12 switches
# fail it (R 2.67 against 0.8 × 6.0 = 4.8), so its Breakout RSI is 0 and its mean falls to 5.01, while
# FIX (90 switches, R 6.67) and Info (240, R 6.0) pass; that is why FIX, not Feature, is printed best
# over both games. The ablation `info-text`, which never deployed and whose random network happens to
# score None's 6.0 on Breakout, would top both games at 10.02: a statement about switching behaviour,
# not the paper's finding that Feature keeps reward at a low cost. Each Breakout R is one evaluation of
# 3 games, and the paper's Atari reward
# findings need its 3M agent steps (`results/README.md`).

# %% [markdown]
# ### Raw scores or human-normalised? The Atari reward test
#
# RSI's indicator 1[R_J > (1 − sign(R̂)σ) R̂] is not invariant to a shift of the score, and HNS
# shifts it: s ↦ (s − random)/(human − random), with each game's random and human scores
# (`metrics.human_normalized_score`). On the raw scale the band below None is 20% of None's score;
# on HNS it is 20% of None's distance from random play. The paper does not say which scale its Atari
# RSI used; the library's default is raw (`score="raw"|"hns"`). Both, per game and criterion, on the
# shipped Atari runs, with None's threshold on each scale written in raw points:

# %%
SIGMA = 0.2    # sigma_RSI of Table 1 (report's rows use it too)
atari_runs = shipped["atari"][0] if "atari" in shipped else []
print(f"shipped Atari runs: {lsrl_lab.reporting.coverage(atari_runs) if atari_runs else 'none yet'}")
for game, runs in (lsrl_lab.results.group_by_env(atari_runs) if atari_runs else {}).items():
    name = game.partition(":")[2]
    row = lsrl_lab.results.row_of   # "info" is the authors' form; the text-form ablation is its own row
    raw = {c: float(np.mean([r.final_reward for r in runs if row(r) == c]))
           for c in CRITERIA if any(row(r) == c for r in runs)}
    if "none" not in raw or len(raw) < 2:
        print(f"{name}: only {', '.join(raw)} shipped so far; the comparison needs None and another criterion")
        continue
    scores = {"raw": raw, "hns": {c: float(metrics.human_normalized_score(name, v)) for c, v in raw.items()}}
    threshold = {s: (1 - np.sign(v["none"]) * SIGMA) * v["none"] for s, v in scores.items()}   # Eq. 2's test
    lo, hi = metrics.atari_reference(name)
    print(f"{name}: None's R {raw['none']:.2f}; a criterion passes above {threshold['raw']:.2f} (raw) or above "
          f"{lo + threshold['hns'] * (hi - lo):.2f} raw points (HNS {threshold['hns']:.4f}; random {lo}, human {hi})")
    print(f"{'':<{len(name) + 2}}{'criterion':<11} {'R raw':>7} {'passes raw':>10} {'R in HNS':>9} {'passes HNS':>10}")
    for c in raw:
        print(f"{'':<{len(name) + 2}}{c:<11} {raw[c]:>7.2f} {str(raw[c] > threshold['raw']):>10} "
              f"{scores['hns'][c]:>9.4f} {str(scores['hns'][c] > threshold['hns']):>10}")
if atari_runs:
    for scale in ("raw", "hns"):
        rows_scale = lsrl_lab.report(lsrl_lab.criterion_lab.shipped_results("atari"), out=report_dir / f"atari-{scale}",
                                     score=scale, figures=False).domains["atari"].rows
        print(f"Table 1, Atari, score={scale!r}: " + ", ".join(f"{r['criterion']} {r['rsi']:.2f}" for r in rows_scale))

# %% [markdown]
# None passes its own test (unless its score is exactly 0 on that scale: then the test asks for
# R_J > 0, and None fails it too). Where None plays far above random the two bands are alike; where
# it plays near random — every game at 100K agent steps, Pong losing every point — the HNS band
# shrinks to a fraction of a point while the raw band stays 20% of the score, so a criterion can pass
# on one scale and fail on the other. That is why the scale must be stated beside every Atari RSI.

# %% [markdown]
# ## 7. A seventh criterion: the criterion lab
#
# Everything above is the paper's six criteria. The lab places one of *yours* in the same row without
# retraining the shipped runs: `lsrl_lab.lab(MyCriterion, domain="gymic")` (or `lsrl-lab lab
# my_criterion.py --domain gymic`) registers the class, reads `results/gymic/`, trains your criterion
# at exactly the settings those runs record (preset, budget, agent, seeds) and prints its RSI and rank.
# It refuses, before training, if the shipped runs were made by another library version or with
# settings this library's preset no longer gives. Here is a toy: deploy at the end of every 500th
# episode, a FIX that counts episodes instead of env steps (`criteria/base.py` documents `StepInfo`).
# Replace `decide` with your own rule.

# %%
from dataclasses import dataclass

from lsrl_lab.criteria.base import Criterion, Decision, Threshold


@dataclass
class EveryKEpisodes(Criterion):
    """Deploy at the end of every k-th training episode."""

    name = "every_k_episodes"
    label = "Every-k-episodes"
    order = 6                 # after the paper's six in tables and legends
    color = "#8c564b"
    threshold = Threshold("fixed")
    k: int = 500

    def bind(self, view, rng):            # called once before the run
        super().bind(view, rng)
        self.episodes = 0

    def decide(self, t):                  # called after every env step
        self.episodes += t.episode_end
        return Decision(bool(t.episode_end) and self.episodes % self.k == 0)

    def state_dict(self):                 # what a checkpoint keeps of it
        return {"episodes": self.episodes}

    def load_state_dict(self, state):
        self.episodes = int(state["episodes"])


placed = lsrl_lab.lab(EveryKEpisodes, domain="gymic", seeds=LAB_SEEDS or (0,), dry_run=not LAB_SEEDS,
                      out=Path(tempfile.mkdtemp(prefix="lsrl-06-lab-")))
print(f"{len(placed.plan.configs)} run(s) at the shipped settings: preset {placed.plan.configs[0].preset!r}, "
      f"{placed.plan.configs[0].total_steps:,} env steps, seeds {[c.seed for c in placed.plan.configs]}")
if LAB_SEEDS:
    print(placed.table)
    print(placed.text)
else:
    print("smoke budget: planned only (run with LSRL_BUDGET=quick to train it for seed 0 and see its RSI)")

# %% [markdown]
# ## Self-check
#
# Answer each question for yourself before you open its answer.
#
# **Q1.** Under which Ĉ does None itself score ln 4 on GYMIC, and what does it score under the other?
#
# <details><summary>Answer</summary>
#
# Under Ĉ = K − warm-up (80,000 against None's 20,000 switches) None scores ln 4 = 1.39; under Ĉ = the
# None run's measured cost it scores 0 ([the cost convention](../docs/protocol.md#the-cost-convention)).
#
# </details>
#
# **Q2.** Why compare rankings, not values, across the rows of the paper's Table 1?
#
# <details><summary>Answer</summary>
#
# The rows use different Ĉ conventions: GYMIC and MuJoCo Ĉ = K − warm-up, Atari the None run's cost.
# Switching convention shifts a row by ln 4 (Rainbow) or ln 50 (SAC) for every criterion that improves
# on None, which leaves the ranking within a row unchanged but not the values across rows.
#
# </details>
#
# **Q3.** What happens to the shipped GYMIC RSIs at σ_RSI = 0, and why?
#
# <details><summary>Answer</summary>
#
# Feature, Info and Policy drop to 0 because their R is below None's, and at σ = 0 a criterion must beat
# None; FIX keeps its RSI because its R is above None's.
#
# </details>
#
# **Q4.** Why do Feature on Pong (1 switch) and the `info-text` ablation (0 switches) get the highest
# Atari RSI in the shipped runs, 10.02?
#
# <details><summary>Answer</summary>
#
# Two features of Eq. 2: on Pong every run, None included, ends at R = −21, so the reward test is passed
# trivially; and costs are floored at one switch, so 0 and 1 switches both score ln(22,500) = 10.02. The
# top of Pong's row ranks switching behaviour, not learning (on Breakout, where the test is real, Feature
# fails it).
#
# </details>
#
# **Q5.** Why can the Welch t-test not separate Policy and Feature on the shipped GYMIC runs?
#
# <details><summary>Answer</summary>
#
# Three seeds per criterion give the test little power, and the two differ by a few switches (7.3 ± 4.0
# against 5.7 ± 0.9): p = 0.62 (`results/README.md`).
#
# </details>
