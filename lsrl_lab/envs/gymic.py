"""Synthetic sepsis simulator with the GYMIC (gym-sepsis) interface (Sec. 5.1, Appendix A "GYMIC").

The original GYMIC environment is driven by models trained on MIMIC-III patient records, which
cannot be shipped; this is a hand-written replacement with the same interface (46 standardised
features, 25 actions = 5 fluid x 5 vasopressor bins, one step = 4 hours, +15 released / -15 died,
every episode terminates within 24 steps). NOTHING in it comes from patient data: it is a teaching
testbed, not a clinical model. The latent patient, the observation model, the calibration table and
the determinism contract are in docs/gymic.md. Taught in notebooks/02_gymic.
"""

from __future__ import annotations

import functools
import math

import gymnasium
import numpy as np
from gymnasium import spaces

from .. import domains

__all__ = [
    "rollout",
    "FEATURE_NAMES",
    "N_FEATURES",
    "N_ACTIONS",
    "MAX_STEPS",
    "REWARD_RELEASE",
    "REWARD_DEATH",
    "HOURS_PER_STEP",
    "IV_DOSE",
    "VASO_DOSE",
    "OEDEMA_THRESHOLD",
    "FEATURE_MEAN",
    "FEATURE_STD",
    "GymicEnv",
    "decode_action",
    "encode_action",
    "rule_based_policy",
    "to_physical",
]

# --------------------------------------------------------------------------------------------------
# Interface constants (same as the original gym-sepsis)
# --------------------------------------------------------------------------------------------------

FEATURE_NAMES: tuple[str, ...] = (
    "ALBUMIN", "ANION GAP", "BANDS", "BICARBONATE", "BILIRUBIN", "BUN", "CHLORIDE", "CREATININE",
    "DiasBP", "Glucose", "GLUCOSE", "HeartRate", "HEMATOCRIT", "HEMOGLOBIN", "INR", "LACTATE",
    "MeanBP", "PaCO2", "PLATELET", "POTASSIUM", "PT", "PTT", "RespRate", "SODIUM", "SpO2", "SysBP",
    "TempC", "WBC", "age", "is_male", "race_white", "race_black", "race_hispanic", "race_other",
    "height", "weight", "vent", "sofa", "lods", "sirs", "qsofa", "qsofa_sysbp_score",
    "qsofa_gcs_score", "qsofa_resprate_score", "elixhauser_hospital", "blood_culture_positive",
)
N_FEATURES = len(FEATURE_NAMES)
assert N_FEATURES == 46
_IDX = {name: i for i, name in enumerate(FEATURE_NAMES)}

N_IV_BINS = 5
N_VASO_BINS = 5
N_ACTIONS = N_IV_BINS * N_VASO_BINS

MAX_STEPS = 24  # 24 steps of 4 h = 4 days in the ICU
HOURS_PER_STEP = 4
REWARD_RELEASE = 15.0
REWARD_DEATH = -15.0

# Effect size of each bin, in the simulator's own units (see the docstring): fluid adds to the
# latent fluid balance V, the vasopressor dose p raises blood pressure while it is given.
IV_DOSE = (0.0, 0.15, 0.3, 0.5, 0.8)
VASO_DOSE = (0.0, 0.1, 0.25, 0.5, 1.0)
OEDEMA_THRESHOLD = 0.8  # fluid balance above which fluid leaks into the lungs


def encode_action(iv: int, vaso: int) -> int:
    """(IV-fluid bin, vasopressor bin) -> action index, as in gym-sepsis: 5 * iv + vaso."""
    if not (0 <= iv < N_IV_BINS and 0 <= vaso < N_VASO_BINS):
        raise ValueError(f"bins out of range: iv={iv}, vaso={vaso}")
    return N_VASO_BINS * int(iv) + int(vaso)


def decode_action(a: int) -> tuple[int, int]:
    """Action index -> (IV-fluid bin, vasopressor bin)."""
    a = int(a)
    if not 0 <= a < N_ACTIONS:
        raise ValueError(f"action out of range: {a}")
    return divmod(a, N_VASO_BINS)


