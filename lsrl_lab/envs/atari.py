"""Atari 2600 games through ale-py + Gymnasium with the paper's preprocessing (Sec. 5.1-5.2, App. B; protocol §4).

The 56 games of the paper (`GAMES`, ALE's spelling). `make_atari(game)` builds ALE/<Game>-v5 without
sticky actions and with the 108K-frame cap, then AtariPreprocessing (1-30 no-op starts, action repeat 4
with a max over the last 2 frames, 84x84 grey uint8), then `LifeLossAndFireReset` (a life loss ends a
training episode but not the game, `info["game_over"]` marks real ends; FIRE after resets where the
game needs it). Every convention, with the reasons: docs/atari.md. Needs `pip install "lsrl_lab[atari]"`.
Taught in notebooks/03_atari.
"""

from __future__ import annotations

import functools

import gymnasium

from .. import domains
from ..errors import LsrlError
from ..names import close_matches, name_key

__all__ = ["GAMES", "LifeLossAndFireReset", "make_atari", "resolve_game"]

GAMES: tuple[str, ...] = (
    "Alien", "Amidar", "Assault", "Asterix", "Asteroids", "Atlantis", "BankHeist", "BattleZone",
    "BeamRider", "Berzerk", "Bowling", "Boxing", "Breakout", "Centipede", "ChopperCommand",
    "CrazyClimber", "Defender", "DemonAttack", "DoubleDunk", "Enduro", "FishingDerby", "Freeway",
    "Frostbite", "Gopher", "Gravitar", "Hero", "IceHockey", "Jamesbond", "Kangaroo", "Krull",
    "KungFuMaster", "MontezumaRevenge", "MsPacman", "NameThisGame", "Phoenix", "Pitfall", "Pong",
    "PrivateEye", "Qbert", "Riverraid", "RoadRunner", "Robotank", "Seaquest", "Skiing", "Solaris",
    "SpaceInvaders", "StarGunner", "Tennis", "TimePilot", "Tutankham", "UpNDown", "Venture",
    "VideoPinball", "WizardOfWor", "YarsRevenge", "Zaxxon",
)
"""The paper's 56 games, spelled as ALE's env ids ``ALE/<Name>-v5`` spell them."""

NOOP_MAX = 30
"""Most no-op frames at the start of a game (1 to NOOP_MAX, uniform)."""
FRAME_SKIP = 4
"""Frames per agent step (action repeat)."""
SCREEN_SIZE = 84
"""Side of the square grey-scale observation, pixels."""
MAX_FRAMES_PER_EPISODE = 108_000
"""Frames (not agent steps) after which the ALE truncates a game: 27K agent steps."""

_INSTALL_HINT = 'pip install "lsrl_lab[atari]" (from a clone: pip install -e ".[atari]")'
NOOP, FIRE = 0, 1  # action indices in every minimal action set that has FIRE


_BY_KEY = {name_key(g): g for g in GAMES}


def resolve_game(name: str) -> str:
    """The ALE spelling of one of the 56 games: "pong", "montezuma_revenge", "MontezumaRevenge" -> "Pong", ...

    Case, underscores, hyphens and spaces are ignored. Unknown names raise LsrlError with the closest
    matches.
    """
    if not isinstance(name, str):
        raise LsrlError(f"an Atari game name must be a string, got {name!r}; lsrl_lab.envs.atari.GAMES lists all 56")
    key = name_key(name)
    if key in _BY_KEY:
        return _BY_KEY[key]
    if key == "surround":
        raise LsrlError("surround is not one of the paper's 56 Atari games (atari-py did not support it); "
                        "lsrl_lab.envs.atari.GAMES lists all 56")
    close = close_matches(name, GAMES)
    hint = f"did you mean {', '.join(close)}? " if close else ""
    raise LsrlError(f"unknown Atari game {name!r} ({hint}lsrl_lab.envs.atari.GAMES lists all 56)")


