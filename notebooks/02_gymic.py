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
# # 02 · GYMIC: the sepsis testbed, and Rainbow under all six criteria (Fig. 1, Table 1)
#
# The paper's first domain is GYMIC, a gym environment that simulates the treatment of septic ICU
# patients (Sec. 5.1): 46 clinical features, 25 treatments, and a reward of +15 or −15 when the
# patient leaves the ICU alive or dies. It is the domain where a low switching cost matters most
# plainly — every change of a treatment policy at a hospital needs a review. This lesson tours the
# library's GYMIC simulator, then trains deterministic Rainbow under the six criteria and compares
# what comes out with Fig. 1, Table 1 and the t-test paragraph of Sec. 5.3.
#
# **Objectives.** After this lesson you can
# 1. describe GYMIC's observation (46 features in six groups), its 5 × 5 action grid and its reward,
#    and say what the library's simulator is (hand-specified, synthetic) and is not (MIMIC data);
# 2. measure what a random policy and a simple bedside rule achieve, and explain why rewards on
#    GYMIC are so noisy and so close together;
# 3. run Rainbow under all six criteria with `compare`, draw the Fig. 1-style figure and read the
#    RSI table;
# 4. replay a recorded feature-similarity trace with other thresholds σ_f, and say exactly how far
#    such a replay can be trusted;
# 5. check each of the paper's GYMIC findings against your own run.
#
# **Prerequisites.** Lesson 01 (Algorithm 1, the six criteria, RSI).
#
# **Run time** (2-core CPU), set by one variable, `LSRL_BUDGET`. `smoke` (or `LSRL_SMOKE=1`): about
# 1–2 min (preset `smoke`, one seed; measured on 2026-12-17 on a 2-core VM with nothing else running:
# 54 s under `pytest --nbmake -n 2` beside another lesson). `quick`, the
# default: preset `quick` (40K env steps per run), one seed, all six criteria, two runs at a time —
# a few minutes. `paper`, an explicit opt-in: the paper's protocol (preset `paper`, 3 seeds) plus one
# extra feature run, **about 25 minutes** (measured: 25.4 min for the whole notebook under nbmake on
# an otherwise idle 2-core CPU). The cell before training prints an estimate for your budget,
# extrapolated from a smoke run timed in this notebook. Whatever the budget, Fig. 1 and the RSI table
# are first drawn from the shipped paper-budget runs in `results/gymic/` (18 runs, 3 seeds). As a cross-check, measured on a busy 2-core machine with
# the paper preset: ≈ 590 env steps/s once learning has started (feature 600, none 575; a 20K-step
# run with the warm-up cut to 2K), ≈ 2 700 env steps/s during the warm-up (no updates), evaluations
# included — i.e. ≈ 2.8 min per 100K env steps of learning per run. Completed full runs are kept in
# `runs/lessons-gymic-paper/` (git-ignored) and reused by a rerun and by lesson 06.
#
# **Library modules used** (read them beside this notebook):
#
# | what | module |
# |---|---|
# | the GYMIC simulator ([`docs/gymic.md`](../docs/gymic.md) documents the dynamics) | [`lsrl_lab/envs/gymic.py`](../lsrl_lab/envs/gymic.py) |
# | presets (App. B) and `make_config` | [`lsrl_lab/config.py`](../lsrl_lab/config.py) |
# | `train`, `compare`, `summarize`, `format_table`, run folders | [`lsrl_lab/runs.py`](../lsrl_lab/runs.py), [`batch.py`](../lsrl_lab/batch.py), [`results.py`](../lsrl_lab/results.py) |
# | Algorithm 1 and the switch log | [`lsrl_lab/loop.py`](../lsrl_lab/loop.py) |
# | the six criteria | [`lsrl_lab/criteria/`](../lsrl_lab/criteria/) |
# | Fig. 1-style figure | [`lsrl_lab/plots.py`](../lsrl_lab/plots.py) |
# | the threshold explorer | [`lsrl_lab/widgets.py`](../lsrl_lab/widgets.py) |
# | RSI (Eq. 2) | [`lsrl_lab/metrics.py`](../lsrl_lab/metrics.py) |

# %% tags=["parameters"]
from lsrl_lab import course

# The budget: LSRL_BUDGET=smoke|quick|paper (LSRL_SMOKE=1 means smoke); quick unless you say otherwise.
# Whatever it is, the paper's figures below come from the shipped runs in results/gymic.
BUDGET = course.budget()
LSRL_SMOKE = BUDGET == "smoke"

CRITERIA = ("none", "fix", "policy", "feature", "visitation", "info")   # the paper's six
if BUDGET == "smoke":
    PRESET = "smoke"          # 2K env steps per run: seconds; the curves are noise
    SEEDS = (0,)
    JOBS = 1                  # runs at a time (separate processes); 1 avoids process start-up
    TOUR_EPISODES = 300       # episodes per policy in the simulator tour
    CONST_EPISODES = 40       # episodes per constant action in the 5 x 5 heatmap
