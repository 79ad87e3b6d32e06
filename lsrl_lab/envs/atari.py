"""Atari 2600 games through ale-py + Gymnasium with the paper's preprocessing (Sec. 5.1-5.2, App. B; SPEC §4).

The paper trains Rainbow on 56 Atari games (Sec. 5.1; the 57 of ``data/atari_human_random.csv``
minus surround, which atari-py did not support, footnote in Sec. 1) and scores them by the human
normalised score (Sec. 5.2). App. B.1 names the games; App. B.2's table "Additional hyper-parameters
for experiments in Atari games" gives the preprocessing: grey-scale 84×84 observations, 4 stacked
frames, each action repeated 4 times, at most 108K frames per episode. SPEC §4 fills in the rest of
the DQN/Rainbow protocol. ``make_atari(game)`` builds it as

1. ``ALE/<Game>-v5`` with ``frameskip=1`` (the repeat is done below), ``repeat_action_probability=0``
   (no sticky actions; v5 defaults to 0.25), the minimal action set and
   ``max_num_frames_per_episode=108_000``: the ALE itself truncates a game at 108K frames
   (27K agent steps). The registered v5 envs carry no ``TimeLimit``; the ``OrderEnforcing`` and
   ``PassiveEnvChecker`` wrappers of ``gymnasium.make`` are left off (this is stepped millions of times).
2. ``gymnasium.wrappers.AtariPreprocessing``: 1 to 30 no-op frames at reset (count drawn from the
   env's seeded RNG), action repeat 4 with the max over the grey screens of the last 2 frames, resize
   to 84×84 (OpenCV, ``INTER_AREA``), uint8. Life loss is not handled there.
3. :class:`LifeLossAndFireReset` (below): life loss ends a training episode, FIRE after every reset.

Observations are single ``(84, 84)`` uint8 frames: the loop stacks 4 of them (``lsrl_lab.loop``).
Rewards are the game's own; the agent clips them to [-1, 1] (App. B.2, the basic Rainbow table).

Episodes, life loss and ``info["game_over"]``
---------------------------------------------
* Training env (``evaluation=False``): losing a life returns ``terminated=True`` with
  ``info["game_over"] = False``. The next ``reset()`` (without a seed) does *not* restart the game:
  as in baselines' ``EpisodicLifeEnv`` it takes one no-op agent step (4 frames) and carries on with
  the remaining lives, so a training "episode" is one life. Only a real end of the game -- the ALE's
  game over (``terminated``) or the 108K-frame cap (``truncated``) -- sets ``info["game_over"] = True``,
  and only then does ``reset()`` start a new game (with no-op starts). The 108K frames count from the
  start of the game, across its lives. ``reset(seed=...)`` always starts a new game.
* Evaluation env (``evaluation=True``): a life loss is not terminal; an episode is a full game.
* FIRE: in games whose action meanings include "FIRE" (49 of the 56; it is always action 1) every
  reset -- new game or after a life loss, training or evaluation -- presses FIRE (action 1) and then
  action 2, one agent step each, exactly as baselines' ``FireResetEnv`` (kept for comparability with
  the DQN-lineage code; should a press end the game, a new game starts there). Without it Breakout
  never serves its ball. The rewards of these steps and of the no-op step are dropped. Evaluation
  games get FIRE only at reset: after a life loss the agent has to press FIRE itself (as with
  baselines' FireResetEnv without EpisodicLifeEnv).
* ``info`` is the ALE's (``"lives"``, ``"episode_frame_number"``, ``"frame_number"``) plus
  ``"game_over"`` on every step and ``"new_game"`` on every reset (False after a life loss).
* Seeding: ``reset(seed=s)`` seeds both the ALE and the no-op RNG, so the same seed and actions give
  identical frames; later unseeded resets continue that RNG.
* The frame of the step that ends a game mid-repeat may be stale (AtariPreprocessing stops the repeat
  at the end); it is never bootstrapped from.

Install the extra with ``pip install "lsrl_lab[atari]"`` (ale-py with its ROMs, and OpenCV's headless
build, which AtariPreprocessing needs for resizing).
"""

from __future__ import annotations

import difflib

import gymnasium

from ..errors import LsrlError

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

_INSTALL_HINT = 'pip install "lsrl_lab[atari]"'
NOOP, FIRE = 0, 1  # action indices in every minimal action set that has FIRE


def _key(name: str) -> str:
    return name.strip().lower().replace("_", "").replace("-", "").replace(" ", "")


_BY_KEY = {_key(g): g for g in GAMES}


def resolve_game(name: str) -> str:
    """The ALE spelling of one of the 56 games: "pong", "montezuma_revenge", "MontezumaRevenge" -> "Pong", ...

    Case, underscores, hyphens and spaces are ignored. Unknown names raise LsrlError with the closest
    matches.
    """
    if not isinstance(name, str):
        raise LsrlError(f"an Atari game name must be a string, got {name!r}; lsrl_lab.envs.atari.GAMES lists all 56")
    key = _key(name)
    if key in _BY_KEY:
        return _BY_KEY[key]
    if key == "surround":
        raise LsrlError("surround is not one of the paper's 56 Atari games (atari-py did not support it); "
                        "lsrl_lab.envs.atari.GAMES lists all 56")
    close = [_BY_KEY[k] for k in difflib.get_close_matches(key, _BY_KEY, n=3, cutoff=0.5)]
    hint = f"did you mean {', '.join(close)}? " if close else ""
    raise LsrlError(f"unknown Atari game {name!r}; {hint}lsrl_lab.envs.atari.GAMES lists all 56")


class LifeLossAndFireReset(gymnasium.Wrapper):
    """Life loss as the end of a training episode (baselines EpisodicLifeEnv) and FIRE after reset (FireResetEnv).

    Wraps an AtariPreprocessing env; see the module docstring for the semantics of
    ``info["game_over"]`` and of ``reset()`` after a life loss. ``evaluation=True`` keeps only FIRE.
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

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        lives = info["lives"]
        game_over = terminated or truncated
        # lives > 0: Qbert shows 0 lives for a few frames before its game over (baselines' check)
        self.life_lost = not game_over and not self.evaluation and 0 < lives < self.lives
        self.lives = lives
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
        obs_type="grayscale",  # AtariPreprocessing reads the ALE screen itself; this only makes the skipped frames cheap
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
