"""The authors' schedules as options (docs/deviations.md): each one off by default, each one working when on.

- policy / feature: B drawn from the whole replay (draw="replay"), checked at every env step
  (check="periodic", check_every=1): the authors' SAC code, MuJoCo `kl150` and `f90`;
- feature: at least min_checks checks between switches (the authors' GYMIC sigma_f = 0.97 script);
- SAC: updates from update_starts during the random warm-up, no deployment before it ends;
- visitation: pause_pending (the Rainbow code's counting), warmup_counts + hold=False (the SAC code's).
"""

import numpy as np
import pytest
import torch

from lsrl_lab import criteria
from lsrl_lab.agents.sac import SACAgent, SACConfig
from lsrl_lab.config import make_config
from lsrl_lab.criteria.base import StepInfo
from lsrl_lab.criteria.feature import Feature
from lsrl_lab.criteria.none import NoneCriterion
from lsrl_lab.criteria.policy import Policy
from lsrl_lab.criteria.visitation import Visitation
from lsrl_lab.errors import LsrlError

pytestmark = pytest.mark.usefixtures("one_thread")


def step(k, end=False, obs=None, action=0, updates=1):
    return StepInfo(step=k, h=0, episode_end=end, obs=np.zeros(1) if obs is None else obs, action=action,
                    updates_since_deploy=updates)


class IndexView:
    """A replay of `size` transitions whose state i is the number i; the policy outputs of the two
    networks differ on every state (delta = 1) and their features are orthogonal (sim = 0)."""

    action_kind = "discrete"
    action_dim = 1
    obs_dim = 1

    def __init__(self, size=1_000):
        self.states = torch.arange(size, dtype=torch.float32).reshape(-1, 1)
        self.drawn = []

    def recent_states(self, batch_size, recent, rng):
        window = self.states[-recent:]  # a window longer than the replay is all of it
        batch = window[rng.integers(0, len(window), size=batch_size)]
        self.drawn.append(batch)
        return batch

    def outputs(self, network, states, layer):
        if layer == "policy":
            q = torch.zeros(len(states), 2)
            q[:, 0 if network == "deployed" else 1] = 1.0
            return q
        return torch.tensor([[1.0, 0.0]] if network == "deployed" else [[0.0, 1.0]]).expand(len(states), 2)

    def action_vector(self, action):
        return np.array([float(action)])


def bound(crit, view=None):
    view = view or IndexView()
    crit.bind(view, np.random.default_rng(0))
    return crit, view


def one_line_error(match, make):
    with pytest.raises(LsrlError, match=match) as e:
        make()
    assert "\n" not in str(e.value)


# ============================================== policy / feature: the SAC code's batch and schedule


@pytest.mark.parametrize("make", [lambda **kw: Policy(sigma_p=1.0, **kw), lambda **kw: Feature(sigma_f=0.9, **kw)])
def test_draw_replay_takes_the_batch_from_the_whole_replay(make):
    crit, view = bound(make(batch_size=256, recent=100, check="periodic", check_every=1, draw="replay"))
    crit.decide(step(1))
    drawn = view.drawn[-1]
    assert drawn.shape == (256, 1) and drawn.min() < 900  # far outside the most recent 100 states
    default, view = bound(make(batch_size=256, recent=100, check="periodic", check_every=1))
    default.decide(step(1))
    assert view.drawn[-1].min() >= 900                    # the paper's window: the most recent 100 only


@pytest.mark.parametrize("make", [lambda **kw: Policy(sigma_p=1.0, **kw), lambda **kw: Feature(sigma_f=0.9, **kw)])
def test_sac_code_schedule_checks_at_every_env_step_and_never_forces(make):
    # the SAC code's kl150 / f90: 256 states of the whole replay at every env step, no forcing
    crit, view = bound(make(batch_size=256, draw="replay", check="periodic", check_every=1, force_interval=10))
    out = [crit.decide(step(k)) for k in range(1, 51)]    # one long episode: no reset in 50 steps
    assert all(d.statistic is not None for d in out) and len(view.drawn) == 50
    assert all(d.switch and not d.forced for d in out)    # delta = 1 >= 1.0, sim = 0 <= 0.9
    idle = [crit.decide(step(k, updates=0)) for k in range(51, 61)]
    assert not any(d.switch or d.statistic is not None for d in idle)  # no update since: nothing to check