elif BUDGET == "quick":
    PRESET = "quick"          # 40K env steps per run, one seed: a few minutes for all six
    SEEDS = (0,)
    JOBS = 2                  # one run per core on a 2-core machine
    TOUR_EPISODES = 2000
    CONST_EPISODES = 200
else:
    PRESET = "paper"          # the paper's protocol (values printed in section 2): an explicit opt-in
    SEEDS = (0, 1, 2)         # "All of the experiments are repeated over 3 seeds"
    JOBS = 2
    TOUR_EPISODES = 5000
    CONST_EPISODES = 400
RARE_SIGMA_F = 0.5            # sigma_f of the rarely-switching recording in section 5
print(f"budget {BUDGET!r}: preset {PRESET!r}, seeds {SEEDS}, jobs {JOBS};",
      {"smoke": "about 1-2 min on a 2-core CPU", "quick": "a few minutes"}.get(BUDGET, "about 25 min on a "
                                                                              "2-core CPU"),
      "(an estimate for your budget is printed before training starts)")

# %%
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import lsrl_lab
from lsrl_lab import plots, widgets
from lsrl_lab.envs.gymic import (FEATURE_NAMES, rollout, HOURS_PER_STEP, IV_DOSE, MAX_STEPS, REWARD_DEATH, REWARD_RELEASE,
                                 VASO_DOSE, GymicEnv, decode_action, encode_action, rule_based_policy, to_physical)

# %matplotlib inline

# %% [markdown]
# ## Where this lesson ends: Fig. 1 from the shipped runs
#
# First the result. `plots.plot_comparison` draws the paper's Fig. 1 — the deployed policy's
# evaluation return (top; mean ± std over seeds) and the switching cost on a log scale (bottom) — here
# from the runs this repository ships (`results/gymic/`: the paper preset, six criteria × 3 seeds;
# `results/README.md` says on which machine and when), whatever your budget; `lsrl-lab report
# results/gymic` regenerates the same figure and tables from a clean clone. The rest of the lesson
# builds up to it: the simulator (section 1), the runs (section 2), the same figure from your own runs
# (section 3), and the RSI table and findings behind it (sections 4–6). Look for three things: all six
# reward curves overlap, None's and Visitation's cost lines lie on top of each other, and the
# other adaptive criteria switch orders of magnitude less. (The shipped R, over the last 10% of
# training, runs from +13.36 under Feature to +14.34 under FIX: `results/README.md`.)

# %%
shipped, shipped_budget = lsrl_lab.reporting.shipped_runs("gymic")
fig = plots.plot_comparison(shipped, title=f"Fig. 1 from the shipped runs ({shipped_budget})")
plt.show()

# %% [markdown]
# ## 1. The simulator
#
# **What the paper used.** GYMIC ("gym-sepsis") is driven by neural networks trained on the MIMIC-III
# sepsis cohort; episodes start from real patients' records. MIMIC-III is credentialed data, so that
# environment cannot be shipped with a course.
#
# **What this library ships.** [`lsrl_lab/envs/gymic.py`](../lsrl_lab/envs/gymic.py) is a
# *synthetic, hand-specified* simulator with the same interface: a hidden patient (infection, fluid
# balance, vascular tone, organ dysfunction, ventilation, frailty) evolves by a few lines of
# hand-written equations, and the 46 observed features are noisy functions of that hidden state.
# Every constant was chosen by hand or measured on the simulator itself — **nothing comes from MIMIC
# or any patient data**, and it is a teaching testbed, not a clinical model. [`docs/gymic.md`](../docs/gymic.md)
# documents the dynamics, the observation model and the calibration; read it once. What it keeps
# from GYMIC is what matters for the benchmark: the observation and action spaces, the sparse ±15
# reward, short stochastic episodes and a random policy that already does well.
#
# ### 1.1 The 46 features, by group
#
# The observation is the 46 features in gym-sepsis's order, standardised as
# (value − mean) / sd with constants measured on this simulator under the random policy.
# `to_physical` undoes the scaling. The grouping below is for reading only; the agent sees one flat
# vector (4 of them stacked: 184 inputs, App. B).

# %%
GROUPS = {
    "vital signs": ["HeartRate", "SysBP", "DiasBP", "MeanBP", "RespRate", "SpO2", "TempC"],
    "blood gas, electrolytes, metabolism": ["BICARBONATE", "ANION GAP", "PaCO2", "LACTATE", "CHLORIDE",
                                            "SODIUM", "POTASSIUM", "Glucose", "GLUCOSE", "ALBUMIN"],
    "blood count, coagulation, inflammation": ["HEMATOCRIT", "HEMOGLOBIN", "PLATELET", "WBC", "BANDS",
                                               "INR", "PT", "PTT"],
    "kidney and liver": ["BUN", "CREATININE", "BILIRUBIN"],
    "severity scores and ventilation": ["sofa", "lods", "sirs", "qsofa", "qsofa_sysbp_score",
                                        "qsofa_gcs_score", "qsofa_resprate_score", "vent"],
    "demographics and history": ["age", "is_male", "race_white", "race_black", "race_hispanic", "race_other",
                                 "height", "weight", "elixhauser_hospital", "blood_culture_positive"],
}
assert sorted(sum(GROUPS.values(), [])) == sorted(FEATURE_NAMES), "every feature in exactly one group"
for group, names in GROUPS.items():
    print(f"{group:<40} {len(names):>2}  {', '.join(names)}")
