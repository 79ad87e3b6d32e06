"""Tests of SAC (lsrl_lab.agents.sac): its maths by hand, its schedule, the two actors, determinism.

Small networks (32 units) and tiny replays keep the whole file to a few seconds.
"""

import math

import numpy as np
import pytest
import torch

from lsrl_lab.agents.sac import SACAgent, SACConfig, sac_target, tanh_gaussian_log_prob
from lsrl_lab.criteria.functional import gaussian_kl
from lsrl_lab.criteria.policy import policy_difference
from lsrl_lab.errors import LsrlError

OBS_DIM, ACT_DIM = 3, 2


pytestmark = pytest.mark.usefixtures("one_thread")


def small_config(**changes) -> SACConfig:
    params = dict(hidden=32, learning_starts=20, replay_capacity=500, minibatch_size=16, update_every=5,
                  gradient_steps=3)
    params.update(changes)
    return SACConfig(**params)


def make_agent(seed=0, low=(-1.0, -1.0), high=(1.0, 1.0), **changes) -> SACAgent:
    return SACAgent(small_config(**changes), (OBS_DIM,), np.array(low), np.array(high), seed=seed)


def frame(rng):
    return rng.standard_normal(OBS_DIM).astype(np.float32)


def drive(agent, steps, rng, episode_len=7, start=1):
    """Alg. 1's calls without a criterion: act, observe, update; episodes of `episode_len` steps."""
    obs, h, actions, learned = frame(rng)[None], 0, [], []
    for k in range(start, start + steps):
        action = agent.act(obs)
        nxt = frame(rng)
        end = h == episode_len - 1
        agent.observe(obs, action, float(rng.standard_normal()), nxt, h, terminated=end and k % 2 == 0,
                      truncated=end and k % 2 == 1)
        learned.append(agent.update(k))
        actions.append(action)
        obs, h = (frame(rng)[None], 0) if end else (nxt[None], h + 1)
    return np.array(actions), learned


def set_head(actor, mean, log_std):
    """Make an actor state-independent: head weights 0, biases = (mean, log_std)."""
    with torch.no_grad():
        actor.head.weight.zero_()
        actor.head.bias.copy_(torch.tensor([*mean, *log_std], dtype=torch.float32))


def state_of(agent):
    nets = {"online": agent.online, "deployed": agent.deployed, "q1": agent.q1, "q2": agent.q2,
            "q1_target": agent.q1_target, "q2_target": agent.q2_target}
    return {f"{n}.{k}": v.clone() for n, net in nets.items() for k, v in net.state_dict().items()}


# ============================================================ 1. KL of the pre-tanh Gaussians

def test_gaussian_kl_closed_form():
    # KL(p || q) = log(sq/sp) + (sp^2 + (mp - mq)^2) / (2 sq^2) - 1/2
    # p = N(0.3, 0.5^2), q = N(-0.2, 0.8^2): ln 1.6 + (0.25 + 0.25) / 1.28 - 0.5 = 0.4700036 + 0.390625 - 0.5
    kl = gaussian_kl(torch.tensor(0.3), torch.tensor(math.log(0.5)), torch.tensor(-0.2), torch.tensor(math.log(0.8)))
    assert float(kl) == pytest.approx(0.3606286, abs=1e-6)
    # the other direction: ln(0.5/0.8) + (0.64 + 0.25) / 0.5 - 0.5 = -0.4700036 + 1.78 - 0.5
    kl = gaussian_kl(torch.tensor(-0.2), torch.tensor(math.log(0.8)), torch.tensor(0.3), torch.tensor(math.log(0.5)))
    assert float(kl) == pytest.approx(0.8099964, abs=1e-6)