def test_the_paper_feature_schedule_forces_where_the_sac_code_does_not():
    crit, _ = bound(Feature(sigma_f=0.0, check="reset", force_interval=10))  # sim 0 <= 0: switches when checked
    forced = [k for k in range(1, 51) if crit.decide(step(k)).forced]
    assert forced == [10, 20, 30, 40, 50]


def test_draw_is_validated():
    one_line_error("draw must be 'recent' or 'replay'", lambda: criteria.make("policy", draw="all"))
    one_line_error("draw must be", lambda: make_config(env="mujoco:Hopper", criterion="feature", draw="buffer"))
    cfg = make_config(env="mujoco:Hopper", criterion="policy", draw="replay", batch_size=256, check_every=1)
    assert cfg.make_criterion().draw == "replay"


# ======================================================= feature: the GYMIC script's minimum interval


def switches(crit, steps):
    out = []
    for k in steps:
        if crit.decide(step(k)).switch:
            crit.on_switch(k)  # what the loop tells a criterion after a real switch
            out.append(k)
    return out


def test_min_checks_keeps_switches_apart():
    # sim = 0 <= sigma_f at every check: without min_checks every check switches
    assert switches(bound(Feature(check="periodic", check_every=1))[0], range(1, 13)) == list(range(1, 13))
    # the authors' counter: 3 checks skipped at the start, then 2 after each switch (switches 3 checks apart)
    crit, view = bound(Feature(check="periodic", check_every=1, min_checks=3))
    assert switches(crit, range(1, 13)) == [4, 7, 10]
    assert len(view.drawn) == 3                              # a skipped check computes nothing
    crit, _ = bound(Feature(check="periodic", check_every=4, min_checks=3))
    assert switches(crit, range(1, 41)) == [16, 28, 40]      # checks at 4, 8, ...: every third one


def test_min_checks_counts_only_checks_after_an_update_and_survives_a_checkpoint():
    crit, _ = bound(Feature(check="periodic", check_every=1, min_checks=3))
    assert not any(crit.decide(step(k, updates=0)).switch for k in range(1, 20))  # warm-up: not counted
    assert switches(crit, range(20, 24)) == [23]
    saved = crit.state_dict()
    assert switches(crit, range(24, 27)) == [26]
    again, _ = bound(Feature(check="periodic", check_every=1, min_checks=3))
    again.load_state_dict(saved)
    assert switches(again, range(24, 27)) == [26]


def test_min_checks_is_validated():
    one_line_error("min_checks must be an integer >= 0", lambda: criteria.make("feature", min_checks=-1))
    one_line_error("min_checks must be", lambda: make_config(criterion="feature", min_checks=2.5))
    cfg = make_config(criterion="feature", min_checks=10_000, check="periodic", check_every=4)
    assert cfg.make_criterion().min_checks == 10_000


# ====================================================== SAC: updates during the random warm-up


def small_sac(**changes):
    params = dict(hidden=16, learning_starts=100, replay_capacity=1_000, minibatch_size=16, update_every=10,
                  gradient_steps=2)
    return SACConfig(**{**params, **changes})


def update_steps(config, steps=150):
    agent = SACAgent(config, (3,), np.array([-1.0]), np.array([1.0]), seed=0)
    rng, out = np.random.default_rng(0), []
    for k in range(1, steps + 1):
        obs = rng.standard_normal((1, 3)).astype(np.float32)
        agent.observe(obs, agent.act(obs), 0.0, rng.standard_normal(3).astype(np.float32), (k - 1) % 20, False,
                      k % 20 == 0)
        if agent.update(k):
            out.append(k)
    return agent, out


