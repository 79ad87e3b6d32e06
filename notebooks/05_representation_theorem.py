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
# # 05 · The representation theorem of Appendix D, run exactly
#
# Appendix D of the paper (*Discussion on Feature-based Criterion*) gives the feature criterion
# (Sec. 4.3, Eqs. 3–4) a theoretical motivation: **Theorem 1** says that, for a suitable data set,
# function class and linear head, *if the similarity score between a representation trained on part of
# the data and one trained on all of it is small, the partial representation predicts badly*, so a low
# similarity is a good reason to deploy a new policy. The proof's construction is finite, so this
# lesson builds it, enumerates every empirical-risk minimiser, and checks each sentence of the statement
# and proof against the numbers.
#
# **Objectives.** After this lesson you can
# 1. build the Appendix D construction (w = all-ones, coordinate-wise features 2σ(⟨v_i, x⟩) − 1 with
#    v_i ∈ {e_i, −e_i}, σ = ReLU with σ(0) = 0.5) and evaluate it by hand;
# 2. find *all* ERM solutions on D1 and on D1 ∪ D2, by exhaustive enumeration of F and by the
#    coordinate-wise argument, and explain why ERM on D1 is not unique;
# 3. compute the paper's similarity score (Eq. 3 per input, Eq. 4 averaged) with the library's
#    `batch_similarity`, and the prediction error under several losses;
# 4. say which claims of Theorem 1 and its proof the numbers support, which they contradict, and
#    what the correct relation between similarity and error is for this construction.
#
# **Prerequisites.** Lesson 01 (the feature criterion and Eqs. 3–4); NumPy; the idea of empirical risk
# minimisation.
#
# **Run time** (measured on a 2-core CPU): about 5 s with `LSRL_SMOKE=1` (4–7 s measured), about
# 10 s for the full version (6–11 s measured; k up to 20, nine values of α, exhaustive enumeration of
# F up to k = 16). The budget cell below prints which one you are running.
#
# **Library code used.** The similarity is the library's, not a copy:
# [`lsrl_lab/criteria/functional.py`](../lsrl_lab/criteria/functional.py) — `cosine_similarity`
# (Eq. 3) and `batch_similarity` (Eq. 4), the very functions the feature criterion
# ([`lsrl_lab/criteria/feature.py`](../lsrl_lab/criteria/feature.py)) calls on every check. The toy
# function class itself is not library code: it exists only in this lesson.

# %% tags=["parameters"]
from lsrl_lab import course

# The budget: LSRL_BUDGET=smoke|quick|paper (LSRL_SMOKE=1 means smoke); quick unless you say otherwise.
BUDGET = course.budget()
LSRL_SMOKE = BUDGET == "smoke"   # quick and paper are the same lesson here (seconds)

if LSRL_SMOKE:
    K_VALUES = (4, 8)                    # representation dimensions k
    ALPHAS = (0.25, 0.375, 0.5)          # fractions alpha of the data that lie in D2
    EXHAUSTIVE_MAX_K = 8                 # enumerate all 2^k members of F up to this k
    PLOT_K = 8                           # the k of the figure
else:
    K_VALUES = (4, 8, 10, 12, 16, 20)
    ALPHAS = (0.1, 0.125, 0.2, 0.25, 0.3, 1 / 3, 0.375, 0.4, 0.5)
    EXHAUSTIVE_MAX_K = 16
    PLOT_K = 20
print(f"budget {BUDGET!r}:", "run: k in", K_VALUES, "| alpha in",
      [round(a, 3) for a in ALPHAS], "| measured on a 2-core CPU:",
      "about 5 s" if LSRL_SMOKE else "about 10 s")

# %%
import itertools
import math

import matplotlib.pyplot as plt
import numpy as np
import torch

from lsrl_lab.criteria.functional import batch_similarity, cosine_similarity

# %matplotlib inline

# %% [markdown]
# ## The result first: similarity against error over every minimiser
#
# **Why this matters for the RL lessons.** The feature criterion of lessons 01–04 deploys when the
# mean cosine similarity sim(B) between the deployed and the online network's features, on a batch B
# of *recent* states (512 drawn from the last 10,000 transitions), falls to σ_f or below (Eqs. 3–4).
# Appendix D's theorem is the paper's argument for that rule: the deployed network plays f¹, a
# representation fitted to the data seen up to its deployment (D1), the online network plays f¹⁺²,
# fitted to everything since (D1 ∪ D2), and the recent batch is the data both are compared on. If a
# low similarity on that data implies that f¹ predicts badly, a low sim(B) is a reason to switch.
# The figure below is what this lesson finds when it computes the appendix's construction exactly.
#
# Each panel is one α (the fraction of the data in D2) at k = `PLOT_K` dimensions. Each dot is a group
# of the minimisers f¹ of the D1 risk that share m, the number of D2 coordinates whose sign f¹ gets
# wrong (the dot's area grows with the group's size, C(αk, m)). Solid lines: the exact relations
# MAE = 1 − sim and MSE = 2(1 − sim) that section 4 derives. The theorem claims that no minimiser lies
# in the shaded box (similarity < α and error < 1 − α); the star is the proof's "silent on D2"
# picture of section 6. Each minimiser is evaluated here with the library's `batch_similarity` (Eq. 4)
# on its features on all k inputs; sections 2–4 build the same numbers step by step, by exhaustive
# enumeration of F, and section 8 checks that they are the ones drawn here.