print(f"{'total':<40} {sum(map(len, GROUPS.values())):>2}")

# %% [markdown]
# The demographics are drawn once per patient and never change; the labs and vitals move with the
# hidden state; the scores (SOFA, LODS, SIRS, qSOFA) are computed from the noisy labs and vitals, as
# a hospital would. The glucose measurement appears twice (`Glucose` and `GLUCOSE`), as in gym-sepsis.
#
# ### 1.2 The 5 × 5 action grid
#
# An action is a pair (IV-fluid bin, vasopressor bin), each 0 (none) to 4 (most), coded as
# `action = 5 · iv + vaso` (`encode_action` / `decode_action`). The doses are in the simulator's own
# units: fluid adds to the hidden fluid balance, the vasopressor raises blood pressure while it is
# given.

# %%
print("action index (rows: IV-fluid bin, columns: vasopressor bin)")
print("iv\\vaso " + "".join(f"{v:>6}" for v in range(5)))
for iv in range(5):
    print(f"{iv:>7} " + "".join(f"{encode_action(iv, v):>6}" for v in range(5)))
print("IV_DOSE  ", IV_DOSE, "\nVASO_DOSE", VASO_DOSE)
print("decode_action(13) =", decode_action(13), "(IV bin 2, vasopressor bin 3)")


# %% [markdown]
# Which treatments are good? Hold one action for a whole episode and measure its mean return — all
# 25 of them, with `gymic.rollout`, which plays a plain function of the observation for a number of
# episodes (`loop.evaluate` does the same for agents).

# %%
const = np.zeros((5, 5))
for iv in range(5):
    for vaso in range(5):
        a = encode_action(iv, vaso)
        const[iv, vaso] = rollout(lambda obs, a=a: a, CONST_EPISODES, seed0=10_000)[0].mean()
fig, ax = plt.subplots(figsize=(5, 4))
im = ax.imshow(const, cmap="RdYlGn", vmin=REWARD_DEATH, vmax=REWARD_RELEASE)
for iv in range(5):
    for vaso in range(5):
        ax.text(vaso, iv, f"{const[iv, vaso]:.1f}", ha="center", va="center", fontsize=8)
ax.set(xlabel="vasopressor bin", ylabel="IV-fluid bin", xticks=range(5), yticks=range(5),
       title=f"mean return of each constant action\n({CONST_EPISODES} episodes each)")
fig.colorbar(im, ax=ax, shrink=0.8)
plt.show()
best = np.unravel_index(const.argmax(), const.shape)
print(f"best constant action here: iv {best[0]}, vaso {best[1]} ({const.max():+.2f});"
      f" worst: {const.min():+.2f}")

# %% [markdown]
# Both under-treatment (top-left: nothing at all) and over-treatment (bottom-right: maximal fluids
# and pressors) are harmful; moderate doses do well. The cells are noisy: one death instead of a
# release moves an n-episode mean by 30/n (0.75 for 40 episodes) — the calibration in `docs/gymic.md`, with
# 20 000 episodes, is the reference.
#
# ### 1.3 One episode in physical units
#
# One step is 4 hours; an episode ends when the patient is released (+15) or dies (−15), at the
# latest after `MAX_STEPS` steps. Here is one patient treated by `rule_based_policy`, a bedside rule
# that reads only the observation (fluids by haematocrit unless SpO2 says the lungs are wet,
# vasopressors by mean arterial pressure). `to_physical` turns the standardised observation back
# into units. The severity column is hidden state (`info["severity"]`), shown for teaching: the agent
# never sees it.

# %%
SHOW = ["MeanBP", "HeartRate", "LACTATE", "HEMATOCRIT", "SpO2", "CREATININE", "sofa"]
col = [FEATURE_NAMES.index(n) for n in SHOW]
env = GymicEnv()
obs, info = env.reset(seed=3)
print(f"{'t':>2} {'hour':>4} " + " ".join(f"{n[:10]:>10}" for n in SHOW)
      + f" {'severity':>8}  action     reward outcome")
done = False
while not done:
    action = rule_based_policy(obs)
    phys = to_physical(obs)
    iv, vaso = decode_action(action)
    row = f"{info['t']:>2} {HOURS_PER_STEP * info['t']:>4} " + " ".join(f"{phys[j]:>10.1f}" for j in col)
    row += f" {info['severity']:>8.2f}  iv {iv} vaso {vaso}"
    obs, reward, terminated, truncated, info = env.step(action)
    done = terminated or truncated
    print(row + f"  {reward:>+5.0f}  {info['outcome'] or ''}")
