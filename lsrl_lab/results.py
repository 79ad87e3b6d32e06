"""Tables over many runs: the RSI table of one env, and Table 1's row for a domain (paper Eq. 2, Table 1; protocol §5).

Rows come in the paper's order (each criterion's `order`); a criterion that is not registered in this
process sorts last. A row is a criterion, or a named ablation of one (`criteria.row`: the info runs in
the paper text's form are the row "info-text", beside "info").
"""

from __future__ import annotations

import numpy as np

from . import criteria, domains, metrics
from .errors import LsrlError
from .runs import RunResult

__all__ = ["summarize", "format_table", "summarize_domain", "format_domain_table", "domain_table", "group_by_env",
           "row_of", "intervals"]


def row_of(result: RunResult) -> str:
    """The table row of a run: its criterion, or its criterion's named ablation ("info-text")."""
    return criteria.row(result.config.criterion, result.config.criterion_params)


def summarize(results: list[RunResult], reference: str = "none", sigma: float = 0.2) -> list[dict]:
    """One row per criterion: seed-averaged R and C, and RSI under both conventions for C-hat (protocol §1).

    RSI (none-run) uses the measured cost of the reference run; RSI (env-steps) uses K minus the
    warm-up, the paper's GYMIC/MuJoCo convention.
    """
    by_crit: dict[str, list[RunResult]] = {}
    for r in results:
        by_crit.setdefault(row_of(r), []).append(r)
    if reference not in by_crit:
        raise LsrlError(f"RSI needs the {reference!r} runs as its reference; include criterion {reference!r}")
    ref = by_crit[reference]
    ref_reward = float(np.mean([r.final_reward for r in ref]))
    ref_cost = float(np.mean([r.switching_cost for r in ref]))
    env_steps = float(np.mean([r.config.total_steps - r.config.agent.learning_starts for r in ref]))
    rows = []
    for crit, runs in sorted(by_crit.items(), key=lambda item: criteria.row_order(item[0])):
        reward = float(np.mean([r.final_reward for r in runs]))
        cost = float(np.mean([r.switching_cost for r in runs]))
        rows.append({"criterion": crit, "seeds": len(runs), "reward": reward,
                     "reward_std": float(np.std([r.final_reward for r in runs])), "cost": cost,
                     "rsi": metrics.rsi(reward, cost, ref_reward, ref_cost, sigma=sigma),
                     "rsi_env_steps": metrics.rsi(reward, cost, ref_reward, env_steps, sigma=sigma)})
    return rows


def format_table(rows: list[dict]) -> str:
    """The RSI table as aligned text."""
    head = f"{'criterion':<11} {'seeds':>5} {'reward (last 10%)':>18} {'switching cost':>15} " \
           f"{'RSI':>6} {'RSI (C=K)':>10}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['criterion']:<11} {r['seeds']:>5} {r['reward']:>11.2f} ± {r['reward_std']:<4.2f} "
                     f"{r['cost']:>15.1f} {r['rsi']:>6.2f} {r['rsi_env_steps']:>10.2f}")
    return "\n".join(lines)


def summarize_domain(results: list[RunResult], reference: str = "none", sigma: float = 0.2,
                     score: str = "raw", log: bool = True) -> list[dict]:
    """Table 1 for a domain: per env, seed-averaged R and C; RSI per env; its average over the envs.

    One row per criterion with `rsi` (C-hat = the None run's measured cost) and `rsi_env_steps`
    (C-hat = K minus the warm-up), each the mean over envs, `per_env` RSI values, the envs counted
    and the mean switching cost relative to None's. Every env needs the same criteria. On Atari,
    `score` says on which scale RSI's reward test is taken: "raw" game scores (the default) or "hns",
    human-normalised ones; the paper does not say, and the test is not shift-invariant, so the two can
    differ (protocol §5). `log=False` gives the no-log RSI of App. C.1 instead of Eq. 2's.
    """
    by_env = group_by_env(results)
    table, steps = domain_table(results, reference, score)
    try:
        measured = metrics.rsi_table(table, reference=reference, sigma=sigma, log=log)
        per_step = metrics.rsi_table(table, reference=reference, sigma=sigma, log=log, ref_cost=steps)
    except ValueError as e:
        raise LsrlError(f"cannot average RSI over the domain: {e}") from None
    rows = []
    for crit in sorted(measured, key=criteria.row_order):
        rel = [table[e][crit][1] / max(table[e][reference][1], 1.0) for e in table]
        row = {"criterion": crit, "envs": len(table), "cost_vs_reference": float(np.mean(rel)),
               "rsi": measured[crit]["average"], "rsi_env_steps": per_step[crit]["average"],
               "per_env": measured[crit]["per_task"]}
        if all(domains.of(e).human_score for e in table):  # Atari: R as human-normalised scores too
            hns = np.array([_reward(e, by_env[e], "hns", crit) for e in table])
            row.update(hns_mean=float(hns.mean()), hns_median=float(np.median(hns)))
        rows.append(row)
    return rows


def group_by_env(results: list[RunResult]) -> dict[str, list[RunResult]]:
    """The runs of each env, in the order the envs first appear."""
    by_env: dict[str, list[RunResult]] = {}
    for r in results:
        by_env.setdefault(r.config.env, []).append(r)
    if not by_env:
        raise LsrlError("no runs to summarize")
    return by_env