# --------------------------------------------------------------------------------------------------
# Observation model: physical value = base + sum_k coef_k * x_k + noise, x = latent features below
# --------------------------------------------------------------------------------------------------

# Latent features fed to the observation model (computed each step from the latent state).
_X_NAMES = ("inf", "dry", "wet", "oedema", "organ", "map", "hypo", "lac", "press", "tone")
_XI = {n: i for i, n in enumerate(_X_NAMES)}

# Two hidden measurements used only to compute the scores (not in the original 46 features).
_HIDDEN = ("GCS", "PF")
_ALL = FEATURE_NAMES + _HIDDEN
_AI = {n: i for i, n in enumerate(_ALL)}

# name: (base, {latent: coefficient}, noise sd, lower clip, upper clip)
_OBS_MODEL = {
    "ALBUMIN":     (3.1, {"inf": -0.2, "wet": -0.25}, 0.25, 1.0, 5.5),
    "ANION GAP":   (11.0, {"lac": 1.8, "organ": 1.0}, 2.0, 3.0, 40.0),
    "BANDS":       (2.0, {"inf": 5.0}, 2.5, 0.0, 60.0),
    "BICARBONATE": (26.0, {"lac": -1.8, "organ": -0.8}, 2.0, 5.0, 45.0),
    "BILIRUBIN":   (0.6, {"organ": 0.6}, 0.3, 0.1, 30.0),
    "BUN":         (15.0, {"organ": 9.0, "dry": 8.0}, 5.0, 2.0, 200.0),
    "CHLORIDE":    (104.0, {"wet": 2.0, "dry": -1.0}, 3.0, 80.0, 130.0),
    "CREATININE":  (0.9, {"organ": 0.6, "dry": 0.4}, 0.2, 0.2, 12.0),
    "DiasBP":      (-15.0, {"map": 1.0, "tone": 3.0, "dry": 1.5}, 4.0, 15.0, 140.0),
    "Glucose":     (125.0, {"inf": 15.0, "organ": 5.0}, 25.0, 40.0, 600.0),
    "GLUCOSE":     (125.0, {"inf": 15.0, "organ": 5.0}, 25.0, 40.0, 600.0),
    "HeartRate":   (82.0, {"inf": 10.0, "dry": 10.0, "press": 8.0, "hypo": 4.0}, 7.0, 30.0, 200.0),
    "HEMATOCRIT":  (32.0, {"dry": 4.0, "wet": -3.0}, 1.5, 15.0, 60.0),
    "HEMOGLOBIN":  (10.7, {"dry": 1.3, "wet": -1.0}, 0.5, 5.0, 20.0),
    "INR":         (1.1, {"organ": 0.25}, 0.1, 0.8, 10.0),
    "LACTATE":     (0.0, {"lac": 1.0}, 0.35, 0.3, 25.0),
    "MeanBP":      (0.0, {"map": 1.0}, 4.0, 25.0, 160.0),
    "PaCO2":       (40.0, {"lac": -1.5, "oedema": 3.0}, 4.0, 15.0, 100.0),
    "PLATELET":    (230.0, {"inf": -35.0, "organ": -35.0}, 30.0, 5.0, 800.0),
    "POTASSIUM":   (4.0, {"organ": 0.2}, 0.4, 2.0, 8.0),
    "PT":          (13.0, {"organ": 2.5}, 1.0, 9.0, 80.0),
    "PTT":         (30.0, {"organ": 5.0}, 4.0, 18.0, 150.0),
    "RespRate":    (16.0, {"inf": 3.0, "oedema": 3.5, "hypo": 2.0, "organ": 1.0}, 2.5, 5.0, 60.0),
    "SODIUM":      (139.0, {"dry": 1.5, "wet": -1.0}, 3.0, 115.0, 165.0),
    "SpO2":        (97.5, {"oedema": -2.5, "organ": -0.8, "wet": -0.5}, 1.2, 60.0, 100.0),
    "SysBP":       (30.0, {"map": 1.0, "tone": -6.0, "dry": -3.0}, 6.0, 40.0, 250.0),
    "TempC":       (36.9, {"inf": 0.8}, 0.4, 33.0, 42.0),
    "WBC":         (8.5, {"inf": 5.0}, 2.5, 0.5, 80.0),
    "GCS":         (15.6, {"organ": -1.0, "hypo": -1.2}, 0.6, 3.0, 15.0),
    "PF":          (420.0, {"oedema": -70.0, "organ": -50.0, "inf": -20.0}, 35.0, 40.0, 600.0),
}
# SysBP = MAP + 2/3 PP and DiasBP = MAP - 1/3 PP with pulse pressure PP = 45 - 9 tone - 4.5 dry mmHg
# (vasoplegia widens it, hypovolaemia narrows it), so MAP = (SysBP + 2 DiasBP) / 3 before noise.