def test_update_starts_moves_the_first_update_into_the_warm_up():
    agent, steps = update_steps(small_sac())
    assert steps == list(range(110, 151, 10)) and agent.deploy_after == 0          # the paper's table
    agent, steps = update_steps(small_sac(update_starts=40))
    assert steps == list(range(50, 151, 10)) and agent.deploy_after == 100         # the SAC code's form
    assert small_sac(update_starts=40).learning_steps(150).tolist() == steps
    assert agent.env_steps == 150 and agent.updates == 2 * len(steps)


def test_update_starts_deploys_nothing_before_the_warm_up_ends():
    gym = pytest.importorskip("gymnasium")
    from lsrl_lab.loop import run

    def none_run(**changes):
        env, eval_env = gym.make("Pendulum-v1", max_episode_steps=50), gym.make("Pendulum-v1", max_episode_steps=50)
        agent = SACAgent(small_sac(**changes), env.observation_space.shape, env.action_space.low,
                         env.action_space.high, seed=0)
        return run(agent, NoneCriterion(), env, eval_env, total_steps=140, eval_every=140, eval_episodes=1)

    paper = none_run()
    assert paper.switches.steps == [110, 120, 130, 140] and paper.updates == 2 * 4
    code = none_run(update_starts=40)
    # updates from step 50 on; the first deployment right after the random warm-up, then one per burst
    assert code.switches.steps == [101, 110, 120, 130, 140] and code.updates == 2 * 10


def test_update_starts_is_validated():
    one_line_error("update_starts must be None or an integer from 0 to learning_starts",
                   lambda: small_sac(update_starts=101))
    one_line_error("update_starts must be", lambda: small_sac(update_starts=-1))
    one_line_error("update_starts must be",
                   lambda: make_config(env="mujoco:Hopper", criterion="none", update_starts=2.5))
    assert make_config(env="mujoco:Hopper", criterion="none", update_starts=2_000).agent.update_starts == 2_000


# ============================================================ visitation: the two codes' counting


def test_pause_pending_stops_counting_while_a_trigger_waits():
    x = np.ones(1)  # IndexView states are 1-d
    crit, _ = bound(Visitation(pause_pending=True))
    assert crit.decide(step(1, obs=x, updates=1)).switch                 # count 1
    held = crit.decide(step(2, obs=x, updates=0))                        # count 2, no update since: held
    assert not held.switch and held.statistic == 2.0
    paused = [crit.decide(step(k, obs=x, updates=0)) for k in (3, 4)]    # waiting: not counted
    assert not any(d.switch for d in paused) and all(d.statistic is None for d in paused)
    fired = crit.decide(step(5, obs=x, updates=1))                       # the update: the held trigger fires
    assert fired.switch and fired.statistic is None
    assert crit.decide(step(6, obs=x, updates=1)).statistic == 3.0       # visits 3-5 were never counted
    counting, _ = bound(Visitation())                                    # the default counts every visit
    for k in range(1, 6):
        counting.decide(step(k, obs=x, updates=int(k in (1, 5))))
    assert counting.decide(step(6, obs=x, updates=1)).statistic == 6.0


def test_sac_code_counting_from_the_first_step_without_a_hold():
    x = np.ones(1)  # IndexView states are 1-d
    crit, _ = bound(Visitation(warmup_counts=True, hold=False))
    warm = [crit.decide(step(k, obs=x, updates=0)) for k in range(1, 5)]  # random warm-up: counted
    assert [d.statistic for d in warm] == [1.0, 2.0, 3.0, 4.0]
    after = crit.decide(step(5, obs=x, updates=1))                       # count 5: no power of 2
    assert not after.switch and after.statistic == 5.0                   # the warm-up's triggers are gone
    held, _ = bound(Visitation(warmup_counts=True))                      # with the hold, count 4's waits
    for k in range(1, 5):
        held.decide(step(k, obs=x, updates=0))
    assert held.decide(step(5, obs=x, updates=1)).switch


def test_pause_pending_needs_hold():
    one_line_error("pause_pending=True .* needs hold=True",
                   lambda: criteria.make("visitation", pause_pending=True, hold=False))
    assert criteria.make("visitation", pause_pending=True).pause_pending
