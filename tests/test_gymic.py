"""Tests of the synthetic GYMIC sepsis simulator (lsrl_lab/envs/gymic.py; Sec. 5.1, Appendix A)."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from lsrl_lab.envs.gymic import (
    FEATURE_MEAN,
    FEATURE_NAMES,
    FEATURE_STD,
    IV_DOSE,
    MAX_STEPS,
    VASO_DOSE,
    GymicEnv,
    decode_action,
    encode_action,
    rollout,
    rule_based_policy,
    to_physical,
)

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("gymic")

GYMIC_ID = "lsrl_lab/GYMIC-v0"  # registered by importing lsrl_lab.envs

ORIGINAL_FEATURES = [
    "ALBUMIN", "ANION GAP", "BANDS", "BICARBONATE", "BILIRUBIN", "BUN", "CHLORIDE", "CREATININE",
    "DiasBP", "Glucose", "GLUCOSE", "HeartRate", "HEMATOCRIT", "HEMOGLOBIN", "INR", "LACTATE",
    "MeanBP", "PaCO2", "PLATELET", "POTASSIUM", "PT", "PTT", "RespRate", "SODIUM", "SpO2", "SysBP",
    "TempC", "WBC", "age", "is_male", "race_white", "race_black", "race_hispanic", "race_other",
    "height", "weight", "vent", "sofa", "lods", "sirs", "qsofa", "qsofa_sysbp_score",
    "qsofa_gcs_score", "qsofa_resprate_score", "elixhauser_hospital", "blood_culture_positive",
]
F = {name: i for i, name in enumerate(ORIGINAL_FEATURES)}

N_CAL = 4000  # episodes per calibration estimate: standard error ~0.1 on the mean return


def random_policy(seed):
    # Actions drawn in bulk: a numpy call per step would dominate the run time.
    actions = iter(np.random.default_rng(seed).integers(25, size=10_000_000).tolist())
    return lambda obs: next(actions)


@pytest.fixture(scope="module")
def random_returns():
    return rollout(random_policy(1), N_CAL, seed0=100_000)[0]


# --------------------------------------------------------------------------------------------------
# Interface
# --------------------------------------------------------------------------------------------------

def test_features_are_the_original_46_in_order():
    assert len(ORIGINAL_FEATURES) == 46
    assert FEATURE_NAMES == tuple(ORIGINAL_FEATURES)


def test_spaces_and_action_coding():
    env = GymicEnv()
    assert env.observation_space.shape == (46,)
    assert env.observation_space.dtype == np.float32
    assert np.all(np.isfinite(env.observation_space.low))
    assert np.all(np.isfinite(env.observation_space.high))
    assert env.action_space == gymnasium.spaces.Discrete(25)
    seen = set()
    for iv in range(5):
        for vaso in range(5):
            a = encode_action(iv, vaso)
            assert a == 5 * iv + vaso
            assert decode_action(a) == (iv, vaso)
            seen.add(a)
    assert seen == set(range(25))
    assert len(IV_DOSE) == len(VASO_DOSE) == 5
    assert list(IV_DOSE) == sorted(IV_DOSE) and list(VASO_DOSE) == sorted(VASO_DOSE)
    with pytest.raises(ValueError):
        decode_action(25)
    with pytest.raises(ValueError):
        encode_action(5, 0)


def test_check_env_passes_without_warnings():
    env = gymnasium.make(GYMIC_ID)
    assert isinstance(env.unwrapped, GymicEnv)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    assert obs.shape == (46,) and "outcome" in info and "severity" in info
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert obs.dtype == np.float32 and trunc is False


def test_episode_structure():
    env = GymicEnv()
    act = random_policy(2)
    outcomes, lengths = set(), []
    for ep in range(400):
        obs, info = env.reset(seed=ep)
        assert info["outcome"] is None
        assert env.observation_space.contains(obs)
        for t in range(1, MAX_STEPS + 1):
            obs, r, term, trunc, info = env.step(act(obs))
            assert trunc is False
            assert env.observation_space.contains(obs)
            assert isinstance(r, float) and r in (-15.0, 0.0, 15.0)
            assert isinstance(info["severity"], float)
            if term:
                assert info["outcome"] in ("released", "died")
                assert r == (15.0 if info["outcome"] == "released" else -15.0)
                break
            assert r == 0.0 and info["outcome"] is None
        assert term, "episode did not terminate within MAX_STEPS"
        outcomes.add(info["outcome"])
        lengths.append(t)
        with pytest.raises(RuntimeError):
            env.step(0)  # stepping a finished episode is an error, not a silent restart
    assert outcomes == {"released", "died"}
    assert 1 < np.mean(lengths) < MAX_STEPS
    assert 1 < len(set(lengths))


def test_horizon_ends_by_termination():
    # With a 2-step horizon nearly every episode reaches it; it must still end by termination.
    env = GymicEnv(max_steps=2)
    for ep in range(200):
        env.reset(seed=ep)
        _, _, term1, trunc1, _ = env.step(12)
        if term1:
            continue
        _, r, term2, trunc2, info = env.step(12)
        assert term2 and not trunc1 and not trunc2
        assert r in (-15.0, 15.0) and info["outcome"] in ("released", "died")


def test_determinism():
    def trajectory(env, seed):
        act = random_policy(seed)
        obs, _ = env.reset(seed=seed)
        out, rews = [obs], []
        for _ in range(3):  # three episodes: the generator carries over between resets
            done = False
            while not done:
                obs, r, term, trunc, _ = env.step(act(obs))
                out.append(obs)
                rews.append(r)
                done = term
            obs, _ = env.reset()
            out.append(obs)
        return np.stack(out), np.array(rews)

    used = GymicEnv()
    rollout(random_policy(0), 5, seed0=0, env=used)  # a used env must reset to the same state
    o1, r1 = trajectory(GymicEnv(), 42)
    o2, r2 = trajectory(used, 42)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    o3, _ = trajectory(GymicEnv(), 43)
    assert not np.array_equal(o1[:5], o3[:5])


# --------------------------------------------------------------------------------------------------
# Observation model
# --------------------------------------------------------------------------------------------------

def test_observations_are_roughly_standardised():
    env = GymicEnv()
    act = random_policy(3)
    obs_list = []
    for ep in range(1500):
        obs, _ = env.reset(seed=500_000 + ep)
        obs_list.append(obs)
        done = False
        while not done:
            obs, _, done, _, _ = env.step(act(obs))
            obs_list.append(obs)
    x = np.stack(obs_list)
    assert np.all(np.abs(x.mean(0)) < 0.15), dict(zip(FEATURE_NAMES, x.mean(0).round(2)))
    sd = x.std(0)
    assert np.all((sd > 0.85) & (sd < 1.15)), dict(zip(FEATURE_NAMES, sd.round(2)))

    phys = to_physical(x)
    def col(name):
        return phys[:, F[name]]
    # Binary features and scores are whole numbers; race is one-hot.
    for name in ("is_male", "vent", "qsofa_sysbp_score", "qsofa_gcs_score", "qsofa_resprate_score",
                 "blood_culture_positive"):
        assert set(np.round(col(name), 4)) == {0.0, 1.0}, name
    race = phys[:, F["race_white"]:F["race_other"] + 1]
    assert np.allclose(race.sum(1), 1.0, atol=1e-4)
    for name, hi in (("sofa", 24), ("lods", 22), ("sirs", 4), ("qsofa", 3)):
        v = col(name)
        assert np.allclose(v, np.round(v), atol=1e-3) and v.min() > -1e-3 and v.max() < hi + 1e-3
    # Scores agree with the vitals shown (skip values too close to a threshold for float32).
    assert np.allclose(col("qsofa"), col("qsofa_sysbp_score") + col("qsofa_gcs_score")
                       + col("qsofa_resprate_score"), atol=1e-3)
    sbp, rr = col("SysBP"), col("RespRate")
    ok = np.abs(sbp - 100.0) > 0.01
    assert np.array_equal(np.round(col("qsofa_sysbp_score"))[ok], (sbp <= 100.0)[ok])
    ok = np.abs(rr - 22.0) > 0.01
    assert np.array_equal(np.round(col("qsofa_resprate_score"))[ok], (rr >= 22.0)[ok])
    # Vitals in plausible ranges, and MAP between diastolic and systolic pressure on average.
    assert 60 < col("MeanBP").mean() < 95 and 0 < col("SpO2").max() <= 100.0 + 1e-3
    assert col("DiasBP").mean() < col("MeanBP").mean() < col("SysBP").mean()


# --------------------------------------------------------------------------------------------------
# Dynamics: treatment effects depend on the patient's state
# --------------------------------------------------------------------------------------------------

def _one_step(seed, state, iv, vaso):
    env = GymicEnv()
    env.reset(seed=seed)
    for k, v in state.items():
        setattr(env, k, v)
    env.step(encode_action(iv, vaso))
    return env.latent_state()


@pytest.mark.parametrize("seed", range(5))
def test_treatment_effects_depend_on_state(seed):
    # Same seed -> same noise, so the difference between two arms is the treatment effect.
    dry = {"_vol": -1.5, "_tone": -0.3, "_organ": 0.5, "_inf": 1.0}
    wet = {"_vol": 2.5, "_tone": -0.3, "_organ": 0.5, "_inf": 1.0}
    vasoplegic = {"_vol": 0.0, "_tone": -2.0, "_organ": 0.5, "_inf": 1.0}
    normotensive = {"_vol": 0.5, "_tone": 0.3, "_organ": 0.5, "_inf": 1.0}
    organ = "organ_dysfunction"
    # Fluids help the hypovolaemic patient and harm the fluid-overloaded one.
    assert _one_step(seed, dry, 4, 0)[organ] < _one_step(seed, dry, 0, 0)[organ]
    assert _one_step(seed, dry, 4, 0)["map"] > _one_step(seed, dry, 0, 0)["map"] + 5
    assert _one_step(seed, wet, 4, 0)[organ] > _one_step(seed, wet, 0, 0)[organ]
    # Vasopressors help the hypotensive patient and harm the normotensive one at high dose.
    untreated = _one_step(seed, vasoplegic, 0, 0)
    assert untreated["map"] < 60
    assert _one_step(seed, vasoplegic, 0, 3)[organ] < untreated[organ]
    assert _one_step(seed, normotensive, 0, 4)[organ] > _one_step(seed, normotensive, 0, 0)[organ]


# --------------------------------------------------------------------------------------------------
# Calibration (protocol §4: a random policy averages about +13)
# --------------------------------------------------------------------------------------------------

def test_random_policy_calibration(random_returns):
    assert set(np.unique(random_returns)) <= {-15.0, 15.0}
    assert 11.0 <= random_returns.mean() <= 14.0, random_returns.mean()


def test_rule_based_policy_beats_random(random_returns):
    rule, _ = rollout(rule_based_policy, N_CAL, seed0=200_000)
    gap = rule.mean() - random_returns.mean()
    se = np.sqrt(rule.var() / N_CAL + random_returns.var() / N_CAL)
    assert gap >= 0.5, (rule.mean(), random_returns.mean(), se)


def test_rule_based_policy_reads_the_observation():
    def at(mbp, hct, spo2):
        o = np.zeros(46, dtype=np.float32)  # an average patient ...
        for name, v in (("MeanBP", mbp), ("HEMATOCRIT", hct), ("SpO2", spo2)):  # ... but for these
            o[F[name]] = (v - FEATURE_MEAN[F[name]]) / FEATURE_STD[F[name]]
        return decode_action(rule_based_policy(o))
    assert at(80, 32, 97)[1] == 0 and at(50, 32, 97)[1] == 4  # pressors for hypotension
    assert at(80, 36, 97)[0] > at(80, 32, 97)[0] > at(80, 28, 97)[0] == 0  # fluids for the dry
    assert at(80, 36, 90)[0] == 0  # no fluids when the lungs are wet


@pytest.mark.parametrize("action", [encode_action(4, 4), encode_action(0, 0)])
def test_over_and_under_treatment_are_worse_than_random(random_returns, action):
    rets, _ = rollout(lambda obs: action, 1000, seed0=300_000)
    assert rets.mean() < random_returns.mean() - 2.0, (action, rets.mean())