_N_ALL = len(_ALL)
_BASE = np.zeros(_N_ALL)
_COEF = np.zeros((_N_ALL, len(_X_NAMES)))
_NOISE_SD = np.zeros(_N_ALL)
_LO = np.full(_N_ALL, -np.inf)
_HI = np.full(_N_ALL, np.inf)
for _name, (_b, _c, _sd, _lo, _hi) in _OBS_MODEL.items():
    _i = _AI[_name]
    _BASE[_i] = _b
    for _k, _v in _c.items():
        _COEF[_i, _XI[_k]] = _v
    _NOISE_SD[_i], _LO[_i], _HI[_i] = _sd, _lo, _hi

# Bounds of the non-modelled features (static covariates and scores).
_STATIC_BOUNDS = {
    "age": (18.0, 95.0), "is_male": (0.0, 1.0), "race_white": (0.0, 1.0),
    "race_black": (0.0, 1.0), "race_hispanic": (0.0, 1.0), "race_other": (0.0, 1.0),
    "height": (140.0, 205.0), "weight": (35.0, 200.0), "vent": (0.0, 1.0), "sofa": (0.0, 24.0),
    "lods": (0.0, 22.0), "sirs": (0.0, 4.0), "qsofa": (0.0, 3.0), "qsofa_sysbp_score": (0.0, 1.0),
    "qsofa_gcs_score": (0.0, 1.0), "qsofa_resprate_score": (0.0, 1.0),
    "elixhauser_hospital": (0.0, 15.0), "blood_culture_positive": (0.0, 1.0),
}
for _name, (_lo, _hi) in _STATIC_BOUNDS.items():
    _LO[_AI[_name]], _HI[_AI[_name]] = _lo, _hi