print("hidden state at the end:", {k: round(float(v), 2) for k, v in env.latent_state().items()})

# %% [markdown]
# ### 1.4 What a random policy and the bedside rule achieve
#
# The paper notes that "even a random policy can achieve an average reward of 13, which is very close
# to the maximum possible reward 15" (Sec. 5.3). Measure it here, with `TOUR_EPISODES` episodes per
# policy (mean ± standard error):

# %%
actions = iter(np.random.default_rng(1).integers(25, size=TOUR_EPISODES * (MAX_STEPS + 1)).tolist())
tour = {"uniformly random": rollout(lambda obs: next(actions), TOUR_EPISODES, seed0=100_000),
        "rule_based_policy": rollout(rule_based_policy, TOUR_EPISODES, seed0=200_000)}
print(f"{'policy':<20} {'mean return':>14} {'mortality':>10} {'mean length':>12}")
for name, (ret, length) in tour.items():
    print(f"{name:<20} {ret.mean():>+8.2f} ± {ret.std(ddof=1) / np.sqrt(len(ret)):.2f} "
          f"{np.mean(ret < 0):>10.1%} {length.mean():>9.1f} steps")
random_ret = tour["uniformly random"][0]
gap = tour["rule_based_policy"][0].mean() - random_ret.mean()
print(f"\nthe rule beats random by {gap:+.2f}; the most any policy can gain over random is "
      f"{REWARD_RELEASE - random_ret.mean():.2f}")

# %% [markdown]
# Why GYMIC is noisy. Each episode's return is +15 or −15, so its standard deviation is
# 30·√(p(1−p)) for a mortality p — several points even when p is small — and an evaluation that
# averages `eval_episodes` episodes still has a standard error of sd/√(eval_episodes). Compare that
# noise floor with the room left above random:

# %%
per_episode_sd = random_ret.std(ddof=1)
for preset in ("smoke", "paper"):
    n_eval = lsrl_lab.make_config(env="gymic", criterion="none", preset=preset).eval_episodes
    print(f"preset {preset!r}: one evaluation averages {n_eval} episodes -> standard error "
          f"{per_episode_sd / np.sqrt(n_eval):.2f} (per-episode sd {per_episode_sd:.1f})")
print(f"room above random: {REWARD_RELEASE - random_ret.mean():.2f}; rule - random: {gap:+.2f}")

# %% [markdown]
# ## 2. Rainbow under all six criteria
#
# `make_config(env="gymic", criterion=..., preset=...)` builds each run's frozen config from the
# GYMIC preset (App. B: 4 stacked states into a 2-layer 128-unit MLP, target copy every 1K env steps,
# σ_f = 0.97, σ_p = 0.5, FIX_1000). The preset's values are read here, not typed in:

# %%
configs = [lsrl_lab.make_config(env="gymic", criterion=c, preset=PRESET, seed=s)
           for c in CRITERIA for s in SEEDS]
first = configs[0]
K, warmup = first.total_steps, first.agent.learning_starts
print(f"preset {PRESET!r}: K = {K} env steps, learning starts after {warmup}, one update per "
      f"{first.agent.replay_period} env steps, evaluation every {first.eval_every} env steps over "
      f"{first.eval_episodes} episodes, target copy every {first.agent.target_update} env steps")
for c in configs[:: len(SEEDS)]:
    print(f"  {c.criterion:<11} {c.criterion_params}")

# %% [markdown]
# **How long will this take?** Time one smoke run now and extrapolate by env steps. Two errors
# roughly cancel: a smoke run's updates are a little cheaper than the paper preset's (smaller replay,
# a batch B of 64 states instead of 512), while the paper's warm-up, with no updates, runs 4–5× faster.
# Checked once on a busy 2-core machine: a smoke run at 682 env steps/s extrapolates to 293 s per
# 200K env steps; a paper-preset measurement (590 env steps/s learning, 2 700 warm-up) gives 312 s.
# The estimate also assumes that `JOBS` runs at a time get one core each; on a machine shared with
# other work it takes proportionally longer (about 1.5–2× with two other busy processes on 2 cores).

# %%
if LSRL_SMOKE:
    RUN_DIR = Path(tempfile.mkdtemp(prefix="lsrl-02-"))
else:
    RUN_DIR = Path("..") / "runs" / f"lessons-gymic-{PRESET}"