def test_policy_difference_is_kl_online_to_deployed_averaged_over_dims():
    agent = make_agent()
    set_head(agent.online, mean=(0.3, 0.0), log_std=(math.log(0.5), 0.0))
    set_head(agent.deployed, mean=(-0.2, 0.0), log_std=(math.log(0.8), 0.0))
    states = torch.randn(5, 1, OBS_DIM)
    # dim 1: KL(p || q) = 0.3606286 (above); dim 2: identical N(0, 1), KL 0; mean over dims and states
    assert policy_difference(agent, states) == pytest.approx(0.3606286 / 2, abs=1e-6)


def test_policy_difference_zero_after_deploy_positive_after_learning():
    agent = make_agent()
    rng = np.random.default_rng(0)
    drive(agent, 40, rng)
    assert agent.updates > 0
    states = agent.recent_states(64, 1000, rng)
    assert states.shape == (64, 1, OBS_DIM) and states.dtype == torch.float32
    assert policy_difference(agent, states) > 0
    agent.deploy()
    assert policy_difference(agent, states) == 0.0
    agent.learn(agent.replay.sample(16))
    assert policy_difference(agent, states) > 0


# ============================================================ 2. the tanh-Gaussian log-density

def normal_cdf(z):
    return 0.5 * (1 + math.erf(z / math.sqrt(2)))


@pytest.mark.parametrize("u,mean,std", [(0.0, 0.0, 1.0), (0.7, 0.2, 0.5), (-1.5, -1.0, 0.3), (2.5, 1.0, 2.0)])
def test_tanh_log_prob_is_the_derivative_of_the_cdf(u, mean, std):
    # a = tanh(u): P(a <= t) = Phi((atanh(t) - mean) / std); its derivative at t = tanh(u) is pi(a)
    t, dt = math.tanh(u), 1e-6
    numeric = (normal_cdf((math.atanh(t + dt) - mean) / std) - normal_cdf((math.atanh(t - dt) - mean) / std)) / (2 * dt)
    u_, mean_, log_std_ = (torch.tensor([[v]], dtype=torch.float64) for v in (u, mean, math.log(std)))
    log_p = tanh_gaussian_log_prob(u_, mean_, log_std_)
    assert log_p.shape == (1,)
    assert float(log_p.exp()) == pytest.approx(numeric, rel=1e-5)


def test_tanh_log_prob_sums_over_action_dims():
    u, m, s = torch.tensor([[0.7, -1.5]]), torch.tensor([[0.2, -1.0]]), torch.tensor([[math.log(0.5), math.log(0.3)]])
    joint = tanh_gaussian_log_prob(u, m, s)
    parts = tanh_gaussian_log_prob(u[:, :1], m[:, :1], s[:, :1]) + tanh_gaussian_log_prob(u[:, 1:], m[:, 1:], s[:, 1:])
    torch.testing.assert_close(joint, parts)


@pytest.mark.parametrize("u", [12.0, -12.0, 30.0, -60.0])
def test_tanh_log_prob_stable_near_plus_minus_one(u):
    mean, log_std = u - 0.5, math.log(0.7)
    # exact in float64: log N(u) - log sech(u)^2, with log sech(u)^2 = -2 (|u| + log1p(exp(-2|u|)) - log 2)
    log_normal = -0.5 * (0.5 / 0.7) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    exact = log_normal + 2 * (abs(u) + math.log1p(math.exp(-2 * abs(u))) - math.log(2))
    args = [torch.tensor([[v]], dtype=torch.float32) for v in (u, mean, log_std)]
    got = tanh_gaussian_log_prob(*args)
    assert torch.isfinite(got).all()
    assert float(got) == pytest.approx(exact, rel=1e-5)
    naive = -torch.log(1 - torch.tanh(args[0]) ** 2)  # what the stable form replaces: tanh rounds to +-1
    assert not torch.isfinite(naive).all()


# ============================================================ 3. the soft Bellman target