# Standardisation constants, feature: (mean, sd) in physical units. MEASURED ON THIS SIMULATOR
# (all states visited by the uniformly random policy, 20K episodes, rounded), not from patient data.
# Re-measure them whenever the dynamics change (tests/test_gymic.py checks they still fit).
# Observations are (value - mean) / sd, so they come out roughly z-scored like gym-sepsis's inputs.
_NORMALISATION = {
    "ALBUMIN": (2.864, 0.281), "ANION GAP": (15.68, 3.39), "BANDS": (5.328, 3.29),
    "BICARBONATE": (21.5, 3.31), "BILIRUBIN": (1.109, 0.482), "BUN": (25.13, 9.19),
    "CHLORIDE": (104.5, 3.34), "CREATININE": (1.534, 0.509), "DiasBP": (61.63, 15.0),
    "Glucose": (139.0, 26.3), "GLUCOSE": (139.0, 26.1), "HeartRate": (95.06, 12.4),
    "HEMATOCRIT": (31.99, 3.58), "HEMOGLOBIN": (10.68, 1.18), "INR": (1.311, 0.187),
    "LACTATE": (2.128, 1.38), "MeanBP": (77.45, 15.0), "PaCO2": (37.15, 4.6),
    "PLATELET": (177.5, 41.2), "POTASSIUM": (4.169, 0.419), "PT": (15.12, 1.87),
    "PTT": (34.23, 5.09), "RespRate": (19.57, 3.52), "SODIUM": (139.0, 3.22), "SpO2": (96.32, 1.88),
    "SysBP": (109.0, 15.8), "TempC": (37.42, 0.544), "WBC": (11.77, 3.4), "age": (65.02, 15.6),
    "is_male": (0.5619, 0.496), "race_white": (0.7028, 0.457), "race_black": (0.09538, 0.294),
    "race_hispanic": (0.04947, 0.217), "race_other": (0.1524, 0.359), "height": (169.7, 9.92),
    "weight": (81.06, 19.4), "vent": (0.1513, 0.358), "sofa": (5.66, 2.74), "lods": (2.699, 2.55),
    "sirs": (1.698, 1.17), "qsofa": (0.8655, 0.969), "qsofa_sysbp_score": (0.2572, 0.437),
    "qsofa_gcs_score": (0.395, 0.489), "qsofa_resprate_score": (0.2133, 0.41),
    "elixhauser_hospital": (2.614, 1.82), "blood_culture_positive": (0.3828, 0.486),
}
assert tuple(_NORMALISATION) == FEATURE_NAMES
FEATURE_MEAN = np.array([m for m, _ in _NORMALISATION.values()])
FEATURE_STD = np.array([s for _, s in _NORMALISATION.values()])
FEATURE_MEAN.setflags(write=False)
FEATURE_STD.setflags(write=False)
_MU = FEATURE_MEAN
_ISD = 1.0 / FEATURE_STD
# Observation bounds follow from clipping the physical values to plausible ranges.
_OBS_LOW = ((_LO[:N_FEATURES] - _MU) * _ISD).astype(np.float32)
_OBS_HIGH = ((_HI[:N_FEATURES] - _MU) * _ISD).astype(np.float32)


def to_physical(obs: np.ndarray) -> np.ndarray:
    """Undo the standardisation: observation -> physical units (mmHg, mmol/L, ...)."""
    return np.asarray(obs, dtype=np.float64) * FEATURE_STD + FEATURE_MEAN


def _sigmoid(z: float) -> float:
    if z >= 0:
        return 1.0 / (1.0 + math.exp(-z))
    e = math.exp(z)
    return e / (1.0 + e)


# Positions of the measurements the scores are computed from.
(_J_SBP, _J_MBP, _J_HR, _J_RR, _J_TEMP, _J_WBC, _J_BANDS, _J_PACO2, _J_PLT, _J_BILI, _J_CR, _J_BUN,
 _J_PT, _J_GCS, _J_PF) = (_AI[n] for n in (
    "SysBP", "MeanBP", "HeartRate", "RespRate", "TempC", "WBC", "BANDS", "PaCO2", "PLATELET",
    "BILIRUBIN", "CREATININE", "BUN", "PT", "GCS", "PF"))

_NOISE_BLOCK = 256  # noise rows drawn per refill (one row per observation)
_I_RACE0 = _AI["race_white"]
_STATIC_IDX = [_AI[n] for n in ("age", "is_male", "height", "weight", "elixhauser_hospital",
                                "blood_culture_positive")]