probe_cfg = lsrl_lab.make_config(env="gymic", criterion="none", preset="smoke", seed=0)
# at the smoke budget the timed run is the None run itself: kept in RUN_DIR, compare below loads it
probe = lsrl_lab.train(probe_cfg, RUN_DIR / lsrl_lab.runs.run_name(probe_cfg) if probe_cfg in configs else None)
sps = probe.config.total_steps / probe.wall_time
found = lsrl_lab.runs.load_runs(RUN_DIR) if RUN_DIR.is_dir() else []
reuse = [next((r for r in found if r.config == c), None) for c in configs]
to_train = [c for c, r in zip(configs, reuse) if r is None]
total_steps = sum(c.total_steps for c in to_train) + K   # + the extra run of section 5
estimate = (total_steps - K) / sps / min(JOBS, max(len(to_train), 1)) + K / sps
print(f"a smoke run: {probe.config.total_steps} env steps in {probe.wall_time:.1f} s = {sps:.0f} env steps/s")
if not to_train:
    print(f"all {len(configs)} runs are already in {RUN_DIR}; only the extra run of section 5 trains")
print(f"this notebook trains {len(to_train)} + 1 runs, {total_steps} env steps in all, "
      f"{JOBS} at a time: about {estimate / 60:.1f} min" + ("" if LSRL_SMOKE else f" ({estimate / 3600:.1f} h)"))

# %% [markdown]
# Now train. `lsrl_lab.compare` runs the configs `JOBS` at a time in separate processes and writes one
# run folder per run (lesson 06 reads them back). The smoke run writes to a temporary folder; the full
# run writes to `runs/lessons-gymic-paper/` and, if that folder already holds a complete set of runs
# with exactly these configs (checked above), reuses them instead of training them again (about 25
# minutes at the paper budget, the figure of the run-time note above).

# %%
start = time.perf_counter()
if not to_train:
    results = reuse
    print(f"reusing {len(results)} complete runs from {RUN_DIR}")
else:
    results = lsrl_lab.compare(configs, out_dir=RUN_DIR, jobs=JOBS, resume=True)   # keeps finished runs
    print(f"trained {len(results)} runs in {time.perf_counter() - start:.0f} s into {RUN_DIR}")
for r in results:
    s = r.summary()
    print(f"  {s['criterion']:<11} seed {s['seed']}  cost {s['switching_cost']:>6}  "
          f"final reward {s['final_reward']:>+6.2f}  {s['sps']} env steps/s")

# %% [markdown]
# ## 3. Fig. 1: reward and switching cost
#
# The shipped runs' Fig. 1 opened this lesson. Here is the same figure from the runs this notebook
# just trained, at your budget. Under `smoke` they
# are 2K env steps with a 400-step warm-up: the reward curves are noise and the costs are those of
# the smoke preset's small batches and FIX_100, so read nothing about the paper from them.

# %%
caption = {"smoke": "smoke budget: noise, not a finding", "quick": "quick budget: 40K env steps, one seed"}
fig = plots.plot_comparison(results, title=f"your run: GYMIC, preset {PRESET!r}, seeds {list(SEEDS)}\n"
                                           f"({caption.get(BUDGET, 'the paper budget')})")
plt.show()

# %% [markdown]
# What to look for, by construction of the criteria: None's cost climbs by one switch per update
# (one per 4 env steps after the warm-up) and FIX_n is a staircase of one switch per n env steps —
# both lines are fixed in advance. The adaptive criteria (Policy, Feature, Visitation, Info) decide
# for themselves. In the paper's Fig. 1, Visitation "almost overlaps" None, the other adaptive
# criteria lie orders of magnitude lower, and the reward curves of all six overlap within their
# (large) seed bands. Section 6 checks each of these against the numbers of this run.
#
# ## 4. The RSI table
#
# `results.summarize` averages R (mean evaluation return over the last 10% of training) and C (the
# final switching cost) over seeds and computes RSI (Eq. 2, σ = 0.2) for each criterion; `format_table`
# prints it. Two RSI columns: Ĉ = the measured cost of the None run (the library's default), and
# Ĉ = K − warm-up (the paper's GYMIC convention, "RSI (C=K)"). Lesson 06 explains why they differ by
# about ln 4.

# %%
rows = lsrl_lab.results.summarize(results)
print(f"your run ({BUDGET} budget, preset {PRESET!r}, seeds {list(SEEDS)}):")
print(lsrl_lab.results.format_table(rows))
row = {r["criterion"]: r for r in rows}
shipped_rows = {r["criterion"]: r for r in lsrl_lab.results.summarize(shipped)}
print(f"\nthe shipped runs ({shipped_budget}):")
print(lsrl_lab.results.format_table(list(shipped_rows.values())))
PAPER = {"feature": 9.63, "policy": 4.16, "info": 8.88, "visitation": 0.0, "fix": 6.91}
print("\npaper's Table 1, GYMIC:", ", ".join(f"{c} {v}" for c, v in PAPER.items()))

