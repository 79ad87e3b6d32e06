"""Tests of Algorithm 1 (lsrl_lab.loop) and of whole runs (lsrl_lab.train, save_run / load_run).

Part 1 drives the loop with a fake env, agent and criterion whose every step is worked out by hand.
Part 2 trains deterministic Rainbow on GYMIC under each criterion (preset "smoke", ~3-5 s a run, each
run once per module) and checks each switch log against the rule its criterion states.
"""

import json
import os
import shutil
from types import SimpleNamespace

import numpy as np
import pytest

import lsrl_lab
from conftest import SWITCH_RULES, assert_same_run, episode_ends, expected_switches
from lsrl_lab.criteria.base import Criterion, Decision
from lsrl_lab.errors import LsrlError
from lsrl_lab.loop import SwitchLog, run
from lsrl_lab.replay import FrameStack
from lsrl_lab.runs import load_run, load_runs, save_run

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("loop")

# ======================================================================== part 1: the loop by hand


def test_framestack_zeros_before_the_first_frame():
    fs = FrameStack(3, (2,))
    np.testing.assert_array_equal(fs.reset([1, 1]), [[0, 0], [0, 0], [1, 1]])
    np.testing.assert_array_equal(fs.push([2, 2]), [[0, 0], [1, 1], [2, 2]])
    np.testing.assert_array_equal(fs.push([3, 3]), [[1, 1], [2, 2], [3, 3]])
    out = fs.push([4, 4])
    np.testing.assert_array_equal(out, [[2, 2], [3, 3], [4, 4]])
    out[:] = 9  # a copy: the caller cannot corrupt the stack
    np.testing.assert_array_equal(fs.reset([5, 5]), [[0, 0], [0, 0], [5, 5]])


def test_switchlog_cost():
    log = SwitchLog()
    assert log.cost == 0
    log.steps += [4, 9]
    assert log.cost == 2


class ThreeStepEnv:
    """Episodes of exactly 3 steps; the frame is the episode timestep, reward 1 per step."""

    observation_space = SimpleNamespace(shape=(1,), dtype=np.float32)

    def reset(self, seed=None):
        self.h = 0
        return np.array([0.0], dtype=np.float32), {}

    def step(self, action):
        self.h += 1
        return np.array([float(self.h)], dtype=np.float32), 1.0, self.h == 3, False, {}


class ScriptedAgent:
    """Learns at the steps given; records what the loop hands it."""

    stack = 2
    frame_dtype = np.float32

    def __init__(self, learn_at):
        self.learn_at = set(learn_at)
        self.updates, self.deploys, self.observed = 0, [], []

    def act(self, obs, deterministic=False):
        return 0

    def observe(self, obs, action, reward, next_frame, h, terminated, truncated):
        self.observed.append((obs.copy(), reward, float(next_frame[0]), h, terminated, truncated))

    def update(self, step):
        if step in self.learn_at:
            self.updates += 1
            return True
        return False

    def deploy(self):
        self.deploys.append(self.updates)


class ScriptedCriterion(Criterion):
    name = "scripted"

    def __init__(self, say_yes_at, statistic_at=()):
        self.say_yes_at, self.statistic_at = set(say_yes_at), set(statistic_at)
        self.seen, self.switched = [], []

    def decide(self, t):
        self.seen.append(t)
        return Decision(t.step in self.say_yes_at, statistic=float(t.step) if t.step in self.statistic_at else None)

    def on_switch(self, step):
        self.switched.append(step)


