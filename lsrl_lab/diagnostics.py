"""The Fig. 2 diagnostic: how much one gradient update changes the policy vs the features (Sec. 5.3).

Under "None" the deployed network is synced with the online one after every update, so right before
each deployment the two differ by exactly one training update. The None criterion's probe
(`probe_every`, criteria/none.py) measures there, on a batch of recent states, (i) the action difference
delta (the policy criterion's statistic: the fraction of mismatched greedy actions, or the KL for SAC)
and (ii) the feature similarity sim(B) (Eq. 4, the feature criterion's statistic), and the run keeps the
record. `update_differences(config)` trains such a run; `from_run(run)` reads the record of a finished
one (the shipped Pong "learn" run of None has one). The paper's observation on Pong: delta fluctuates
strongly while sim(B) stays smooth and close to 1. `plots.plot_update_differences` draws it.
Taught in notebooks/03_atari.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .criteria.none import UPDATE_DIFFERENCES
from .errors import LsrlError


@dataclass
class UpdateDifferences:
    """One measurement per probed update: env step, action difference, feature similarity."""

    steps: np.ndarray
    action_difference: np.ndarray
    feature_similarity: np.ndarray
    run: object = None
    """The `RunResult` of the None run that was probed."""


def from_run(run) -> UpdateDifferences:
    """The Fig. 2 record a None run kept (a `RunResult`, e.g. from `load_run`)."""
    if UPDATE_DIFFERENCES not in run.records:
        raise LsrlError(f"run {run.config.env}/{run.config.criterion}/seed{run.config.seed} kept no Fig. 2 record; "
                        f"it is kept by criterion 'none' with probe_every > 0 (--set probe_every=100)")
    rec = np.asarray(run.records[UPDATE_DIFFERENCES], dtype=np.float64).reshape(-1, 3)
    return UpdateDifferences(rec[:, 0].astype(np.int64), rec[:, 1], rec[:, 2], run=run)


def update_differences(config, every: int = 1, batch_size: int = 512, recent: int = 10_000,
                       progress: bool = True) -> UpdateDifferences:
    """Train `config` (criterion "none") and record Fig. 2's two curves every `every` updates."""
    from .runs import train

    if config.criterion != "none":
        raise LsrlError(f"Fig. 2 is measured under criterion 'none' (deployed synced after every update); "
                        f"got {config.criterion!r}. Build the config with criterion='none'.")
    params = {**config.criterion_params, "probe_every": every, "probe_batch": batch_size, "probe_recent": recent}
    return from_run(train(dataclasses.replace(config, criterion_params=params), progress=progress))