class LifeLossAndFireReset(gymnasium.Wrapper):
    """Life loss as the end of a training episode (baselines EpisodicLifeEnv) and FIRE after reset (FireResetEnv).

    Wraps an AtariPreprocessing env; see the module docstring for the semantics of
    ``info["game_over"]`` and of ``reset()`` after a life loss. ``evaluation=True`` plays full games and
    presses FIRE after a lost life too.
    """

    def __init__(self, env: gymnasium.Env, evaluation: bool = False):
        super().__init__(env)
        self.evaluation = evaluation
        self.fire = "FIRE" in env.unwrapped.get_action_meanings()
        self.lives = 0
        self.life_lost = False  # the last step lost a life without ending the game

    @property
    def ale(self):
        """The ALE interface underneath (frame counters, lives, settings)."""
        return self.env.unwrapped.ale

    def get_state(self) -> dict:
        """The emulator (RAM, frame counters, its RNG), the no-op RNG, the max-pool buffer, the life
        counters: what a checkpoint needs to continue the game bit for bit."""
        pre, core = self.env, self.env.unwrapped
        return {"ale": core.ale.cloneState(include_rng=True).serialize(), "rng": core.np_random.bit_generator.state,
                "obs_buffer": [b.copy() for b in pre.obs_buffer], "pre_lives": pre.lives,
                "pre_game_over": pre.game_over, "lives": self.lives, "life_lost": self.life_lost}

    def set_state(self, state: dict) -> None:
        import ale_py
        pre, core = self.env, self.env.unwrapped
        core.ale.restoreState(ale_py.ALEState(state["ale"]))
        core.np_random.bit_generator.state = state["rng"]
        for buf, saved in zip(pre.obs_buffer, state["obs_buffer"]):
            buf[...] = saved
        pre.lives, pre.game_over = int(state["pre_lives"]), bool(state["pre_game_over"])
        self.lives, self.life_lost = int(state["lives"]), bool(state["life_lost"])

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        lives = info["lives"]
        game_over = terminated or truncated
        # lives > 0: Qbert shows 0 lives for a few frames before its game over (baselines' check)
        lost = not game_over and 0 < lives < self.lives
        self.life_lost = lost and not self.evaluation
        self.lives = lives
        if lost and self.evaluation and self.fire:
            # serve again after a lost life, so that a greedy policy that never presses FIRE cannot stall
            # the game until the 108K-frame cap (docs/deviations.md); the press's reward counts
            obs, fire_reward, terminated, truncated, info = self.env.step(FIRE)
            reward += fire_reward
            game_over, self.lives = terminated or truncated, info["lives"]
        info["game_over"] = game_over
        return obs, reward, terminated or self.life_lost, truncated, info

    def reset(self, *, seed=None, options=None):
        new_game = seed is not None or options is not None or not self.life_lost
        if not new_game:
            obs, _, terminated, truncated, info = self.env.step(NOOP)
            new_game = terminated or truncated
        if new_game:
            obs, info = self.env.reset(seed=seed, options=options)
        if self.fire:
            for action in (FIRE, 2):
                obs, _, terminated, truncated, step_info = self.env.step(action)
                info.update(step_info)
                if terminated or truncated:
                    obs, info = self.env.reset()
                    new_game = True
        self.life_lost = False
        self.lives = self.ale.lives()
        info["lives"] = self.lives
        info["new_game"] = new_game
        return obs, info


def _import_atari():
    try:
        import ale_py
        import cv2  # noqa: F401  (AtariPreprocessing resizes with it)
    except ImportError as e:
        raise LsrlError(
            f"Atari environments need ale-py and OpenCV ({e.name or e} is missing); install them with {_INSTALL_HINT} "
            "(it brings ale-py with its ROMs and opencv-python-headless, OpenCV's headless build, which "
            "gymnasium's AtariPreprocessing uses to resize frames)"
        ) from e
    gymnasium.register_envs(ale_py)
    return ale_py