def test_loop_by_hand():
    # The agent learns at steps 4, 6, 8; the criterion says yes at 2, 4, 5, 6, 9, 10.
    # step 2: no update yet -> no switch | 4: update at 4 -> SWITCH | 5: nothing new -> no
    # 6: update at 6 -> SWITCH | 9: update at 8 -> SWITCH | 10: nothing new since 9 -> no
    agent = ScriptedAgent(learn_at=[4, 6, 8])
    crit = ScriptedCriterion(say_yes_at=[2, 4, 5, 6, 9, 10], statistic_at=[5, 9])
    out = run(agent, crit, ThreeStepEnv(), ThreeStepEnv(), total_steps=10, eval_every=4, eval_episodes=2)
    assert out.switches.steps == [4, 6, 9]
    assert out.switches.forced == [False, False, False]
    assert out.switches.statistic == [None, None, 9.0]
    assert crit.switched == [4, 6, 9]                # on_switch only after real switches
    assert agent.deploys == [1, 2, 3]                # deployed right after updates 1, 2, 3
    assert (out.switches.trace_steps, out.switches.trace_values) == ([5, 9], [5.0, 9.0])
    assert out.updates == 3
    # what the criterion saw at each step: k, h, episode end, updates since the last deployment
    assert [t.step for t in crit.seen] == list(range(1, 11))
    assert [t.h for t in crit.seen] == [0, 1, 2, 0, 1, 2, 0, 1, 2, 0]
    assert [t.episode_end for t in crit.seen] == [False, False, True] * 3 + [False]
    # updates: 4 -> 1 (deployed -> 0), 6 -> 1 (deployed), 8 -> 1 until deployed at 9
    assert [t.updates_since_deploy for t in crit.seen] == [0, 0, 0, 1, 0, 1, 0, 1, 1, 0]
    # the stacked observations the deployed policy acted on (stack 2, zeros before the episode)
    obs = [o[0][:, 0].tolist() for o in agent.observed]
    assert obs == [[0, 0], [0, 1], [1, 2]] * 3 + [[0, 0]]
    assert [o[2] for o in agent.observed] == [1, 2, 3] * 3 + [1]          # next frames
    assert [o[4] for o in agent.observed] == [False, False, True] * 3 + [False]
    # training episodes end at steps 3, 6, 9 with return 3; evaluations at 0, 4, 8 and the last step
    np.testing.assert_array_equal(out.episode_returns, [[3, 3], [6, 3], [9, 3]])
    np.testing.assert_array_equal(out.eval_curve, [[0, 3], [4, 3], [8, 3], [10, 3]])


def test_loop_never_switches_without_updates():
    agent = ScriptedAgent(learn_at=[])
    crit = ScriptedCriterion(say_yes_at=range(1, 31))
    out = run(agent, crit, ThreeStepEnv(), ThreeStepEnv(), total_steps=30, eval_every=100, eval_episodes=1)
    assert out.switches.cost == 0 and agent.deploys == [] and crit.switched == []



class LivesEnv(ThreeStepEnv):
    """Atari-like: every 3-step agent episode is a life; a game is 2 lives (info["game_over"])."""

    lives = 0

    def step(self, action):
        frame, reward, terminated, truncated, info = super().step(action)
        if terminated:
            self.lives += 1
            info = {"game_over": self.lives % 2 == 0}
        return frame, reward, terminated, truncated, info


class DeterministicFlagAgent(ScriptedAgent):
    def __init__(self):
        super().__init__(learn_at=[])
        self.flags = []

    def act(self, obs, deterministic=False):
        self.flags.append(deterministic)
        return 0


def test_loop_logs_game_returns_across_life_losses_and_evaluates_deterministically():
    agent = DeterministicFlagAgent()
    out = run(agent, ScriptedCriterion(()), LivesEnv(), ThreeStepEnv(), total_steps=12, eval_every=100,
              eval_episodes=1)
    # agent episodes end at 3, 6, 9, 12 (h restarts: the criterion saw h = 0, 1, 2 each life);
    # games (2 lives, 6 reward) end at 6 and 12
    np.testing.assert_array_equal(out.episode_returns, [[6, 6], [12, 6]])
    assert [o[3] for o in agent.observed] == [0, 1, 2] * 4
    # 3 eval steps at k = 0, 12 acted deterministically; the 12 training steps did not
    assert agent.flags == [True] * 3 + [False] * 12 + [True] * 3

def test_eval_max_steps_cuts_each_evaluation_episode():
    """ThreeStepEnv pays 1 per step and ends at step 3: a cap of 2 scores 2 per episode, no cap 3."""
    from lsrl_lab.loop import evaluate
    agent = DeterministicFlagAgent()
    assert evaluate(agent, ThreeStepEnv(), episodes=2, seed=0) == 3.0
    assert evaluate(agent, ThreeStepEnv(), episodes=2, seed=0, max_steps=2) == 2.0
    assert evaluate(agent, ThreeStepEnv(), episodes=2, seed=0, max_steps=5) == 3.0   # the env ends first
    out = run(agent, ScriptedCriterion(()), LivesEnv(), ThreeStepEnv(), total_steps=6, eval_every=100,
              eval_episodes=1, eval_max_steps=1)
    np.testing.assert_array_equal(out.eval_curve, [[0, 1.0], [6, 1.0]])