# %%
def minimiser_groups(k, alpha):
    """{m: (count, sim, mse, mae, 0/1)} over the ERM minimisers of the D1 risk, by their m wrong D2 signs.

    On input e_i, f¹⁺²(e_i) = e_i and a minimiser f¹ with sign s_i on coordinate i has f¹(e_i) = s_i e_i,
    predicting s_i against the label 1 (section 2 shows this by hand)."""
    n2 = round(alpha * k)
    groups = {}
    for m in range(n2 + 1):
        signs = np.ones(k)
        signs[k - m:] = -1.0                         # m wrong signs among D2's coordinates
        f1, f12 = torch.as_tensor(np.diag(signs)), torch.eye(k, dtype=torch.float64)
        sim = batch_similarity(f1, f12)              # Eq. 4 over D1 u D2
        groups[m] = (math.comb(n2, m), sim, float(((1 - signs) ** 2).mean()),
                     float(np.abs(1 - signs).mean()), float((signs != 1).mean()))
    return groups


def plot_minimisers(k, alphas):
    fig, axes = plt.subplots(1, len(alphas), figsize=(4.2 * len(alphas), 4), sharey=True, squeeze=False)
    for ax, alpha in zip(axes[0], alphas):
        groups = minimiser_groups(k, alpha)
        sims = np.array([g[1] for g in groups.values()])
        sizes = np.array([g[0] for g in groups.values()])
        area = 25 + 200 * sizes / sizes.max()
        ax.add_patch(plt.Rectangle((-0.05, 0), alpha + 0.05, 1 - alpha, color="tab:red", alpha=0.12,
                                   label="theorem: no f¹ here"))
        grid = np.linspace(0, 1, 50)
        ax.plot(grid, 2 * (1 - grid), color="tab:blue", lw=1, alpha=0.6)
        ax.plot(grid, 1 - grid, color="tab:green", lw=1, alpha=0.6)
        ax.scatter(sims, [g[2] for g in groups.values()], s=area, color="tab:blue", label="MSE of each f¹", zorder=3)
        ax.scatter(sims, [g[3] for g in groups.values()], s=area, color="tab:green", marker="s",
                   label="MAE of each f¹", zorder=3)
        ax.scatter(sims, [g[4] for g in groups.values()], s=area, color="tab:gray", marker="^", label="0/1 error",
                   zorder=3)
        ax.scatter([1 - alpha], [alpha], marker="*", s=220, color="black", label="proof's 'predicts 0 on D2'",
                   zorder=4)
        ax.axvline(alpha, color="tab:red", ls="--", lw=1)
        ax.axhline(1 - alpha, color="tab:red", ls=":", lw=1)
        ax.set_title(f"k = {k}, α = {alpha:.3g}  ({int(sizes.sum())} minimisers)")
        ax.set_xlabel("similarity of f¹ and f¹⁺² (Eq. 4 on D1 ∪ D2)")
        ax.set_xlim(-0.05, 1.05)
        ax.set_ylim(0, 2.1)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("prediction error of f¹ on D1 ∪ D2")
    axes[0][0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    plt.show()


plot_alphas = [a for a in ALPHAS if abs(a * PLOT_K - round(a * PLOT_K)) < 1e-9 and 0 < round(a * PLOT_K) < PLOT_K]
plot_alphas = plot_alphas if len(plot_alphas) <= 4 else [plot_alphas[i] for i in (0, 3, len(plot_alphas) - 2, -1)]
plot_minimisers(PLOT_K, plot_alphas)

# %% [markdown]
# Read the panels left to right. For small α every dot sits to the right of the dashed line
# (similarity ≥ 1 − 2α ≥ α): the theorem's hypothesis never triggers. For α near 1/2 the dots reach
# left of the line, and there the squares (MAE) and circles (MSE) lie above the dotted 1 − α line,
# as claimed, while some triangles (0/1 error) fall into the shaded box. The star, the proof's own
# picture, sits at (1 − α, α), far from the corner the theorem describes (it happens to lie on the
# MAE line too: a silent coordinate has absolute error 1, cosine 0). Back in RL terms: in this toy a
# low similarity does mean a worse f¹ — the error is exactly a falling function of the similarity —
# but with little new data (small α) the similarity cannot fall below 1 − 2α however wrong f¹ is on
# it, so the threshold σ_f decides how much new data must accumulate before the criterion can fire.
# The rest of the lesson derives every dot.

# %% [markdown]
# ## 1. The statement and the construction
#
# Setting (App. D): inputs x, labels y = ⟨w, f\*(x)⟩ for an unknown representation f\* : ℝ^k → ℝ^k and
# a known linear head w. Two ERM estimators of f\* over a class F,
#
# $$f^1 \in \arg\min_{f\in\mathcal F} \frac1{|\mathcal D_1|}\sum_{(x,y)\in\mathcal D_1}(y-\langle w,f(x)\rangle)^2,\qquad
#   f^{1+2} \in \arg\min_{f\in\mathcal F} \frac1{|\mathcal D_1\cup\mathcal D_2|}\sum_{(x,y)\in\mathcal D_1\cup\mathcal D_2}(y-\langle w,f(x)\rangle)^2 .$$
#
# > **Theorem 1.** There exist D1, D2, F and w such that if the similarity score between f¹ and
# > f¹⁺² on D₁₊₂ is smaller than α, then the prediction error of f¹ on D₁₊₂ is 1 − α.
#
# The proof's construction:
#
# * w = (1, …, 1) ∈ ℝ^k;
# * F = { f(x) = (2σ(⟨v_1, x⟩) − 1, …, 2σ(⟨v_k, x⟩) − 1) : v_i ∈ {e_i, −e_i} }, σ = ReLU with
#   σ(0) = 0.5 (the paper's footnote), k even, αk an integer; so F has exactly 2^k members, one per
#   sign vector s ∈ {±1}^k with v_i = s_i e_i;
# * f\* is the member with v_i = e_i for every i (s = all +1);
# * D1 = {(e_1, 1), …, (e_{(1−α)k}, 1)}, D2 = {(e_{(1−α)k+1}, 1), …, (e_k, 1)}.
#
# The proof then makes four claims, which sections 3–6 test one by one:
#
# 1. ERM on D1 ∪ D2 recovers f\*: **f¹⁺² = f\***.
# 2. If the similarity is smaller than α, **f¹'s v_{(1−α)k+1}, …, v_k are not correct**.
# 3. In that case **f¹ predicts 0 on all inputs of D2**,
# 4. so **f¹'s prediction error on D1 ∪ D2 is at least 1 − α** (the statement says "is 1 − α").
#
# The paper does not say which similarity score or which error it means. We use the one it defines,
# the mean over inputs of the cosine similarity of the two feature vectors (Eqs. 3–4, computed by
# `batch_similarity`), and report three errors: the **mean squared error** (the ERM loss itself), the
# **mean absolute error**, and the **0/1 error** (fraction of inputs predicted wrongly). Section 7
# tries other readings of "similarity".

# %% [markdown]
# ## 2. The toy, evaluated by hand
#
# Below, a member of F is its sign vector `s` (v_i = s_i e_i), so ⟨v_i, x⟩ = s_i x_i. The functions
# are vectorised over many members at once because section 3 enumerates all of F.

# %%
def sigma(z):
    """The proof's activation: ReLU, with sigma(0) = 0.5 (App. D, footnote)."""
    return np.where(z > 0, z, np.where(z == 0, 0.5, 0.0))


def features(signs, X):
    """f(x) for members s of F: shape (members, inputs, k); f_i(x) = 2 sigma(<v_i, x>) - 1, v_i = s_i e_i."""
    signs, X = np.atleast_2d(signs).astype(float), np.atleast_2d(X).astype(float)
    return 2 * sigma(signs[:, None, :] * X[None, :, :]) - 1


def predict(signs, X):
    """<w, f(x)> with w = all-ones: shape (members, inputs)."""
    return features(signs, X).sum(-1)


def toy(k, alpha):
    """The data of the proof: X = e_1..e_k, y = 1, D1 = first (1-alpha)k inputs, D2 = the rest."""
    n2 = round(alpha * k)
    assert abs(alpha * k - n2) < 1e-9 and 0 < n2 < k, "the proof assumes alpha*k is an integer"
    return np.eye(k), np.ones(k), k - n2


# %% [markdown]
# Take k = 4 and the member s = (+1, +1, −1, −1). Row i of the matrix below is f(e_i): coordinate i is
# 2σ(s_i) − 1 = ±1, and every other coordinate j ≠ i is 2σ(⟨s_j e_j, e_i⟩) − 1 = 2σ(0) − 1 = 0.
# So the prediction ⟨w, f(e_i)⟩ is **f_i(e_i) = s_i**: +1 where v_i is right, **−1** where it is
# wrong. Already here claim 3 ("predicts 0 on D2") looks doubtful; section 5 checks it on every
# minimiser.

# %%
s_example = np.array([1, 1, -1, -1])
print("f(e_i) for s =", s_example, "(row i):")
print(features(s_example, np.eye(4))[0])
print("predictions <w, f(e_i)>:", predict(s_example, np.eye(4))[0])
print("squared losses (1 - pred)^2:", (1 - predict(s_example, np.eye(4))[0]) ** 2)

# %% [markdown]
# ## 3. Every ERM solution, two ways
#
# **Exhaustively**: F is finite, so evaluate the empirical risk of all 2^k members and keep every one
# that attains the minimum. **Coordinate-wise**: the input e_i touches only coordinate i (all other
# coordinates output 2σ(0) − 1 = 0), so the risk is a sum of per-coordinate terms and the minimisers
# are the product of per-coordinate minimisers: s_i = +1 where e_i is in the data, either sign where
# it is not. Both are computed and compared.

# %%
def all_members(k):
    return np.array(list(itertools.product([1.0, -1.0], repeat=k)))


def erm_exhaustive(k, X, y, chunk=1 << 14):
    """All minimisers of the empirical squared risk over the whole of F (2^k members)."""
    members = all_members(k)
    risk = np.concatenate([((y - predict(members[i:i + chunk], X)) ** 2).mean(1)
                           for i in range(0, len(members), chunk)])
    return members[np.isclose(risk, risk.min())], risk.min()


def erm_coordinatewise(k, X, y):
    """Minimisers from per-coordinate ERM (exact here: each input e_i involves only coordinate i)."""
    choices = []
    for i in range(k):
        loss = {s: float(((y - predict(np.where(np.arange(k) == i, s, 1.0), X)[0]) ** 2)[X[:, i] != 0].sum())
                for s in (1.0, -1.0)}
        best = min(loss.values())
        choices.append([s for s in (1.0, -1.0) if math.isclose(loss[s], best)])
    return np.array(list(itertools.product(*choices)))


def same_set(a, b):
    return {tuple(r) for r in a} == {tuple(r) for r in b}


solutions = {}
print(f"{'k':>3} {'alpha':>6} {'|D1|':>5} {'#argmin D1':>11} {'2^(alpha k)':>12} {'#argmin D1+D2':>14}"
      f" {'f12 == f*':>9} {'exhaustive':>10}")
for k in K_VALUES:
    for alpha in ALPHAS:
        if abs(alpha * k - round(alpha * k)) > 1e-9 or round(alpha * k) in (0, k):
            continue
        X, y, n1 = toy(k, alpha)
        f1_all = erm_coordinatewise(k, X[:n1], y[:n1])
        f12_all = erm_coordinatewise(k, X, y)
        checked = k <= EXHAUSTIVE_MAX_K
        if checked:
            ex1, _ = erm_exhaustive(k, X[:n1], y[:n1])
            ex12, _ = erm_exhaustive(k, X, y)
            assert same_set(ex1, f1_all) and same_set(ex12, f12_all), "the two ERMs disagree"
        unique_star = len(f12_all) == 1 and (f12_all[0] == 1).all()
        solutions[(k, alpha)] = dict(X=X, y=y, n1=n1, f1=f1_all, f12=f12_all)
        print(f"{k:>3} {alpha:>6.3f} {n1:>5} {len(f1_all):>11} {2 ** (k - n1):>12} {len(f12_all):>14}"
              f" {str(unique_star):>9} {'agrees' if checked else '(skipped)':>10}")

# %% [markdown]
# **Claim 1 holds.** On D1 ∪ D2 the minimiser is unique and equals f\* for every (k, α): f\* has zero
# risk and any wrong sign costs a loss of 4 on its input.
#
# **ERM on D1 is not unique**, a point the proof passes over: the αk coordinates that D1 never
# touches are unconstrained, so there are 2^{αk} minimisers, all with zero training risk. "f¹" is any
# of them, from f\* itself (all of D2's signs right) to the one with every D2 sign wrong. The rest of
# the lesson therefore checks each claim on **every** minimiser. Since all coordinates behave alike,
# a minimiser is characterised by m, the number of its D2 coordinates with the wrong sign
# (C(αk, m) minimisers share each m).

# %% [markdown]
# ## 4. Similarity and error of every minimiser
#
# For each minimiser f¹ we compute, on the inputs of D1 ∪ D2:
#
# * `sim` — the paper's score: Eq. 3 per input, averaged over inputs as in Eq. 4, by
#   `batch_similarity(f¹(X), f¹⁺²(X))`;
# * `MSE`, `MAE`, `0/1` — mean squared, mean absolute and 0/1 prediction error of ⟨w, f¹(x)⟩ against y;
# * `D2 preds` — the distinct values f¹ predicts on D2's inputs.

# %%
def evaluate(f1, f12, X, y, n1):
    F1, F12 = torch.as_tensor(features(f1, X)[0]), torch.as_tensor(features(f12, X)[0])
    pred = predict(f1, X)[0]
    return dict(m=int((f1[n1:] < 0).sum()),
                sim=batch_similarity(F1, F12),                         # Eq. 4 over D1 u D2
                mse=float(((y - pred) ** 2).mean()),
                mae=float(np.abs(y - pred).mean()),
                zero_one=float((pred != y).mean()),
                d2_preds=tuple(sorted(set(pred[n1:].tolist()))),
                v_match=float((f1 == f12).mean()),                     # fraction of correct v_i
                sim_d2=batch_similarity(F1[n1:], F12[n1:]),            # Eq. 4 over D2 only
                sim_d1=batch_similarity(F1[:n1], F12[:n1]))


records = []
for (k, alpha), sol in solutions.items():
    f12 = sol["f12"][0]
    for f1 in sol["f1"]:
        records.append(dict(k=k, alpha=alpha, **evaluate(f1, f12, sol["X"], sol["y"], sol["n1"])))


def table(k, alpha):
    rows = [r for r in records if r["k"] == k and r["alpha"] == alpha]
    print(f"k = {k}, alpha = {alpha:.3f}: {len(rows)} minimisers of the D1 risk")
    print(f"{'m':>3} {'count':>6} {'sim':>7} {'MSE':>6} {'MAE':>6} {'0/1':>6} {'D2 preds':>12} {'1-alpha':>8}")
    for m in sorted({r["m"] for r in rows}):
        group = [r for r in rows if r["m"] == m]
        r = group[0]
        assert all(math.isclose(g["sim"], r["sim"]) and g["mse"] == r["mse"] for g in group)
        print(f"{m:>3} {len(group):>6} {r['sim']:>7.3f} {r['mse']:>6.3f} {r['mae']:>6.3f} {r['zero_one']:>6.3f}"
              f" {str(r['d2_preds']):>12} {1 - alpha:>8.3f}")


for k, alpha in [(8, 0.25), (8, 0.5), (PLOT_K, 0.5)] if PLOT_K != 8 else [(8, 0.25), (8, 0.375), (8, 0.5)]:
    table(k, alpha)
    print()

# %% [markdown]
# The pattern is exact. For an input e_i both feature vectors point along e_i: f¹⁺²(e_i) = e_i and
# f¹(e_i) = s_i e_i, so Eq. 3 gives sim(e_i) = s_i. Averaging over the k inputs,
#
# $$\mathrm{sim} = 1 - \frac{2m}{k},\qquad \mathrm{MSE} = \frac{4m}{k},\qquad \mathrm{MAE} = \frac{2m}{k},\qquad 0/1 = \frac{m}{k},$$
#
# because each wrong coordinate predicts −1 against a label of 1 (squared loss 4, absolute loss 2).
# Hence, for every minimiser, **MAE = 1 − sim** and **MSE = 2 (1 − sim)**. The cell below checks
# these identities on all of them.

# %%
for r in records:
    k = r["k"]
    assert math.isclose(r["sim"], 1 - 2 * r["m"] / k, abs_tol=1e-6)
    assert math.isclose(r["mae"], 1 - r["sim"], abs_tol=1e-6)
    assert math.isclose(r["mse"], 2 * (1 - r["sim"]), abs_tol=1e-6)
    assert math.isclose(r["zero_one"], r["m"] / k)
print(f"identities hold on all {len(records)} minimisers over {len(solutions)} (k, alpha) settings")

# %% [markdown]
# ## 5. The claims, tested
#
# For each (k, α) the cell counts the minimisers whose similarity is below α (the theorem's
# hypothesis) and, among those, how many satisfy each claim.

# %%
print(f"{'k':>3} {'alpha':>6} {'min sim':>8} {'#sim<a':>7} {'some D2 v wrong':>16} {'all D2 v wrong':>15}"
      f" {'pred 0 on D2':>13} {'MSE>=1-a':>9} {'MAE>=1-a':>9} {'0/1>=1-a':>9} {'MAE==1-a':>9}")
claims = {}
for (k, alpha), sol in solutions.items():
    rows = [r for r in records if r["k"] == k and r["alpha"] == alpha]
    hyp = [r for r in rows if r["sim"] < alpha - 1e-9]
    n2 = k - sol["n1"]
    c = dict(n=len(hyp),
             some_wrong=sum(r["m"] >= 1 for r in hyp), all_wrong=sum(r["m"] == n2 for r in hyp),
             pred0=sum(r["d2_preds"] == (0.0,) for r in hyp),
             mse=sum(r["mse"] >= 1 - alpha - 1e-9 for r in hyp), mae=sum(r["mae"] >= 1 - alpha - 1e-9 for r in hyp),
             zo=sum(r["zero_one"] >= 1 - alpha - 1e-9 for r in hyp),
             mae_eq=sum(math.isclose(r["mae"], 1 - alpha) for r in hyp))
    claims[(k, alpha)] = c
    frac = lambda key: f"{c[key]}/{c['n']}"
    print(f"{k:>3} {alpha:>6.3f} {min(r['sim'] for r in rows):>8.3f} {c['n']:>7} {frac('some_wrong'):>16}"
          f" {frac('all_wrong'):>15} {frac('pred0'):>13} {frac('mse'):>9} {frac('mae'):>9} {frac('zo'):>9}"
          f" {frac('mae_eq'):>9}")
# f1 on D2 over *all* minimisers, not just those with sim < alpha:
print("values f1 predicts on D2, over all minimisers:", sorted({p for r in records for p in r["d2_preds"]}))

# %% [markdown]
# What the numbers say, claim by claim.
#
# **The hypothesis "similarity < α" is impossible for α ≤ 1/3.** The lowest similarity any minimiser
# reaches is 1 − 2α (every D2 sign wrong, m = αk), and 1 − 2α < α only when α > 1/3. For
# α ∈ {0.1, 0.125, 0.2, 0.25, 0.3, 1/3} the `#sim<a` column is 0: the theorem is vacuously true there
# and says nothing. At α = 1/3 (k = 12, full run) the worst minimiser has similarity exactly 1/3, not
# smaller.
#
# (With `LSRL_SMOKE=1` only a few (k, α) appear; the full run covers k up to 20 and α from 0.1 to 0.5.)
#
# **Claim 2 ("its v_{(1−α)k+1..k} are not correct") holds only as "not all correct".** Every
# minimiser with sim < α has at least one wrong D2 sign (trivially: sim < 1 needs m ≥ 1). It is false
# as "all of them are wrong": sim < α means m > (1 − α)k/2, which for α = 0.5 is m > k/4, so at k = 8
# the minimiser with 3 of 4 D2 signs wrong already qualifies. Where only the all-wrong minimiser
# qualifies (α = 0.375 with k = 8 or 16, α = 0.4 with k = 10: the bound m > (1−α)k/2 leaves only
# m = αk), both readings agree.
#
# **Claim 3 ("f¹ predicts 0 on all inputs of D2") is false for every minimiser.** f¹ predicts
# f_i(e_i) = 2σ(±1) − 1 = ±1 on e_i: +1 on a correct coordinate, −1 on a wrong one, never 0. The
# other coordinates do give 0 (that is what σ(0) = 0.5 is for), but the sum ⟨w, f¹(e_i)⟩ is carried
# by coordinate i alone. A prediction of 0 would need ⟨v_i, e_i⟩ = 0, i.e. v_i ∉ {e_i, −e_i}: not
# in F.
#
# **Claim 4 ("error at least 1 − α") holds for MSE and MAE, for the wrong reason, and fails for the
# 0/1 error.** Whenever sim < α, the identities give MAE = 1 − sim > 1 − α and MSE = 2(1 − sim) >
# 2(1 − α) ≥ 1 − α. So the bound is true with MAE (and is then tight as sim → α) and true but loose
# by a factor 2 with the ERM's own squared loss. It is *not* what the proof's own reasoning gives:
# "predicts 0 on D2" would give a loss of 1 on a fraction α of the inputs, an error of α, not 1 − α
# (section 6). The 0/1 error, (1 − sim)/2, can sit below 1 − α (e.g. k = 8, α = 0.5, m = 3:
# sim = 0.25, 0/1 = 0.375 < 0.5). The statement's equality "is 1 − α" never holds under the strict
# hypothesis: MAE = 1 − α exactly when sim = α.

# %% [markdown]
# ## 6. The proof's picture, made concrete
#
# The proof seems to picture a partial representation that is *silent* on D2: zero features there, so
# a prediction of 0. F cannot express that, but we can feed such features to the library to see what
# the proof's numbers would have been. The library's `cosine_similarity` gives a zero feature vector a
# similarity of 0 with any non-zero one (see its docstring in `functional.py`).

# %%
print(f"{'k':>3} {'alpha':>6} {'sim':>7} {'MSE':>6} {'MAE':>6} {'alpha':>6} {'1-alpha':>8}")
for (k, alpha), sol in solutions.items():
    if k != PLOT_K:
        continue
    X, y, n1 = sol["X"], sol["y"], sol["n1"]
    F12 = torch.as_tensor(features(sol["f12"][0], X)[0])
    silent = F12.clone()
    silent[n1:] = 0.0                      # f1 = f* on D1, zero features on D2
    pred = silent.numpy().sum(-1)
    print(f"{k:>3} {alpha:>6.3f} {batch_similarity(silent, F12):>7.3f} {((y - pred) ** 2).mean():>6.3f}"
          f" {np.abs(y - pred).mean():>6.3f} {alpha:>6.3f} {1 - alpha:>8.3f}")

# %% [markdown]
# A representation silent on D2 would have similarity 1 − α and error α (squared or absolute: a loss of
# 1 on αk of the k inputs). So even the proof's picture does not give "similarity < α ⇒ error
# ≥ 1 − α"; it gives the mirror image, *similarity 1 − α ↔ error α*: the theorem's α and 1 − α look
# swapped relative to it. The two coincide only at α = 1/2, where the silent representation has
# similarity exactly α (not below it) and error exactly 1 − α.

# %% [markdown]
# ## 7. Other readings of "similarity"
#
# The paper defines only the feature similarity of Eqs. 3–4. Other plausible readings change which
# claims can even apply:
#
# * **fraction of correct v_i** (parameter agreement): 1 − m/k ≥ 1 − α, which is never below α for
#   α ≤ 1/2. The hypothesis is always vacuous.
# * **Eq. 4 on D2's inputs only**: 1 − 2m/(αk), anywhere in [−1, 1]. Below α when m > (1 − α)αk/2.
# * **Eq. 4 on D1's inputs only**: always 1 (every minimiser fits D1), so useless as a signal.
# * **cosine of the stacked features** (all inputs' features as one long vector): each f(e_i) has norm
#   1, so this equals the per-input mean, 1 − 2m/k. Same as the paper's score here.

# %%
READINGS = {"sim (Eq. 4, D1+D2)": "sim", "fraction of correct v_i": "v_match", "Eq. 4 on D2 only": "sim_d2",
            "Eq. 4 on D1 only": "sim_d1"}
print(f"{'reading of similarity':<26} {'#minimisers with score < alpha':>31} {'of which MSE>=1-a':>18}"
      f" {'MAE>=1-a':>9}   (over all {len(records)} minimisers of all settings)")
for label, key in READINGS.items():
    hyp = [r for r in records if r[key] < r["alpha"] - 1e-9]
    print(f"{label:<26} {len(hyp):>31} {sum(r['mse'] >= 1 - r['alpha'] - 1e-9 for r in hyp):>18}"
          f" {sum(r['mae'] >= 1 - r['alpha'] - 1e-9 for r in hyp):>9}")

for k, alpha in [(PLOT_K, 0.25), (PLOT_K, 0.5)]:
    rows = [r for r in records if r["k"] == k and r["alpha"] == alpha]
    X = solutions[(k, alpha)]["X"]
    print(f"\nk = {k}, alpha = {alpha}:  m: sim | v_match | sim on D2 | sim on D1 | stacked cosine || MAE"
          f"   readings with score < alpha")
    for m in sorted({r["m"] for r in rows}):
        r = next(r for r in rows if r["m"] == m)
        f1 = next(f for f in solutions[(k, alpha)]["f1"] if (f < 0).sum() == m)
        stacked = float(cosine_similarity(torch.as_tensor(features(f1, X)[0]).reshape(1, -1),
                                          torch.as_tensor(features(np.ones(k), X)[0]).reshape(1, -1))[0])
        met = [label for label, key in READINGS.items() if r[key] < alpha - 1e-9]
        print(f"  m={m:>2}: {r['sim']:.3f} | {r['v_match']:.3f} | {r['sim_d2']:+.3f} | {r['sim_d1']:.3f} |"
              f" {stacked:.3f} || {r['mae']:.3f}   {'; '.join(met) or '-'}")

# %% [markdown]
# With the D2-only reading the hypothesis is met far more often, also for small α, but the error
# over D1 ∪ D2 is then MAE = 2m/k = α(1 − sim_D2) ≤ 2α, below 1 − α whenever α < 1/3: claim 4 fails
# for many of those minimisers (the table's counts). The fraction-of-correct-v_i reading never meets
# the hypothesis for α ≤ 1/2, and the D1-only score is always 1. The stacked cosine equals the paper's
# score here. So the paper's own score, Eq. 4 over all of D1 ∪ D2, is the reading under which the
# bound survives.

# %% [markdown]
# ## 8. The picture, checked against the enumeration
#
# The figure at the top of the lesson drew, for k = `PLOT_K`, one dot per group of minimisers with the
# same m, from `minimiser_groups`. Here the same groups come from the exhaustive and coordinate-wise
# ERM of section 3 and the `evaluate` of section 4: the counts, similarities and errors must agree.

# %%
for alpha in plot_alphas:
    if (PLOT_K, alpha) not in solutions:
        continue
    rows = [r for r in records if r["k"] == PLOT_K and r["alpha"] == alpha]
    drawn = minimiser_groups(PLOT_K, alpha)
    for m, (count, sim, mse, mae, zero_one) in drawn.items():
        group = [r for r in rows if r["m"] == m]
        assert len(group) == count and all(math.isclose(r["sim"], sim, abs_tol=1e-9) and r["mse"] == mse
                                           and r["mae"] == mae and r["zero_one"] == zero_one for r in group)
    print(f"k = {PLOT_K}, alpha = {alpha:.3g}: the figure's {len(drawn)} groups = the enumeration's "
          f"{len(rows)} minimisers")

# %% [markdown]
# ## 9. Verdict
#
# | claim (App. D) | verdict on the numbers | why |
# |---|---|---|
# | f¹⁺² = f\* | **holds**, unique minimiser | f\* has zero risk; each wrong sign costs 4 on its input |
# | f¹ (ERM on D1) | **not unique**: 2^{αk} minimisers | the αk coordinates of D2 are unconstrained by D1 |
# | sim < α can happen | **only for α > 1/3** | lowest possible similarity is 1 − 2α |
# | sim < α ⇒ D2's v_i "not correct" | **holds as "not all correct"**; false as "all wrong" (e.g. k = 8, α = 0.5, m = 3) | sim < α ⇔ m > (1 − α)k/2, not m = αk |
# | f¹ predicts 0 on all of D2 | **false** for every minimiser | f_i(e_i) = ±1; only the *other* coordinates give 0 |
# | error ≥ 1 − α (proof) | **holds** for MAE (tight) and MSE (loose by 2); **fails** for 0/1 error | MAE = 1 − sim, MSE = 2(1 − sim), 0/1 = (1 − sim)/2 |
# | error = 1 − α (statement) | **never** under sim < α | equality needs sim = α |
#
# A correct statement for this construction, which the cells above verify exactly: *for every ERM
# solution f¹ on D1, MAE(f¹; D1 ∪ D2) = 1 − sim(f¹, f¹⁺²; D1 ∪ D2) and MSE = 2(1 − sim). In
# particular sim < α implies MAE > 1 − α and MSE > 2(1 − α); the hypothesis is satisfiable iff
# α > 1/3.* The conclusion the paper draws — a low feature similarity to the better-trained
# representation signals a bad partial representation — is, for this toy, true, and even
# quantitatively exact; the proof's intermediate step (prediction 0 on D2) is not how it comes about.

# %% [markdown]
# ## Exercises
#
# 1. **Sigmoid instead of ReLU.** Replace `sigma` by the logistic function (which has σ(0) = 0.5 by
#    itself). Is ERM on D1 ∪ D2 still f\*? Redo the table of section 4: what is the relation between
#    similarity and MSE now?
# 2. **A third option.** Allow v_i ∈ {e_i, −e_i, 0} (a "silent" coordinate). Which minimisers does
#    ERM on D1 now have, and does the proof's "predicts 0 on D2" become true for some of them? What
#    do similarity and error become (recall how `cosine_similarity` treats a zero vector)?
# 3. **Noisy labels.** Flip the label of one input of D1 to −1. How many minimisers does ERM on D1
#    have, and does MAE = 1 − sim survive?
# 4. **Which α would you state?** Rewrite Theorem 1 with the bound the numbers support, for the MSE
#    the proof's ERM actually minimises, and prove it in three lines from sim = 1 − 2m/k.
# 5. Lesson 01 measures the same similarity between a deployed and an online Q-network; in
#    [`exercises/ex01_fix_and_feature`](../exercises/ex01_fix_and_feature.ipynb) you write sim(B)
#    yourself and the feature criterion that thresholds it.

# %% [markdown]
# ## Self-check
#
# Answer each question for yourself before you open its answer.
#
# **Q1.** How many minimisers does ERM on D1 have, and why?
#
# <details><summary>Answer</summary>
#
# 2^{αk}: D1 never touches the αk coordinates of D2, so their signs are unconstrained and every choice
# has zero training risk.
#
# </details>
#
# **Q2.** What is the exact relation between the similarity and the errors of a minimiser f¹ with m
# wrong D2 signs?
#
# <details><summary>Answer</summary>
#
# sim = 1 − 2m/k, MAE = 2m/k = 1 − sim, MSE = 4m/k = 2(1 − sim) and the 0/1 error m/k = (1 − sim)/2.
#
# </details>
#
# **Q3.** For which α can the theorem's hypothesis "similarity < α" hold at all?
#
# <details><summary>Answer</summary>
#
# Only for α > 1/3: the lowest possible similarity is 1 − 2α (every D2 sign wrong), and 1 − 2α < α needs
# α > 1/3.
#
# </details>
#
# **Q4.** Is the proof's step "f¹ predicts 0 on all inputs of D2" true?
#
# <details><summary>Answer</summary>
#
# No, for no minimiser: f¹(e_i) has coordinate i equal to ±1, so f¹ predicts ±1 on e_i. Only the *other*
# coordinates are 2σ(0) − 1 = 0.
#
# </details>
#
# **Q5.** How does the theorem connect to the feature criterion of the RL lessons?
#
# <details><summary>Answer</summary>
#
# The deployed network plays f¹ (fitted to the data up to its deployment), the online network f¹⁺²
# (fitted to everything since), and the recent batch B is the data they are compared on. If a low
# similarity there means f¹ predicts badly — in the toy it does, exactly — then deploying when sim(B) ≤
# σ_f replaces a representation that has become bad.
#
# </details>