def make_atari(game: str, evaluation: bool = False) -> gymnasium.Env:
    """A fresh Atari env for one of the 56 games: single (84, 84) uint8 frames, minimal action set.

    ``evaluation=False`` is the training env (a life loss ends the episode, ``info["game_over"]``
    tells a real game end); ``evaluation=True`` plays full games. Seed with ``env.reset(seed=...)``.
    """
    name = resolve_game(game)
    _import_atari()
    ale_env = gymnasium.make(
        f"ALE/{name}-v5",
        frameskip=1,
        repeat_action_probability=0.0,
        full_action_space=False,
        max_num_frames_per_episode=MAX_FRAMES_PER_EPISODE,
        # AtariPreprocessing reads the ALE screen itself; grayscale only makes the skipped frames cheap
        obs_type="grayscale",
        disable_env_checker=True,
    ).unwrapped  # drop OrderEnforcing; v5 registers no TimeLimit
    env = gymnasium.wrappers.AtariPreprocessing(
        ale_env,
        noop_max=NOOP_MAX,
        frame_skip=FRAME_SKIP,
        screen_size=SCREEN_SIZE,
        terminal_on_life_loss=False,
        grayscale_obs=True,
        grayscale_newaxis=False,
        scale_obs=False,
    )
    return LifeLossAndFireReset(env, evaluation=evaluation)


# --- the domain (lsrl_lab.domains) ------------------------------------------------------------------

@functools.cache
def presets() -> dict:
    """Atari's budgets (docs/protocol.md §3-5)."""
    from ..agents.rainbow import RainbowConfig
    from ..config import Preset, RunSettings, small_batches
    cnn = {"encoder": "nature_cnn", "stream_hidden": 512}
    return {
        # 3M agent steps (12M frames), Nature CNN + 512-unit dueling streams, target copy every 8K
        # steps, 1M replay; the deployed policy plays 10 full games every 100K steps (protocol §3-5).
        "paper": Preset(RunSettings(total_steps=3_000_000, eval_every=100_000, eval_episodes=10,
                                    checkpoint_every=100_000),
                        RainbowConfig(learning_starts=20_000, target_update=8_000, **cnn)),
        # A first look on a laptop: the start of the learning curve.
        "quick": Preset(RunSettings(total_steps=100_000, eval_every=25_000, eval_episodes=3, checkpoint_every=25_000),
                        RainbowConfig(learning_starts=10_000, target_update=2_000, replay_capacity=100_000, **cnn)),
        # A budget for a Pong run that learns: the paper's Rainbow settings (20K warm-up, target copy every
        # 8K agent steps, 1M replay) over 1M agent steps (4M frames), the deployed policy playing 5 full
        # games every 10K steps, so the last 10% (the R of RSI) holds 10 evaluations, 50 games. None keeps
        # the Fig. 2 record (criteria/none.py), one measurement every 100 updates. The count bonus hashes
        # x - f_0 (bonus_reference="first"): on raw frames it met 7 codes in 125K states of Pong and
        # explored nothing (docs/protocol.md §3). The preset first ended at 500K; None had not learned by
        # then, so it was made 1M with PER's beta still annealed over the first 500K (beta_steps), which
        # lets that run continue from its checkpoint unchanged (docs/checkpoints.md, "Making a run longer").
        "learn": Preset(RunSettings(total_steps=1_000_000, eval_every=10_000, eval_episodes=5,
                                    checkpoint_every=25_000),
                        RainbowConfig(learning_starts=20_000, target_update=8_000, bonus_reference="first",
                                      beta_steps=500_000, **cnn),
                        {"none": {"probe_every": 100}}),
        # Seconds per run (CI, the lesson): about 150 updates; one game at the start and the end, each cut
        # after 200 agent steps (an untrained agent's full game of Pong takes about 760).
        "smoke": Preset(RunSettings(total_steps=800, eval_every=800, eval_episodes=1, eval_max_steps=200),
                        RainbowConfig(learning_starts=200, target_update=200, replay_capacity=2_000, **cnn),
                        small_batches(batch_size=32, recent=500)),
    }


def _human_score(game: str, reward: float) -> float:
    from ..metrics import human_normalized_score
    return float(human_normalized_score(game, reward))


domains.register(domains.Domain(
    name="atari", agent="rainbow", make=lambda game, evaluation: make_atari(game, evaluation=evaluation),
    presets=presets, tasks=GAMES, resolve=resolve_game, step_unit="agent steps",
    naming="'atari:<Game>' with one of the 56 games in lsrl_lab.envs.atari.GAMES, e.g. 'atari:Pong'",
    figures=(domains.Figure("fig3_atari.png", "Fig. 3, Atari", "plot_atari_summary"),
             domains.Figure("fig4_atari.png", "Fig. 4, Atari", "plot_grid", {"ncols": 4})),
    human_score=_human_score, requires=("ale_py", "cv2")))
