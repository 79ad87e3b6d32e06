"""The deployed side of Policy and Feature taken from acting (agents/acting.py, criteria/base.py `deployed`).

The contract: what the deployed network computed when it acted equals a recomputation over the check's
batch up to the round-off of a batch of 1 against a batch of many; a state acted on before the last
deployment is recomputed; on smoke runs of every domain each check decides as the recomputing path does
on the same batch (so the run is the recomputing path's run, which GYMIC checks whole); a run killed and
resumed with the record is bit-identical.
"""

from dataclasses import dataclass

import numpy as np
import pytest
import torch

import lsrl_lab
from conftest import assert_same_run
from lsrl_lab.agents.acting import ActingRecord
from lsrl_lab.criteria.feature import Feature, feature_similarity
from lsrl_lab.criteria.policy import Policy, policy_difference
from lsrl_lab.interface import Draw

ENVS = {"gymic": ("gymic", {}), "atari": ("atari:Pong", {}), "mujoco": ("mujoco:Hopper", {})}


# --- the record, by hand ---------------------------------------------------------------------------------

def _commit(record, slot, value):
    record.stash({"policy": torch.tensor([[float(value)]])})
    record.commit(slot)


def test_the_record_serves_what_it_holds_under_the_current_deployment_and_computes_the_rest():
    record = ActingRecord(replay_capacity=10, device=torch.device("cpu"))
    record.remember("policy", window=3)
    for slot, value in [(0, 10), (1, 11), (2, 12), (3, 13)]:  # window 3: slot 0 is evicted by slot 3
        _commit(record, slot, value)
    asked = []

    def compute(rows):
        asked.append(rows.copy())
        return torch.full((int(rows.sum()), 1), -1.0)

    out = record.outputs(np.array([3, 0, 1, 2]), "policy", compute)
    assert out[:, 0].tolist() == [13, -1, 11, 12] and [r.tolist() for r in asked] == [[False, True, False, False]]
    assert (record.hits, record.misses) == (3, 1)

    record.forget(2)                         # slot 2 now holds an episode's final frame
    record.deployed_changed()                # and a new network is deployed
    _commit(record, 4, 14)                   # acted on by the new one
    out = record.outputs(np.array([4, 3, 2]), "policy", compute)
    assert out[:, 0].tolist() == [14, -1, -1] and asked[-1].tolist() == [False, True, True]

    record.commit(5)                         # nothing stashed (SAC's uniform warm-up): slot 5 is not held
    assert record.outputs(np.array([5]), "policy", compute)[0, 0] == -1


def test_the_record_round_trips_through_its_state_and_refuses_late_setup():
    record = ActingRecord(replay_capacity=8, device=torch.device("cpu"))
    record.remember("policy", window=4)
    for slot in range(6):
        _commit(record, slot, slot)
    record.deployed_changed()
    _commit(record, 6, 6)
    again = ActingRecord(replay_capacity=8, device=torch.device("cpu"))
    again.remember("policy", window=4)
    again.load_state_dict(record.state_dict())
    never = lambda rows: torch.full((int(rows.sum()), 1), -1.0)  # noqa: E731
    slots = np.arange(8)
    assert torch.equal(again.outputs(slots, "policy", never), record.outputs(slots, "policy", never))
    assert again.outputs(slots, "policy", never)[:, 0].tolist() == [-1] * 6 + [6, -1]
    with pytest.raises(RuntimeError, match="before the first step"):
        record.remember("encoder", window=4)


# --- the agents: the record against a recomputation ----------------------------------------------------------

def _both_ways(base):
    """A criterion that computes its statistic from the record and afresh at every check, and keeps both."""

    @dataclass
    class BothWays(base):
        def bind(self, view, rng):
            super().bind(view, rng)
            self.pairs = []

        def statistic(self, states):
            assert isinstance(states, Draw)
            fresh = (policy_difference(self.view, states.states) if base is Policy
                     else feature_similarity(self.view, states.states, self.layer))
            kept = super().statistic(states)
            self.pairs.append((kept, fresh, self.triggered(kept), self.triggered(fresh)))
            return kept

    return BothWays


@pytest.mark.parametrize("domain", ENVS)
@pytest.mark.parametrize("base", [Policy, Feature], ids=["policy", "feature"])
def test_the_deployed_side_from_acting_gives_the_recomputing_paths_decisions(domain, base):
    """At every check of a smoke run, the statistic from the record against the one recomputed on the same
    batch: equal up to round-off, and the same decision, so the run is the recomputing path's run."""
    env, extra = ENVS[domain]
    schedule = {"check": "periodic"} if base is Feature else {}  # a check every 32 steps, not one per episode
    config = lsrl_lab.make_config(env, base.name, preset="smoke", deployed="acting", **schedule, **extra)
    criterion = _both_ways(base)(**config.make_criterion().params())
    lsrl_lab.train(config, criterion=criterion, progress=False)
    assert len(criterion.pairs) >= 10 and criterion.view.acting.hits > 0, "too little was checked"
    kept, fresh, kept_fires, fresh_fires = map(np.array, zip(*criterion.pairs))
    np.testing.assert_allclose(kept, fresh, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(kept_fires, fresh_fires)


@pytest.mark.parametrize("criterion", ["policy", "feature"])
def test_a_gymic_run_from_acting_is_the_recomputing_run(criterion):
    recompute, acting = (lsrl_lab.train(lsrl_lab.make_config("gymic", criterion, preset="smoke", deployed=mode),
                                        progress=False) for mode in ("recompute", "acting"))
    assert len(recompute.trace) > 0
    np.testing.assert_array_equal(acting.switch_steps, recompute.switch_steps)
    np.testing.assert_array_equal(acting.switch_forced, recompute.switch_forced)
    np.testing.assert_array_equal(acting.trace[:, 0], recompute.trace[:, 0])
    np.testing.assert_allclose(acting.trace[:, 1], recompute.trace[:, 1], rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(acting.eval_curve, recompute.eval_curve)


def test_draw_replay_and_a_view_without_a_record_recompute():
    config = lsrl_lab.make_config("gymic", "feature", preset="smoke", deployed="acting", draw="replay")
    criterion = config.make_criterion()
    lsrl_lab.train(config, criterion=criterion, progress=False)
    assert not criterion.view.acting.active and criterion.view.acting.hits == 0


def test_a_run_killed_and_resumed_with_the_record_is_bit_identical(tmp_path):
    config = lsrl_lab.make_config("gymic", "feature", preset="smoke", deployed="acting", check="periodic",
                                  checkpoint_every=300)
    reference = lsrl_lab.train(config, tmp_path / "ref", progress=False)
    from test_checkpoints import _crash_at
    _crash_at(config, tmp_path / "run", 700)
    resumed = lsrl_lab.train(config, tmp_path / "run", progress=False, resume=True)
    assert_same_run(reference, resumed)


def test_a_batch_criterion_that_names_no_layer_refuses_acting_in_one_line():
    from lsrl_lab.criteria.base import BatchCriterion
    from lsrl_lab.errors import LsrlError

    @dataclass
    class Mine(BatchCriterion):
        name, label, order = "mine", "Mine", 9

        def statistic(self, states):
            return 0.0

        def triggered(self, value):
            return False

    Mine()  # recomputing needs no layer
    with pytest.raises(LsrlError, match="does not say which layer .* use deployed='recompute'"):
        Mine(deployed="acting")