def test_the_cap_is_part_of_a_run_and_an_uncapped_name_is_unchanged():
    capped = lsrl_lab.make_config("atari:Pong", "none", preset="smoke")
    assert capped.run.eval_max_steps == 200
    assert lsrl_lab.make_config("gymic", "none", preset="smoke").run.eval_max_steps == 0
    assert lsrl_lab.runs.run_name(capped) == "atari-Pong-none-smoke-seed0"
    assert lsrl_lab.runs.run_name(lsrl_lab.make_config("atari:Pong", "none", preset="smoke", eval_max_steps=0)) \
        != "atari-Pong-none-smoke-seed0"
    # folders named before the field existed (here a shipped override run) keep their names
    name = "atari-Pong-info-quick-seed0-b84cd01f"
    shipped = load_run(os.path.join(os.path.dirname(__file__), "..", "results", "atari", name))
    assert lsrl_lab.runs.run_name(shipped.config) == name
    with pytest.raises(LsrlError, match="eval_max_steps must be an integer >= 0"):
        lsrl_lab.make_config("gymic", "none", preset="smoke", eval_max_steps=-1)


# ====================================================================== part 2: smoke runs on GYMIC

LEARNING_STARTS, TOTAL, PERIOD = 400, 2_000, 4   # the smoke preset's warm-up, budget, replay_period
UPDATE_STEPS = np.arange(LEARNING_STARTS + PERIOD, TOTAL + 1, PERIOD)   # 404, 408, ..., 2000
SMOKE_OVERRIDES = {
    "none": {}, "fix": {}, "policy": {}, "visitation": {},
    # GYMIC episodes last <= 24 steps, so the preset's 300 never forces; 18 does, and sigma_f = .995
    # keeps some checked (non-forced) switches in 2000 steps as well
    "feature": {"force_interval": 18, "sigma_f": 0.995},
    "info": {"form": "text"},  # the paper text's rule, checked below; tests/test_info_forms.py has the defaults
}


def smoke_config(criterion, seed=0):
    return lsrl_lab.make_config(env="gymic", criterion=criterion, preset="smoke", seed=seed,
                                **SMOKE_OVERRIDES[criterion])


@pytest.fixture(scope="module")
def runs():
    cache = {}

    def get(criterion):
        if criterion not in cache:
            cache[criterion] = lsrl_lab.train(smoke_config(criterion), progress=False)
        return cache[criterion]
    return get


@pytest.mark.parametrize("criterion", ["none", "fix", "policy", "feature", "visitation", "info"])
def test_smoke_common_properties(runs, criterion):
    r = runs(criterion)
    s = r.switch_steps
    assert r.updates == len(UPDATE_STEPS) == 400          # one update per 4 env steps after 400
    assert r.switching_cost == len(s) > 0                 # every criterion's mechanism fired
    assert np.all(np.diff(s) > 0)                         # strictly increasing
    assert s[0] > LEARNING_STARTS and s[-1] <= TOTAL      # nothing to deploy during warm-up
    assert len(r.switch_forced) == len(r.switch_statistic) == len(s)
    np.testing.assert_array_equal(r.eval_curve[:, 0], [0, 1000, 2000])
    assert np.all(np.isin(r.episode_returns[:, 1], [-15.0, 15.0]))   # GYMIC: released or died
    adaptive = criterion not in ("none", "fix")
    assert (len(r.trace) > 0) == adaptive and np.all(np.diff(r.trace[:, 0]) > 0)   # a trace iff adaptive


def test_smoke_none_switches_once_per_update(runs):
    r = runs("none")
    assert r.switching_cost == r.updates
    np.testing.assert_array_equal(r.switch_steps, UPDATE_STEPS)     # multiples of 4 after 400
    assert not r.switch_forced.any() and len(r.trace) == 0


def test_smoke_fix_switches_at_multiples_of_n(runs):
    r = runs("fix")
    assert r.config.criterion_params["n"] == 100
    # 100 is a multiple of 4, so updates happen between multiples: 500, 600, ..., 2000 (not 400)
    np.testing.assert_array_equal(r.switch_steps, np.arange(500, 2001, 100))