# %% [markdown]
# **Why the shipped Policy row is not the paper's.** The largest gap between the two tables is Policy:
# the shipped runs give Policy 9.30 against the paper's 4.16 (the "RSI (C=K)" column, the paper's
# GYMIC convention; `results/gymic/report/gymic_table1.md`). It is a gap in cost, not in reward:
# the shipped Policy runs cost 7.3 switches per run on average (± 4.0 over the 3 seeds), while the
# paper's 4.16 is a ratio Ĉ/C = e^4.16 ≈ 64, i.e. about 1,250 switches with Ĉ = K − warm-up = 80,000.
# These runs cannot say which is right, for two reasons (`results/README.md`, the GYMIC findings;
# `docs/deviations.md`): the simulator is not the paper's (the original GYMIC is driven by models
# trained on credentialed patient data, replaced here by a hand-specified one,
# [`docs/gymic.md`](../docs/gymic.md)), and the
# paper's own GYMIC configuration was not released. Policy's cost is also very sensitive to σ_p: at
# σ_p = 0.25 instead of 0.5, two seeds at otherwise the shipped settings switched 485 and 150 times
# (`results/README.md`). The verdict there is **not comparable: replaced simulator, unreleased
# configuration** — a number to explain, not a finding that fails. The other rows agree closely:
# FIX exactly (ln 1000), Feature and Info within 0.07.

# %% [markdown]
# ## 5. Replaying the feature criterion with other thresholds
#
# The feature criterion records sim(B) at every check (`RunResult.trace`). The threshold explorer of
# [`lsrl_lab/widgets.py`](../lsrl_lab/widgets.py) replays that trace with another σ_f: in a live
# Jupyter kernel it is a slider; under `LSRL_SMOKE=1`, nbmake or a plain script it falls back to a
# static figure for a few thresholds. Grey lines are the run's recorded switches; each threshold's
# replayed switches are filled where the replay is exact and hollow after that. First on the trace of a
# shipped paper-budget run (the same in every budget), then on your own run's.

# %%
shipped_feature = next(r for r in shipped if r.config.criterion == "feature" and r.config.seed == 0)
print(f"shipped feature run ({shipped_budget}), seed 0: {len(shipped_feature.trace)} checks, "
      f"{shipped_feature.switching_cost} switches ({int(shipped_feature.switch_forced.sum())} forced)")
widgets.threshold_explorer(shipped_feature)

# %%
feature_run = next(r for r in results if r.config.criterion == "feature")
print(f"your feature run ({BUDGET} budget), seed {feature_run.config.seed}: {len(feature_run.trace)} checks, "
      f"{feature_run.switching_cost} switches ({int(feature_run.switch_forced.sum())} forced)")
widgets.threshold_explorer(feature_run)

# %% [markdown]
# **How far can a replay be trusted?** Only up to the first switch that differs from the recorded
# run. Until then the hypothetical run saw the same states and networks, so it computed the same
# sim(B). After it, the two runs deploy different networks — and sim(B) compares the online network
# with the *deployed* one — so everything later would have been different. The recorded run resets
# the similarity to ≈ 1 at each of its own switches; a replay with a stricter σ_f therefore sees too
# few crossings, and one with a looser σ_f counts every check below it, where a real run would have
# switched once and started afresh.
#
# So record the trace from a run that **rarely switches** (here σ_f = `RARE_SIGMA_F`): its deployed
# network stays fixed for long, and for every threshold above the recording's, the replay's *first*
# switch is exact. Test that claim against the real σ_f run trained above (same seed, so the same
# trajectory until the first switch):

# %%
rare = lsrl_lab.train(lsrl_lab.make_config(env="gymic", criterion="feature", preset=PRESET,
                                           seed=feature_run.config.seed, sigma_f=RARE_SIGMA_F))
own = feature_run.config.criterion_params["sigma_f"]
replay = widgets.replay_threshold(rare.trace, own, "le", update_steps=widgets.update_schedule(rare.config))
print(f"recording with sigma_f = {RARE_SIGMA_F}: {rare.switching_cost} switches, {len(rare.trace)} checks")
print(f"replaying sigma_f = {own} on it: first switch at env step "
      f"{replay.steps[0] if replay.count else None}, {replay.count} switches in all")
print(f"the real sigma_f = {own} run:      first switch at env step "
      f"{feature_run.switch_steps[0] if feature_run.switching_cost else None}, "
      f"{feature_run.switching_cost} switches in all")
same_first = bool(replay.count and feature_run.switching_cost and replay.steps[0] == feature_run.switch_steps[0])
print("first switch reproduced exactly:", same_first,
      f"| count over-estimated {replay.count / max(feature_run.switching_cost, 1):.0f}-fold")
fig, ax = plt.subplots(figsize=(8, 3.8))
widgets.plot_threshold_replay(rare, sorted({own, RARE_SIGMA_F}), ax=ax)
fig.tight_layout()
plt.show()