def test_sac_target_by_hand():
    # alpha = 0.2, y = r + discount (min(q1', q2') - alpha log pi')
    # row 1: 1.0 + 0.99 (min(2, 3) - 0.2 (-1.0)) = 1.0 + 0.99 * 2.2 = 3.178
    # row 2: -0.5 + 0.99 (min(4, 1.5) - 0.2 (0.5)) = -0.5 + 0.99 * 1.4 = 0.886
    # row 3 (terminal, discount 0): 2.0 + 0 * (min(100, 50) - 0.2 (-3)) = 2.0
    y = sac_target(reward=torch.tensor([1.0, -0.5, 2.0], dtype=torch.float64),
                   discount=torch.tensor([0.99, 0.99, 0.0], dtype=torch.float64),
                   next_q1=torch.tensor([2.0, 4.0, 100.0], dtype=torch.float64),
                   next_q2=torch.tensor([3.0, 1.5, 50.0], dtype=torch.float64),
                   next_log_prob=torch.tensor([-1.0, 0.5, -3.0], dtype=torch.float64), alpha=0.2)
    torch.testing.assert_close(y, torch.tensor([3.178, 0.886, 2.0], dtype=torch.float64))


# ============================================================ 4. learn(): the critic fits, targets follow

def test_observe_stores_env_actions_and_discounts():
    agent = make_agent(low=(-0.4, 1.0), high=(0.4, 3.0), gamma=0.9)
    rng = np.random.default_rng(1)
    obs = frame(rng)[None]
    agent.observe(obs, np.array([0.1, 2.5], np.float32), 1.0, frame(rng), 0, terminated=True, truncated=False)
    agent.observe(obs, np.array([-0.2, 1.5], np.float32), 2.0, frame(rng), 0, terminated=False, truncated=True)
    assert agent.env_steps == 2
    batch = agent.replay.sample(64)
    by_reward = {float(r): (a, d) for r, a, d in zip(batch.returns, batch.action, batch.discount)}
    assert set(by_reward) == {1.0, 2.0}
    np.testing.assert_array_equal(by_reward[1.0][0], np.float32([0.1, 2.5]))
    assert by_reward[1.0][1] == 0.0                          # terminated: no bootstrap
    assert by_reward[2.0][1] == pytest.approx(0.9)           # truncated: bootstraps from the final frame


def one_step_replay(agent, n, rng):
    """n one-step episodes that terminate: every target is the bare reward."""
    for _ in range(n):
        agent.observe(frame(rng)[None], rng.uniform(-1, 1, ACT_DIM).astype(np.float32), float(rng.uniform(-1, 1)),
                      frame(rng), 0, terminated=True, truncated=False)


def test_critic_loss_decreases_on_a_fixed_batch():
    agent = make_agent(lr=1e-2)
    one_step_replay(agent, 32, np.random.default_rng(2))
    batch = agent.replay.sample(32)
    losses = [agent.learn(batch)["critic"] for _ in range(60)]
    assert agent.updates == 60
    assert all(math.isfinite(v) for v in losses)
    assert np.mean(losses[-10:]) < 0.2 * np.mean(losses[:10])


def test_polyak_step_after_one_learn():
    agent = make_agent(tau=0.05)
    one_step_replay(agent, 32, np.random.default_rng(3))
    old_targets = [p.clone() for net in (agent.q1_target, agent.q2_target) for p in net.parameters()]
    out = agent.learn(agent.replay.sample(16))
    assert set(out) >= {"critic", "actor"} and agent.updates == 1
    online = [p.detach() for net in (agent.q1, agent.q2) for p in net.parameters()]
    targets = [p for net in (agent.q1_target, agent.q2_target) for p in net.parameters()]
    moved = 0.0
    for old, new, onl in zip(old_targets, targets, online):
        torch.testing.assert_close(new, (1 - 0.05) * old + 0.05 * onl, rtol=0, atol=1e-7)
        moved = max(moved, float((new - old).abs().max()))
    assert moved > 1e-6  # the critics did learn, so the check above is not vacuous