def test_smoke_policy_periodic_checks(runs):
    r = runs("policy")
    every = r.config.make_criterion().check_every
    assert every == 32 and r.config.make_criterion().check == "periodic"
    assert np.all(r.switch_steps % every == 0)
    # every multiple of 32 after learning starts is a check (8 updates between checks): 416 .. 1984
    np.testing.assert_array_equal(r.trace[:, 0], np.arange(416, 2001, 32))
    assert np.all((r.trace[:, 1] >= 0) & (r.trace[:, 1] <= 1))      # mismatch ratios
    # switch exactly where delta >= sigma_p = .5 (inclusive)
    np.testing.assert_array_equal(r.switch_steps, r.trace[r.trace[:, 1] >= 0.5, 0])
    assert np.all(r.switch_statistic >= 0.5) and not r.switch_forced.any()


def test_smoke_feature_reset_checks_and_forcing(runs):
    r = runs("feature")
    assert r.config.make_criterion().check == "reset"
    ends = episode_ends(r)
    checked = r.switch_steps[~r.switch_forced]
    forced = r.switch_steps[r.switch_forced]
    assert len(checked) > 0 and len(forced) > 0
    assert set(checked.tolist()) <= ends                       # checks happen only at resets
    assert set(r.trace[:, 0].astype(int).tolist()) <= ends
    assert np.all(r.switch_statistic[~r.switch_forced] <= 0.995)  # sim <= sigma_f
    assert np.all(np.isnan(r.switch_statistic[r.switch_forced]))  # forced: no statistic
    for k in forced:  # 18 env steps without a reset (a check) before each forced deployment
        assert not ends & set(range(k - 17, k + 1))
    # every check with sim <= .995 switched (checks need an update since the last deployment)
    low = r.trace[r.trace[:, 1] <= 0.995, 0]
    assert set(low.tolist()) <= set(checked.tolist())


def test_smoke_visitation_switches_at_powers_of_two(runs):
    r = runs("visitation")
    counts = r.trace[:, 1]
    np.testing.assert_array_equal(r.trace[:, 0], np.arange(UPDATE_STEPS[0], TOTAL + 1))   # from the first update
    assert np.all(counts >= 1) and np.all(counts == np.round(counts))
    count_at = dict(zip(r.trace[:, 0].astype(int), counts.astype(int)))
    np.testing.assert_array_equal(r.switch_statistic, [count_at[k] for k in r.switch_steps])
    SWITCH_RULES["visitation"](r, UPDATE_STEPS)        # powers of two, each held until an update


def test_smoke_info_doubling(runs):
    r = runs("info")
    np.testing.assert_array_equal(r.trace[:, 0], np.arange(1, TOTAL + 1))
    assert not r.switch_forced.any()
    assert np.all(r.switch_statistic >= 2.0)                  # lambda_min at least doubled
    growth_at = dict(zip(r.trace[:, 0].astype(int), r.trace[:, 1]))
    assert all(growth_at[k] >= 2.0 for k in r.switch_steps)
    doubled = [k for k, g in growth_at.items() if g >= 2.0]
    assert r.switch_steps.tolist() == expected_switches(doubled, UPDATE_STEPS, TOTAL)


# ================================================================================== determinism


def test_same_seed_same_run_other_seed_differs(runs):
    first = runs("feature")
    again = lsrl_lab.train(smoke_config("feature"))
    assert_same_run(first, again)
    other = lsrl_lab.train(smoke_config("feature", seed=1))
    assert not (np.array_equal(first.episode_returns, other.episode_returns)
                and np.array_equal(first.switch_steps, other.switch_steps))
    assert not np.array_equal(first.trace, other.trace)


# ============================================================================== run folders


def test_save_load_round_trip(runs, tmp_path):
    r = runs("feature")
    path = save_run(r, tmp_path / "feature-seed0")
    assert sorted(os.listdir(path)) == ["config.json", "episode_returns.csv", "eval_curve.csv",
                                        "summary.json", "switches.csv", "trace.npz"]
    back = load_run(path)
    assert back.config == r.config
    assert_same_run(r, back)                                 # nan statistics of forced switches too
    assert back.updates == r.updates
    assert back.wall_time == pytest.approx(r.wall_time, abs=0.006)  # summary keeps 2 decimals
    assert back.versions == r.versions
    assert back.switching_cost == r.switching_cost and back.final_reward == r.final_reward
    assert [x.config for x in load_runs(tmp_path)] == [r.config]
    # saving again over an existing folder replaces it
    save_run(r, path)
    assert_same_run(r, load_run(path))