# %% [markdown]
# The replay answers "when would σ_f first have fired?" exactly and "how often in all?" badly. To
# know how often, train with that σ_f (the paper's grid search over σ_f ∈ {0.97, 0.98, 0.99}, App.
# B.3, did exactly that).
#
# ## 6. What the paper found, and what this run shows
#
# The paper's GYMIC findings (Sec. 5.3, Fig. 1, Table 1):
#
# 1. **Visitation ≈ None in cost.** "The switching cost of visitation-based criterion is significantly
#    higher — it almost overlaps with the cost of None"; its RSI is 0, and None–Visitation is the only
#    pair whose costs a t-test does not separate.
# 2. **Info does much better than Visitation** (RSI 8.88 vs 0).
# 3. **Feature gives the lowest cost without hurting reward** (RSI 9.63, the best).
# 4. **All criteria reach similar rewards, with a high variance across seeds**: the reward is a
#    single ±15 at the end of each episode, episodes start from very different patients, and random
#    already gets about +13.
#
# The sentences below are computed from this run's numbers, so they hold whatever the budget. (With
# the `smoke` budget the runs are 2K env steps and one seed, with FIX_100 and small batches: neither
# the cost ordering nor the rewards say anything about the paper. `results/README.md` checks the same
# findings on the shipped paper-budget runs.)

# %%
none_r, none_c = row["none"]["reward"], row["none"]["cost"]
others = [c for c in CRITERIA if c != "none"]
by_cost = sorted(others, key=lambda c: row[c]["cost"])
print(f"1. Visitation's cost is {row['visitation']['cost'] / none_c:.0%} of None's in this run "
      f"({row['visitation']['cost']:.0f} vs {none_c:.0f}); RSI {row['visitation']['rsi']:.2f} (paper: 0.0).")
print(f"2. Info's cost is {row['info']['cost'] / max(row['visitation']['cost'], 1):.1%} of Visitation's "
      f"(RSI {row['info']['rsi']:.2f} vs {row['visitation']['rsi']:.2f}; paper: 8.88 vs 0.0).")
print(f"3. Lowest cost: {by_cost[0]} ({row[by_cost[0]]['cost']:.1f}); feature ranks "
      f"{by_cost.index('feature') + 1} of {len(others)} with {row['feature']['cost']:.1f} switches, "
      f"{none_c / max(row['feature']['cost'], 1):.0f}x fewer than None; its reward is "
      f"{row['feature']['reward'] - none_r:+.2f} from None's ({row['feature']['reward']:+.2f} vs {none_r:+.2f}).")
print("   best RSI:", max(others, key=lambda c: row[c]["rsi"]), "| RSI order:",
      " > ".join(sorted(others, key=lambda c: -row[c]["rsi"])))
rewards = np.array([row[c]["reward"] for c in CRITERIA])
stds = [row[c]["reward_std"] for c in CRITERIA]
print(f"4. Final rewards span {rewards.min():+.2f} .. {rewards.max():+.2f} (a range of {np.ptp(rewards):.2f});"
      f" random gets {random_ret.mean():+.2f} and the bedside rule {tour['rule_based_policy'][0].mean():+.2f}.")
if len(SEEDS) > 1:
    print(f"   Seed-to-seed std of R: {min(stds):.2f} .. {max(stds):.2f}, against a spread between criteria of "
          f"{np.ptp(rewards):.2f}.")
else:
    print("   One seed only: no seed-to-seed spread to report (the full run has three).")
print(f"   One evaluation ({first.eval_episodes} episodes) has a standard error of about "
      f"{per_episode_sd / np.sqrt(first.eval_episodes):.2f}; R averages the last 10% of the evaluations.")
fix_n = next(c for c in configs if c.criterion == "fix").criterion_params.get("n", 1000)
print(f"5. FIX_{fix_n}: {row['fix']['cost']:.0f} switches = (K - warm-up) / n = "
      f"{(K - warmup) / fix_n:.0f}; None: {none_c:.0f} = (K - warm-up) / {first.agent.replay_period} updates.")
s_row = shipped_rows
print(f"\nThe same findings on the shipped runs ({shipped_budget}):")
print(f"1. Visitation's cost is {s_row['visitation']['cost'] / s_row['none']['cost']:.0%} of None's; "
      f"RSI {s_row['visitation']['rsi']:.2f}.")
print(f"2. Info's RSI {s_row['info']['rsi']:.2f} vs Visitation's {s_row['visitation']['rsi']:.2f}.")
print("3. RSI order:", " > ".join(sorted(others, key=lambda c: -s_row[c]["rsi"])),
      f"| feature's reward {s_row['feature']['reward'] - s_row['none']['reward']:+.2f} from None's.")
print(f"4. Final rewards span {min(r['reward'] for r in s_row.values()):+.2f} .. "
      f"{max(r['reward'] for r in s_row.values()):+.2f}; seed-to-seed std of R "
      f"{min(r['reward_std'] for r in s_row.values()):.2f} .. {max(r['reward_std'] for r in s_row.values()):.2f}.")