class GymicEnv(gymnasium.Env):
    """Synthetic sepsis patient; one step = 4 hours of treatment. See the module docstring."""

    metadata = {"render_modes": [], "render_fps": 1}

    def __init__(self, render_mode: str | None = None, max_steps: int = MAX_STEPS):
        if render_mode is not None:
            raise ValueError("GymicEnv has no render modes")
        self.render_mode = None
        if int(max_steps) < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.max_steps = int(max_steps)
        self.observation_space = spaces.Box(_OBS_LOW, _OBS_HIGH, shape=(N_FEATURES,),
                                            dtype=np.float32)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._k = _NOISE_BLOCK  # empty noise buffer
        self._t = 0
        self._done = True

    # ---------------------------------------------------------------------------------------------
    def _refill(self) -> None:
        # Noise is drawn in blocks: one numpy call per 256 steps instead of several per step.
        rng = self.np_random
        self._lat_noise = rng.standard_normal((_NOISE_BLOCK, 4)).tolist()
        self._u_noise = rng.random(_NOISE_BLOCK).tolist()
        self._obs_noise = rng.standard_normal((_NOISE_BLOCK, _N_ALL)) * _NOISE_SD
        self._k = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._k = _NOISE_BLOCK  # drop noise drawn from the previous generator
        rng = self.np_random
        z = rng.standard_normal(8).tolist()
        u = rng.random(4).tolist()

        # Static covariates (hand-picked, plausible ICU-population numbers; not fitted to any data).
        age = min(95.0, max(18.0, 64.0 + 16.0 * z[0]))
        is_male = float(u[0] < 0.56)
        race = 0 if u[1] < 0.70 else 1 if u[1] < 0.80 else 2 if u[1] < 0.85 else 3
        height = min(205.0, max(140.0, (176.0 if is_male else 162.0) + 7.0 * z[1]))
        bmi = min(50.0, max(16.0, 28.0 + 6.0 * z[2]))
        weight = min(200.0, max(35.0, bmi * (height / 100.0) ** 2))
        elix = float(min(15, rng.poisson(max(0.5, 2.5 + 0.05 * (age - 64.0)))))
        bcp = float(u[2] < 0.35)
        # A few infections do not respond to the standard antibiotics (hidden from the agent).
        self._clear = 0.99 if u[3] < 0.06 else 0.82
        # Frailty: older / more comorbid patients clear infection and heal organs more slowly.
        self._frail = 0.03 * (age - 64.0) + 0.15 * (elix - 2.5)
        self._heal_rate = 0.15 * max(0.2, 1.0 - 0.15 * self._frail)  # organ recovery per step

        # Initial latent state: most patients arrive infected, somewhat dry and vasoplegic.
        self._inf = max(0.1, 1.0 + 0.3 * bcp + 0.4 * z[3])
        self._vol = -0.6 * self._inf + 0.8 * z[4]
        self._tone = -0.5 * self._inf + 0.4 * z[5]
        self._organ = max(0.0, 0.2 + 0.3 * self._inf + 0.1 * self._frail + 0.25 * z[6])
        self._vent = float(z[7] < -2.0 + self._organ)  # already ventilated on admission
        self._press = 0.0

        static = _BASE.copy()
        static[_STATIC_IDX] = (age, is_male, height, weight, elix, bcp)
        static[_I_RACE0 + race] = 1.0
        self._static = static
        self._t = 0
        self._done = False
        m = self._map()
        obs = self._observe(m, max(0.0, 65.0 - m) / 10.0)
        return obs, {"outcome": None, "severity": self.severity, "t": 0}

    # ---------------------------------------------------------------------------------------------
    @property
    def severity(self) -> float:
        """Scalar summary of how sick the patient is (decides the outcome at MAX_STEPS)."""
        return self._organ + 0.5 * self._inf

    def latent_state(self) -> dict:
        """The hidden patient state, for teaching and debugging (an agent must not use it)."""
        return {"infection": self._inf, "fluid_balance": self._vol, "vascular_tone": self._tone,
                "organ_dysfunction": self._organ, "vasopressor": self._press, "vent": self._vent,
                "frailty": self._frail, "resistant": self._clear > 0.9, "map": self._map(),
                "severity": self.severity}

    def get_state(self) -> dict:
        """The whole simulator state (latent patient, noise blocks, counters, RNG), for a checkpoint."""
        own = {k: v for k, v in vars(self).items() if k.startswith("_") and not k.startswith("_np_random")}
        return {"own": own, "rng": self.np_random.bit_generator.state}

    def set_state(self, state: dict) -> None:
        for name, value in state["own"].items():
            setattr(self, name, value)
        self.np_random.bit_generator.state = state["rng"]

    def _map(self) -> float:
        v = self._vol
        if v < 0.0:
            preload = 12.0 * v
            # Vasopressors work poorly in an empty circulation.
            p_eff = self._press * (1.0 + 0.35 * v if v > -2.0 else 0.3)
        else:
            preload = 4.0 * v if v < 1.5 else 6.0  # extra fluid barely raises MAP
            p_eff = self._press
        return 78.0 + preload + 14.0 * self._tone + 25.0 * p_eff

    def _observe(self, m: float, hypo: float) -> np.ndarray:
        if self._k >= _NOISE_BLOCK:
            self._refill()
        noise = self._obs_noise[self._k]
        self._k += 1
        v = self._vol
        # (conditional expressions instead of max(): this runs every step)
        dry = -v if v < 0.0 else 0.0
        wet = v if v > 0.0 else 0.0
        oedema = v - OEDEMA_THRESHOLD if v > OEDEMA_THRESHOLD else 0.0
        lac = 1.0 + 2.0 * hypo + 0.4 * self._inf + 0.5 * self._organ + 0.3 * dry
        x = np.array((self._inf, dry, wet, oedema, self._organ, m, hypo, lac, self._press,
                      self._tone))  # order of _X_NAMES
        phys = np.dot(_COEF, x)
        phys += self._static
        phys += noise
        np.maximum(phys, _LO, out=phys)
        np.minimum(phys, _HI, out=phys)
        g = phys.tolist()
        sbp, mbp, hr, rr, temp = g[_J_SBP], g[_J_MBP], g[_J_HR], g[_J_RR], g[_J_TEMP]
        wbc, bands, paco2, plt, bili = g[_J_WBC], g[_J_BANDS], g[_J_PACO2], g[_J_PLT], g[_J_BILI]
        cr, bun, pt, gcs, pf = g[_J_CR], g[_J_BUN], g[_J_PT], g[_J_GCS], g[_J_PF]
        vent = self._vent
        p = self._press

        # Scores from the (noisy) measurements, following the usual point tables, simplified.
        sofa = ((pf < 400.0) + (pf < 300.0) + ((pf < 200.0) and vent) + ((pf < 100.0) and vent)
                + (plt < 150.0) + (plt < 100.0) + (plt < 50.0) + (plt < 20.0)
                + (bili >= 1.2) + (bili >= 2.0) + (bili >= 6.0) + (bili >= 12.0)
                + (4 if p > 0.25 else 3 if p > 0.0 else 1 if mbp < 70.0 else 0)
                + (gcs < 14.5) + (gcs < 12.5) + (gcs < 9.5) + (gcs < 5.5)
                + (cr >= 1.2) + (cr >= 2.0) + (cr >= 3.5) + (cr >= 5.0))
        lods = ((5 if gcs < 5.5 else 3 if gcs < 8.5 else 1 if gcs < 13.5 else 0)
                + (3 if sbp < 70.0 else 1 if (sbp < 90.0 or hr >= 140.0) else 0)
                + (5 if cr >= 2.0 else 3 if (cr >= 1.6 or bun >= 28.0) else 1 if bun >= 17.0 else 0)
                + ((3 if pf < 150.0 else 1) if vent else 0)
                + (1 if (plt < 50.0 or wbc < 2.5 or wbc >= 50.0) else 0)
                + (1 if (bili >= 2.0 or pt > 16.0) else 0))
        sirs = ((temp > 38.0 or temp < 36.0) + (hr > 90.0) + (rr > 20.0 or paco2 < 32.0)
                + (wbc > 12.0 or wbc < 4.0 or bands > 10.0))
        q_bp = float(sbp <= 100.0)
        q_gcs = float(gcs < 14.5)
        q_rr = float(rr >= 22.0)
        phys[36:44] = (vent, sofa, lods, sirs, q_bp + q_gcs + q_rr, q_bp, q_gcs, q_rr)
        obs = phys[:N_FEATURES]
        obs -= _MU
        obs *= _ISD
        return obs.astype(np.float32)

    # ---------------------------------------------------------------------------------------------
    def step(self, action):
        # One 4-hour step, written out in the order of docs/gymic.md's six dynamics steps (about 60 lines):
        # split into helpers it would scatter one model across the file and cost a call per line of it.
        if self._done:
            raise RuntimeError("step() called on a finished episode; call reset()")
        a = int(action)
        if not 0 <= a < N_ACTIONS:
            raise ValueError(f"invalid action {action!r}")
        f = IV_DOSE[a // N_VASO_BINS]
        p = VASO_DOSE[a % N_VASO_BINS]
        if self._k >= _NOISE_BLOCK:
            self._refill()
        e0, e1, e2, e3 = self._lat_noise[self._k]
        u = self._u_noise[self._k]
        inf, v, tone, organ, frail = self._inf, self._vol, self._tone, self._organ, self._frail

        # Infection: cleared by standard care (antibiotics), slower in frail / failing patients.
        inf = inf * (self._clear + 0.03 * frail + 0.03 * organ) + 0.08 * e0
        if inf < 0.0:
            inf = 0.0
        # Fluid balance: capillary leak drains it, fluids fill it, working kidneys remove excess,
        # and a dry patient slowly refills (drinking, reabsorption).
        kidney = 1.0 - 0.3 * organ - 0.1 * frail
        if kidney < 0.2:
            kidney = 0.2
        v += -0.25 * inf + f + 0.1 * e1 + (-0.4 * kidney * v if v > 0.0 else -0.1 * v)
        # Vascular tone relaxes towards an infection-driven target (vasoplegia).
        tone = tone + 0.4 * (-0.6 * inf - tone) + 0.08 * e2
        self._inf, self._vol, self._tone, self._press = inf, v, tone, p

        m = self._map()
        hypo = (65.0 - m) / 10.0 if m < 65.0 else 0.0  # hypoperfusion
        oedema = v - OEDEMA_THRESHOLD if v > OEDEMA_THRESHOLD else 0.0  # fluid overload
        # Pressor harm: vasoconstriction on top of an adequate pressure, plus dose toxicity.
        press_harm = p * ((m - 90.0) / 10.0 if m > 90.0 else 0.0) + 0.15 * p * p
        heal = self._heal_rate if hypo < 0.1 else 0.3 * self._heal_rate
        organ += (0.25 * hypo + 0.3 * oedema + 0.2 * press_harm + 0.05 * inf - heal * organ
                  + 0.05 * e3)
        if organ < 0.0:
            organ = 0.0
        self._organ = organ
        if oedema > 1.0 or organ > 2.5:
            self._vent = 1.0  # respiratory failure -> intubated, stays on the ventilator

        self._t += 1
        sev = organ + 0.5 * inf
        p_die = _sigmoid(-9.8 + 2.0 * organ + 1.0 * hypo + 0.3 * frail)
        # Stable patients leave the ICU, but hardly while still on a high vasopressor dose.
        stable = inf < 0.5 and organ < 1.2 and hypo == 0.0
        p_release = 0.4 * (1.0 - p) if stable else 0.0
        if u < p_die:
            outcome = "died"
        elif u < p_die + p_release:
            outcome = "released"
        elif self._t >= self.max_steps:
            outcome = "died" if sev >= 2.6 else "released"
        else:
            outcome = None
        if outcome is None:
            reward, terminated = 0.0, False
        else:
            reward = REWARD_RELEASE if outcome == "released" else REWARD_DEATH
            terminated = True
            self._done = True
        obs = self._observe(m, hypo)
        return obs, reward, terminated, False, {"outcome": outcome, "severity": sev, "t": self._t}


_I_MBP, _I_HCT, _I_SPO2 = _IDX["MeanBP"], _IDX["HEMATOCRIT"], _IDX["SpO2"]


def rule_based_policy(obs: np.ndarray) -> int:
    """A simple bedside rule that reads only the observation (never the latent state).

    Fluids: haematocrit is the fluid-status signal (high = haemoconcentrated / dry, low = diluted),
    and low SpO2 warns of fluid on the lungs; so no fluid if SpO2 < 94 % or HCT < 30 %, otherwise
    IV bin 4 / 3 / 2 for HCT >= 33.5 / >= 31.5 / below.
    Vasopressors: one bin per 5 mmHg of MeanBP below 70 (bin 1 under 70, ..., bin 4 under 55).
    """
    mbp = float(obs[_I_MBP]) * FEATURE_STD[_I_MBP] + FEATURE_MEAN[_I_MBP]
    hct = float(obs[_I_HCT]) * FEATURE_STD[_I_HCT] + FEATURE_MEAN[_I_HCT]
    spo2 = float(obs[_I_SPO2]) * FEATURE_STD[_I_SPO2] + FEATURE_MEAN[_I_SPO2]
    if spo2 < 94.0 or hct < 30.0:
        iv = 0
    elif hct >= 33.5:
        iv = 4
    elif hct >= 31.5:
        iv = 3
    else:
        iv = 2
    vaso = 0 if mbp >= 70.0 else 1 if mbp >= 65.0 else 2 if mbp >= 60.0 else 3 if mbp >= 55.0 else 4
    return encode_action(iv, vaso)


def rollout(policy, episodes: int, seed0: int = 0, env: GymicEnv | None = None):
    """Returns and lengths of `episodes` episodes of policy(obs) -> action; episode i is reset with seed0 + i.

    For plain (non-learning) policies such as `rule_based_policy`; taught in notebooks/02_gymic.
    """
    env = env or GymicEnv()
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=int)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed0 + i)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            returns[i] += reward
            lengths[i] += 1
            done = terminated or truncated
    return returns, lengths