def test_critics_see_actions_in_tanh_space():
    agent = make_agent(low=(-0.4, 1.0), high=(0.4, 3.0))
    rng = np.random.default_rng(17)
    for _ in range(8):
        agent.observe(frame(rng)[None], np.float32([rng.uniform(-0.4, 0.4), rng.uniform(1, 3)]), 0.0, frame(rng), 0,
                      terminated=True, truncated=False)
    seen = []
    agent.q1.register_forward_hook(lambda module, args, out: seen.append(args[0].clone()))
    batch = agent.replay.sample(16)
    agent.learn(batch)
    replay_in, policy_in = seen[0], seen[1]  # Q(x, a) on the batch, then Q(x, a~pi) for the actor loss
    expected = (batch.action - np.float32([0.0, 2.0])) / np.float32([0.4, 1.0])
    np.testing.assert_allclose(replay_in[:, OBS_DIM:].numpy(), expected, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(replay_in[:, :OBS_DIM].numpy(), batch.obs.reshape(16, -1))
    assert policy_in[:, OBS_DIM:].abs().max() <= 1


def test_learn_trains_online_actor_only_and_deploy_copies_it():
    agent = make_agent()
    one_step_replay(agent, 32, np.random.default_rng(4))
    before = state_of(agent)
    agent.learn(agent.replay.sample(16))
    after = state_of(agent)
    changed = {k.split(".")[0] for k in before if not torch.equal(before[k], after[k])}
    assert changed == {"online", "q1", "q2", "q1_target", "q2_target"}  # the deployed actor never learns
    agent.deploy()
    for a, b in zip(agent.online.parameters(), agent.deployed.parameters()):
        assert torch.equal(a, b) and a.data_ptr() != b.data_ptr()


# ============================================================ 5. the schedule and who acts

def test_update_schedule():
    agent = make_agent()  # learning_starts 20, 3 updates every 5 env steps
    _, learned = drive(agent, 40, np.random.default_rng(5))
    steps = [k for k, ok in enumerate(learned, start=1) if ok]
    assert steps == [25, 30, 35, 40]
    assert agent.updates == 4 * 3
    assert not agent.update(41) and agent.updates == 12


def test_no_update_at_learning_starts_itself():
    agent = make_agent(learning_starts=20, update_every=10)
    drive(agent, 20, np.random.default_rng(6))
    assert agent.updates == 0          # step 20 is a multiple of update_every but not > learning_starts


def test_warm_up_actions_are_uniform_and_not_the_actor():
    low, high = (-0.4, 1.0), (0.4, 3.0)
    agent = make_agent(low=low, high=high, learning_starts=400)
    set_head(agent.deployed, mean=(0.9, 0.9), log_std=(-20.0, -20.0))  # the actor would be ~constant
    actions, _ = drive(agent, 400, np.random.default_rng(7))
    assert actions.shape == (400, ACT_DIM) and actions.dtype == np.float32
    assert (actions >= np.float32(low)).all() and (actions <= np.float32(high)).all()
    span = np.array(high) - np.array(low)
    assert (actions.max(0) - actions.min(0) > 0.9 * span).all()  # spread over the whole box
    np.testing.assert_allclose(actions.mean(0), (np.array(high) + np.array(low)) / 2, atol=0.1 * span.max())
    # once warm-up is over, the (near-deterministic) deployed actor acts
    after = agent.act(frame(np.random.default_rng(8))[None])
    expected = (np.array(high) + np.array(low)) / 2 + (np.array(high) - np.array(low)) / 2 * np.tanh(0.9)
    np.testing.assert_allclose(after, expected, rtol=1e-5)


def test_only_the_deployed_actor_acts():
    agent = make_agent(learning_starts=0)
    obs = frame(np.random.default_rng(9))[None]
    det = agent.act(obs, deterministic=True)
    with torch.no_grad():  # change the online actor without deploying
        for p in agent.online.parameters():
            p.add_(0.5)
    np.testing.assert_array_equal(agent.act(obs, deterministic=True), det)
    agent.deploy()
    assert not np.allclose(agent.act(obs, deterministic=True), det)


def test_deterministic_act_is_the_deployed_tanh_mean_and_never_random():
    agent = make_agent(low=(-0.4, -0.4), high=(0.4, 0.4))  # learning_starts 20: still warming up
    obs = frame(np.random.default_rng(10))[None]
    det = agent.act(obs, deterministic=True)
    assert det.shape == (ACT_DIM,) and det.dtype == np.float32
    with torch.no_grad():
        mean, _ = agent.deployed(torch.from_numpy(obs))
    np.testing.assert_allclose(det, 0.4 * np.tanh(mean[0].numpy()), rtol=1e-6, atol=1e-7)
    for _ in range(3):
        np.testing.assert_array_equal(agent.act(obs, deterministic=True), det)
    assert not np.array_equal(agent.act(obs), agent.act(obs))  # training actions are random


def test_stochastic_act_samples_the_deployed_gaussian():
    agent = make_agent(learning_starts=0, low=(-2.0, -2.0), high=(2.0, 2.0))
    set_head(agent.deployed, mean=(0.2, -0.5), log_std=(math.log(0.1), math.log(0.3)))
    obs = frame(np.random.default_rng(11))[None]
    u = np.arctanh(np.array([agent.act(obs) for _ in range(4000)]) / 2.0)
    np.testing.assert_allclose(u.mean(0), [0.2, -0.5], atol=0.03)
    np.testing.assert_allclose(u.std(0), [0.1, 0.3], rtol=0.06)


def test_stochastic_act_is_the_deployed_forward_plus_generator_noise():
    # act() runs the deployed actor's layers directly (no nn.Module overhead): it must be the same maths
    agent = make_agent(learning_starts=0, low=(-0.3, 1.0), high=(0.1, 1.7))
    with torch.no_grad():
        agent.deployed.head.bias[ACT_DIM:] = 5.0  # beyond log_std_max = 2: the clamp must apply
    obs = frame(np.random.default_rng(16))[None]
    state = agent.generator.get_state()
    got = agent.act(obs)
    agent.generator.set_state(state)
    with torch.no_grad():
        mean, log_std = agent.deployed(torch.from_numpy(obs))
        u = mean + log_std.exp() * torch.randn(mean.shape, generator=agent.generator)
    assert float(log_std.max()) == 2.0
    expected = np.clip(np.float32([-0.1, 1.35]) + np.float32([0.2, 0.35]) * np.tanh(u[0].numpy()),
                       np.float32([-0.3, 1.0]), np.float32([0.1, 1.7]))
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("low,high", [((-0.4, -0.4), (0.4, 0.4)), ((-0.3, 1.0), (0.1, 1.7)),
                                      ((-1e-3, 5.0), (1e-3, 9.0))])
def test_actions_stay_within_asymmetric_and_narrow_bounds(low, high):
    agent = make_agent(low=low, high=high, learning_starts=0)
    lo, hi = np.float32(low), np.float32(high)
    obs = frame(np.random.default_rng(12))[None]
    for mean in ((50.0, 50.0), (-50.0, -50.0), (50.0, -50.0)):
        set_head(agent.deployed, mean=mean, log_std=(2.0, 2.0))
        det = agent.act(obs, deterministic=True)
        assert (det >= lo).all() and (det <= hi).all()
        np.testing.assert_allclose(det, np.where(np.array(mean) > 0, hi, lo), rtol=1e-6)
        sampled = np.array([agent.act(obs) for _ in range(50)])
        assert (sampled >= lo).all() and (sampled <= hi).all()


# ============================================================ 6. features and the action vector

def test_features():
    agent = make_agent()
    states = torch.randn(7, 1, OBS_DIM)
    f_dep, f_onl = agent.outputs("deployed", states, "encoder"), agent.outputs("online", states, "encoder")
    assert f_dep.shape == f_onl.shape == (7, 32)
    assert torch.equal(f_dep, f_onl)
    assert torch.equal(agent.outputs("online", states, "hidden"), f_onl)  # the same last hidden layer
    with pytest.raises(ValueError, match="layer"):
        agent.outputs("online", states, "conv")
    with pytest.raises(ValueError, match="network"):
        agent.outputs("target", states, "encoder")
    one_step_replay(agent, 32, np.random.default_rng(13))
    agent.learn(agent.replay.sample(16))
    assert not torch.equal(agent.outputs("online", states, "encoder"), agent.outputs("deployed", states, "encoder"))


def test_features_at_paper_size():
    agent = SACAgent(SACConfig(replay_capacity=200, learning_starts=0), (17,), -np.ones(6), np.ones(6))
    assert agent.outputs("deployed", torch.randn(4, 1, 17), "encoder").shape == (4, 256)
    assert agent.obs_dim == 17 and agent.obs_shape == (1, 17) and agent.action_dim == 6


def test_action_vector():
    agent = make_agent()
    v = agent.action_vector(np.array([0.25, -1.0], dtype=np.float64))
    assert v.shape == (ACT_DIM,) and v.dtype == np.float32
    np.testing.assert_array_equal(v, [0.25, -1.0])
    with pytest.raises(ValueError):
        agent.action_vector(np.zeros(3))


# ============================================================ 7. determinism

def run_agent(seed):
    agent = make_agent(seed=seed)
    actions, _ = drive(agent, 40, np.random.default_rng(14))
    obs = frame(np.random.default_rng(15))[None]
    return agent, actions, agent.act(obs), agent.act(obs, deterministic=True)


def test_same_seed_same_agent_bit_for_bit():
    a, actions_a, next_a, det_a = run_agent(seed=3)
    torch.manual_seed(12345)  # the global torch RNG plays no part
    b, actions_b, next_b, det_b = run_agent(seed=3)
    assert a.updates == b.updates == 12
    np.testing.assert_array_equal(actions_a, actions_b)
    np.testing.assert_array_equal(next_a, next_b)
    np.testing.assert_array_equal(det_a, det_b)
    sa, sb = state_of(a), state_of(b)
    assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_different_seeds_differ():
    a, actions_a, _, _ = run_agent(seed=3)
    b, actions_b, _, _ = run_agent(seed=4)
    assert not np.array_equal(actions_a, actions_b)
    assert not torch.equal(a.online.head.weight, b.online.head.weight)


def test_building_an_agent_leaves_the_global_torch_rng_alone():
    state = torch.random.get_rng_state()
    make_agent(seed=5)
    assert torch.equal(torch.random.get_rng_state(), state)


# ============================================================ 8. validation

@pytest.mark.parametrize("field,value", [
    ("minibatch_size", 0), ("replay_capacity", 0), ("replay_capacity", 2), ("update_every", 0),
    ("gradient_steps", 0), ("hidden", 0), ("layers", 0), ("stack", 0), ("hidden", 2.5), ("learning_starts", -1),
    ("alpha", -0.1), ("tau", 0.0), ("tau", 1.5), ("tau", -0.1), ("lr", 0.0), ("gamma", 1.5), ("log_std_min", 2.0),
])
def test_config_rejects(field, value):
    with pytest.raises(LsrlError, match=field):
        SACConfig(**{field: value})


def test_config_accepts_edges_and_the_paper_defaults():
    SACConfig(tau=1.0, alpha=0.0, learning_starts=0)
    c = SACConfig()
    assert (c.lr, c.alpha, c.gamma, c.tau, c.minibatch_size, c.replay_capacity, c.learning_starts,
            c.update_every, c.gradient_steps, c.hidden, c.layers) == (1e-3, 0.2, 0.99, 0.005, 128, 1_000_000,
                                                                      10_000, 50, 50, 256, 2)


@pytest.mark.parametrize("low,high", [((-1.0, 1.0), (1.0, 1.0)), ((-1.0,), (1.0, 1.0)), ((-np.inf, 0.0), (1.0, 1.0))])
def test_agent_rejects_bad_bounds(low, high):
    with pytest.raises(LsrlError, match="bounds"):
        make_agent(low=low, high=high)


# ============================================================ the loop and every criterion drive SAC

@pytest.mark.parametrize("criterion", ["none", "fix", "policy", "feature", "visitation", "info"])
def test_loop_runs_sac_under_every_criterion(criterion):
    gym = pytest.importorskip("gymnasium")
    from lsrl_lab.criteria.registry import make
    from lsrl_lab.loop import run
    env, eval_env = gym.make("Pendulum-v1", max_episode_steps=50), gym.make("Pendulum-v1", max_episode_steps=50)
    params = {"fix": {"n": 20}, "policy": {"sigma_p": 0.0, "check_every": 10, "batch_size": 32},
              "feature": {"sigma_f": 1.0, "batch_size": 32}}.get(criterion, {})
    agent = SACAgent(small_config(learning_starts=50, update_every=10, gradient_steps=2), env.observation_space.shape,
                     env.action_space.low, env.action_space.high, seed=0)
    out = run(agent, make(criterion, **params), env, eval_env, total_steps=150, eval_every=150, eval_episodes=1)
    assert out.updates == agent.updates == 10 * 2
    assert agent.env_steps == 150
    assert all(k > 50 for k in out.switches.steps)
    if criterion in ("none", "fix", "policy", "feature"):  # each of these thresholds fires at its first chance
        assert out.switches.cost > 0


def test_initialisation_is_xavier_with_zero_biases_by_default():
    agent = make_agent()
    linears = [m for net in (agent.online, agent.q1, agent.q2) for m in net.modules() if isinstance(m, torch.nn.Linear)]
    assert all(torch.count_nonzero(m.bias) == 0 for m in linears)
    for m in linears:                                   # Xavier-uniform: |w| <= sqrt(6 / (fan_in + fan_out))
        fan_out, fan_in = m.weight.shape
        assert m.weight.abs().max() <= math.sqrt(6.0 / (fan_in + fan_out)) + 1e-7
    torch_default = make_agent(init="torch")
    linear = [m for m in torch_default.online.modules() if isinstance(m, torch.nn.Linear)]
    assert any(torch.count_nonzero(m.bias) > 0 for m in linear)
    with pytest.raises(LsrlError, match="init must be"):
        small_config(init="he")


def test_log_prob_is_a_density_in_env_units_by_default():
    # bounds +-0.4 on 2 dims: log pi(a_env) = log pi(tanh u) - 2 log 0.4 (the Jacobian of the scaling)
    env_units = make_agent(low=(-0.4, -0.4), high=(0.4, 0.4))
    assert env_units._log_scale == pytest.approx(2 * math.log(0.4), rel=1e-6)
    assert make_agent(low=(-0.4, -0.4), high=(0.4, 0.4), log_prob="tanh")._log_scale == 0.0
    assert make_agent()._log_scale == 0.0               # bounds of +-1: the two forms agree
    a, b = make_agent(low=(-0.4, -0.4), high=(0.4, 0.4)), make_agent(low=(-0.4, -0.4), high=(0.4, 0.4), log_prob="tanh")
    for agent in (a, b):
        one_step_replay(agent, 32, np.random.default_rng(13))
    batch = a.replay.sample(16)
    la, lb = a.learn(batch), b.learn(batch)
    assert la["log_prob"] == pytest.approx(lb["log_prob"] - 2 * math.log(0.4), abs=1e-4)