# %% [markdown]
# How to read these lines against the paper. Finding 1 comes from the hashed state–action pairs:
# the 184 stacked inputs are continuous and noisy, so almost every (φ(x), a) with k = 32 sign bits
# is new, its count reaches 1 — a "doubling" — at nearly every step, and Visitation deploys about as
# often as None can (at most once per update). Finding 2 holds because Info (the authors' form,
# [protocol §2](../docs/protocol.md): one Λ_b per bucket of 10 timesteps, one reference per bucket)
# stops flagging a bucket at every check once its Σψψᵀ has full rank (33) and its reference is no
# longer 0; from then on λ_min(Λ_b) grows with *all* the visits to the bucket, each doubling needs
# about as many new visits as all earlier ones together, and Info's switches grow only
# logarithmically with K. Finding 3 depends on the budget:
# right after the warm-up the online network's features move fast and the feature criterion
# switches often; later they move slowly, so expect its advantage over FIX to grow with K (compare
# the full run with the smoke run). Finding 4 is why the paper's reward curves overlap and why R in
# the RSI table moves by a point or more between seeds — the reward test of RSI (within 20% of
# None's reward: about 3 points when None gets +13 to +15) is easy to pass on GYMIC, so the costs
# decide the table.
#
# ## Exercises
#
# 1. **The threshold explorer.** In a live kernel, drag the slider over the feature run's trace. At
#    which σ_f does the replay start to diverge from the recorded switches? Then train the feature
#    criterion at σ_f = 0.98 and 0.99 (the paper's grid, App. B.3) with
#    `lsrl_lab.train(lsrl_lab.make_config(env="gymic", criterion="feature", preset=PRESET, sigma_f=0.98))`
#    and compare each run's first switch and total count with the replay from the σ_f = 0.5 recording.
# 2. **Visitation ≈ None** (`exercises/ex03_visitation`): implement φ(x) and the count trigger; then
#    rerun Visitation here with `hash_dim=8`. How does the cost change, and why does a coarser hash
#    help?
# 3. **The info criterion** (`exercises/ex04_info_matrix`): implement the doubling rule with the lazy
#    reference (the paper's text); rerun Info here with `form="text"` (the default is the authors'
#    `form="rainbow"`) and compare the cost. Lesson 03, section 3.5, shows why the text form rarely
#    deploys.
# 4. **RSI** (`exercises/ex02_rsi`): compute this run's RSI column by hand from the table's R and C
#    columns, then check it with `lsrl_lab.metrics.rsi`.
# 5. **FIX and Feature** (`exercises/ex01_fix_and_feature`) and the **silent bug**
#    (`exercises/ex05_silent_bug`): once they pass, train FIX_250 here and place it on Fig. 1.
# 6. **Noise.** With the tour's `rollout`, estimate how many evaluation episodes it takes to tell the
#    bedside rule from random with a standard error of 0.25. What does that say about the paper
#    preset's 100-episode evaluations (the library's choice: the paper gives no count for GYMIC)?
# 7. **Silent-bug hunts** (`exercises/ex09_truncation_hunt`, `exercises/ex10_frame_stack_hunt`): two bugs
#    that GYMIC's short, capped episodes make visible — you get only the symptoms, and build the
#    measurement that finds each one.

# %% [markdown]
# ## Self-check
#
# Answer each question for yourself before you open its answer.
#
# **Q1.** Why does Visitation cost exactly as much as None on GYMIC?
#
# <details><summary>Answer</summary>
#
# The 184 stacked inputs are continuous and noisy, so almost every hashed (φ(x), a) is new; its count
# reaches 1 — a trigger — at nearly every step, and the only limit is one switch per update. In the
# shipped runs it costs 20,000 switches in every seed, None's cost, and the runs are identical to
# None's.
#
# </details>
#
# **Q2.** Why is RSI's reward test easy to pass on GYMIC?
#
# <details><summary>Answer</summary>
#
# A random policy already averages about +13 and None about +14.3; a 20% band below None's reward is
# about 3 points, wider than the gaps between criteria, so the costs decide the table.
#
# </details>
#
# **Q3.** The shipped runs give Policy an RSI (C=K) of 9.30 against the paper's 4.16. Does this show the
# paper is wrong?
#
# <details><summary>Answer</summary>
#
# No. The verdict is "not comparable": the simulator is a replacement and the paper's GYMIC
# configuration was not released. Policy's cost also depends strongly on σ_p (at σ_p = 0.25 two seeds
# switched 485 and 150 times instead of 7.3 on average).
#
# </details>
#
# **Q4.** What does replaying a recorded sim(B) trace with another σ_f get right, and what does it get
# wrong?
#
# <details><summary>Answer</summary>
#
# It finds exactly when the new σ_f would first have fired (the runs are identical until then). After
# that it miscounts: a real switch would have reset sim(B) to 1, but the recorded trace never resets, so
# the total count is unreliable; train with that σ_f to know it.
#
# </details>
#
# **Q5.** Why do the two RSI columns of the table differ by ln 4 = 1.39 for every criterion that passes
# the reward test?
#
# <details><summary>Answer</summary>
#
# Ĉ = K − warm-up = 80,000 env steps against None's measured 20,000 switches (one per update, every 4
# env steps): a factor of 4 inside the log for every criterion whose ratio exceeds 1 under both ([the
# cost convention](../docs/protocol.md#the-cost-convention)).
#
# </details>