# --- the domain (lsrl_lab.domains) ------------------------------------------------------------------

@functools.cache
def presets() -> dict:
    """GYMIC's budgets (docs/protocol.md §3-5)."""
    from ..agents.rainbow import RainbowConfig
    from ..config import Preset, RunSettings, small_batches
    return {
        # GYMIC paper budget (the paper gives none): the smallest at which None's evaluation curve
        # has clearly plateaued on this simulator. Measured: None, 2 seeds x 400K env steps, eval
        # every 10K over 100 episodes: the seed-mean return rises from 12.75 at step 0 to 14.25 at
        # 40K, then stays in [13.65, 15.0] (mean 14.6) at every eval from 60K to 400K. 100K env steps
        # puts the whole last-10% window (the R of RSI) on that plateau with a 40K-step margin. The paper
        # gives no evaluation schedule for GYMIC: every 2K env steps puts 5 evaluations in that window.
        "paper": Preset(RunSettings(total_steps=100_000, eval_every=2_000, eval_episodes=100,
                                    checkpoint_every=50_000),
                        RainbowConfig(learning_starts=20_000, target_update=1_000)),
        # The main job's budget: all six criteria finish in minutes on a 2-core laptop.
        "quick": Preset(RunSettings(total_steps=40_000, eval_every=1_000, eval_episodes=50, checkpoint_every=10_000),
                        RainbowConfig(learning_starts=5_000, target_update=1_000, replay_capacity=100_000)),
        # Seconds per run, for tests and notebooks under CI: a short warm-up, FIX_100 and small
        # batches so that the criteria switch within 2K env steps.
        "smoke": Preset(RunSettings(total_steps=2_000, eval_every=1_000, eval_episodes=5),
                        RainbowConfig(learning_starts=400, target_update=200, replay_capacity=5_000),
                        small_batches()),
    }


domains.register(domains.Domain(
    name="gymic", agent="rainbow", make=lambda _task, _evaluation: GymicEnv(), presets=presets,
    figures=(domains.Figure("fig1_gymic.png", "Fig. 1, GYMIC", "plot_comparison"),)))