def test_load_run_missing_folder(tmp_path):
    with pytest.raises(LsrlError, match="no run folder"):
        load_run(tmp_path / "nothing-here")


def _corrupt(path, name, how):
    f = path / name
    if how == "delete":
        f.unlink()
    elif how == "garbage":
        f.write_text("{not json,,\n\x00")
    elif how == "truncate":
        data = f.read_bytes()
        f.write_bytes(data[: len(data) // 2])


@pytest.mark.parametrize("name,how", [
    ("config.json", "delete"), ("config.json", "garbage"), ("config.json", "truncate"),
    ("switches.csv", "delete"), ("switches.csv", "garbage"),
    ("eval_curve.csv", "delete"), ("episode_returns.csv", "garbage"),
    ("summary.json", "delete"), ("summary.json", "truncate"),
    ("trace.npz", "delete"), ("trace.npz", "garbage"),
])
def test_corrupt_run_folder_gives_a_clear_error(runs, tmp_path, name, how):
    path = save_run(runs("feature"), tmp_path / "run")
    _corrupt(path, name, how)
    with pytest.raises(LsrlError) as e:
        load_run(path)
    assert "incomplete or corrupt" in str(e.value) and "delete it and rerun" in str(e.value)


def test_truncated_trace_npz_gives_a_clear_error(runs, tmp_path):
    """A truncated trace.npz makes np.load raise zipfile.BadZipFile (neither OSError nor ValueError):
    load_run must still turn it into the one clear error."""
    path = save_run(runs("feature"), tmp_path / "run")
    _corrupt(path, "trace.npz", "truncate")
    with pytest.raises(LsrlError, match="incomplete or corrupt"):
        load_run(path)


def test_inconsistent_summary_is_detected(runs, tmp_path):
    path = save_run(runs("feature"), tmp_path / "run")
    summary = json.loads((path / "summary.json").read_text())
    summary["switching_cost"] += 1
    (path / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(LsrlError, match="inconsistent"):
        load_run(path)


@pytest.mark.parametrize("exc", [OSError("disk full"), KeyboardInterrupt()])
def test_save_run_is_atomic(runs, tmp_path, monkeypatch, exc):
    r = runs("feature")
    parent = tmp_path / "results"

    def boom(*args, **kwargs):
        raise exc

    monkeypatch.setattr(np, "savez_compressed", boom)   # fails after the text files are written
    with pytest.raises(type(exc)):
        save_run(r, parent / "run")
    assert not (parent / "run").exists()
    assert list(parent.iterdir()) == []                   # no partial folder left behind
    monkeypatch.undo()
    # a failed save leaves an existing run folder as it was
    save_run(r, parent / "run")
    before = {p.name: p.read_bytes() for p in (parent / "run").iterdir()}
    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(type(exc)):
        save_run(r, parent / "run")
    assert {p.name: p.read_bytes() for p in (parent / "run").iterdir()} == before
    assert [p.name for p in parent.iterdir()] == ["run"]


def test_load_runs_skips_partial_folders(runs, tmp_path):
    r = runs("fix")
    save_run(r, tmp_path / "fix-seed0")
    shutil.copytree(tmp_path / "fix-seed0", tmp_path / ".fix-seed1.partial-abc")
    assert [x.config.criterion for x in load_runs(tmp_path)] == ["fix"]


def test_evaluation_seeds_never_repeat_across_training_seeds_steps_or_episodes():
    from lsrl_lab.seeding import MAX_EVAL_EPISODES, eval_seed
    seen = {eval_seed(s, k, i) for s in range(4) for k in (0, 1, 2, 10_000, 3_000_000) for i in range(100)}
    assert len(seen) == 4 * 5 * 100
    assert eval_seed(0, 3_000_000, 0) < eval_seed(1, 0, 0)          # seed 0 at any budget stays below seed 1
    with pytest.raises(LsrlError, match="eval_episodes below"):
        lsrl_lab.make_config("gymic", "none", eval_episodes=MAX_EVAL_EPISODES)