def domain_table(results: list[RunResult], reference: str = "none",
                 score: str = "raw") -> tuple[dict[str, dict[str, tuple[float, float]]], dict[str, float]]:
    """{env: {criterion: (seed-mean R, seed-mean C)}} as `metrics.rsi_table` takes it, and each env's
    K minus warm-up (the env-steps convention for C-hat)."""
    if score not in ("raw", "hns"):
        raise LsrlError(f"score must be 'raw' or 'hns', got {score!r} (hns: human-normalised Atari scores)")
    table, steps = {}, {}
    for env, runs in group_by_env(results).items():
        crits: dict[str, list[RunResult]] = {}
        for r in runs:
            crits.setdefault(row_of(r), []).append(r)
        if reference not in crits:
            raise LsrlError(f"{env}: RSI needs the {reference!r} runs as its reference")
        table[env] = {c: (_reward(env, rs, score), float(np.mean([r.switching_cost for r in rs])))
                      for c, rs in crits.items()}
        steps[env] = float(np.mean([r.config.total_steps - r.config.agent.learning_starts for r in crits[reference]]))
    return table, steps


def _reward(env: str, runs: list[RunResult], score: str, criterion: str | None = None) -> float:
    """Seed-mean R of these runs (of `criterion`, if given), raw or human-normalised (Atari)."""
    rewards = [r.final_reward for r in runs if criterion is None or row_of(r) == criterion]
    mean = float(np.mean(rewards))
    if score == "hns":
        human_score = domains.of(env).human_score
        if human_score is None:
            raise LsrlError(f"score='hns' is for Atari games only, got env {env!r} (use score='raw')")
        return human_score(env.partition(":")[2], mean)
    return mean


def format_domain_table(rows: list[dict]) -> str:
    """The domain RSI table (Table 1's row for one domain) as aligned text."""
    hns = all("hns_mean" in r for r in rows)
    head = f"{'criterion':<11} {'envs':>5} {'cost / None':>12} {'avg RSI':>8} {'avg RSI (C=K)':>14}"
    head += f" {'mean HNS':>9} {'median HNS':>11}" if hns else ""
    lines = [head, "-" * len(head)]
    for r in rows:
        line = (f"{r['criterion']:<11} {r['envs']:>5} {r['cost_vs_reference']:>12.4f} {r['rsi']:>8.2f} "
                f"{r['rsi_env_steps']:>14.2f}")
        lines.append(line + (f" {r['hns_mean']:>9.3f} {r['hns_median']:>11.3f}" if hns else ""))
    return "\n".join(lines)


def intervals(results: list[RunResult], reference: str = "none", sigma: float = 0.2, reps: int = 2_000,
              level: float = 0.95, seed: int = 0) -> list[dict]:
    """Stratified-bootstrap intervals over runs (`metrics.stratified_bootstrap`; beyond the paper's t-tests).

    One row per task and criterion: the runs, R's seed mean, R's interquartile mean with its interval,
    and RSI (C-hat = the reference runs' measured cost) with its interval, the criterion's runs and the
    reference's resampled together (each stratum a task x criterion). Then one row per criterion with
    task "all": the domain-average RSI over the tasks holding both, the strata of every task resampled.
    """
    by_env = {env: {} for env in group_by_env(results)}
    for r in results:
        by_env[r.config.env].setdefault(row_of(r), []).append((r.final_reward, float(r.switching_cost)))
    for env, rows in by_env.items():
        if reference not in rows:
            raise LsrlError(f"{env}: RSI needs the {reference!r} runs as its reference")

    def env_rsi(data, env, crit):
        c, ref = data[(env, crit)], data[(env, reference)]
        return metrics.rsi(c[:, 0].mean(), c[:, 1].mean(), ref[:, 0].mean(), ref[:, 1].mean(), sigma=sigma)

    strata = {(env, crit): runs for env, rows in by_env.items() for crit, runs in rows.items()}
    out = []
    names = sorted({c for rows in by_env.values() for c in rows}, key=criteria.row_order)
    for env, rows in by_env.items():
        for crit in [n for n in names if n in rows]:
            key = (env, crit)
            iq = metrics.stratified_bootstrap({key: strata[key]}, lambda d: metrics.iqm(d[key][:, 0]), reps, level,
                                              seed)
            rs = metrics.stratified_bootstrap({key: strata[key], (env, reference): strata[(env, reference)]},
                                              lambda d: env_rsi(d, env, crit), reps, level, seed)
            out.append({"env": env, "criterion": crit, "seeds": len(strata[key]),
                        "reward_mean": float(np.mean([x[0] for x in strata[key]])), "reward_iqm": iq[0],
                        "reward_ci": iq[1:], "rsi": rs[0], "rsi_ci": rs[1:]})
    for crit in names:
        envs = [e for e, rows in by_env.items() if crit in rows]
        keys = {k: strata[k] for e in envs for k in ((e, crit), (e, reference))}
        avg = metrics.stratified_bootstrap(keys, lambda d: np.mean([env_rsi(d, e, crit) for e in envs]),
                                           reps, level, seed)
        out.append({"env": "all", "criterion": crit, "envs": len(envs), "rsi": avg[0], "rsi_ci": avg[1:]})
    return out
