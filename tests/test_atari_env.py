"""Tests of the Atari envs (lsrl_lab/envs/atari.py; paper Sec. 5.1, App. B; protocol §4).

Observables used: the ALE's own counters (episode frame number, lives, settings read back) and the
screens it renders; Breakout serves its ball only after FIRE, so under NOOPs a life is lost only if
the reset pressed FIRE.
"""

import importlib.util
import subprocess
import sys

import gymnasium
import numpy as np
import pytest

from lsrl_lab import metrics
from lsrl_lab.envs.atari import GAMES, make_atari, resolve_game
from lsrl_lab.errors import LsrlError

HAVE_ATARI = all(importlib.util.find_spec(m) is not None for m in ("ale_py", "cv2"))
needs_atari = pytest.mark.skipif(not HAVE_ATARI, reason='needs the atari extra: pip install "lsrl_lab[atari]"')

NOOP, FIRE = 0, 1


def _norm(name):
    return name.lower().replace("_", "")


# -------------------------------------------------------------------------------------------------
# names
# -------------------------------------------------------------------------------------------------


def test_games_match_the_benchmark_table_one_to_one():
    assert len(GAMES) == len(set(GAMES)) == 56
    table = metrics.atari_games()
    assert len(table) == 56 and "surround" not in table
    assert sorted(_norm(g) for g in GAMES) == sorted(_norm(g) for g in table)
    assert sorted(resolve_game(g) for g in table) == sorted(GAMES)


@needs_atari
def test_games_are_spelled_as_ale_env_ids():
    import ale_py
    from ale_py.registration import rom_id_to_name

    gymnasium.register_envs(ale_py)
    assert all(f"ALE/{g}-v5" in gymnasium.registry for g in GAMES)
    assert sorted(rom_id_to_name(g) for g in metrics.atari_games()) == sorted(GAMES)


@pytest.mark.parametrize("given, expected", [
    ("Pong", "Pong"), ("pong", "Pong"), ("PONG", "Pong"),
    ("montezuma_revenge", "MontezumaRevenge"), ("MontezumaRevenge", "MontezumaRevenge"),
    ("kung_fu_master", "KungFuMaster"), ("up_n_down", "UpNDown"), ("UpNDown", "UpNDown"),
    ("jamesbond", "Jamesbond"), ("ms_pacman", "MsPacman"), ("Hero", "Hero"), (" qbert ", "Qbert"),
])
def test_resolve_game_spellings(given, expected):
    assert resolve_game(given) == expected


@pytest.mark.parametrize("given, close", [("Pongg", "Pong"), ("montezuma", "MontezumaRevenge"),
                                          ("space_invader", "SpaceInvaders")])
def test_unknown_game_names_close_matches(given, close):
    with pytest.raises(LsrlError) as err:
        resolve_game(given)
    assert close in str(err.value) and "lsrl_lab.envs.atari.GAMES" in str(err.value)


@pytest.mark.parametrize("given", ["surround", "not_a_game", 3])
def test_games_outside_the_benchmark_are_refused(given):
    with pytest.raises(LsrlError, match="lsrl_lab.envs.atari.GAMES"):
        resolve_game(given)


@pytest.mark.parametrize("module", ["ale_py", "cv2"])
def test_missing_extra_names_the_install_command(monkeypatch, module):
    monkeypatch.setitem(sys.modules, module, None)  # makes `import <module>` raise ImportError
    with pytest.raises(LsrlError, match=r'pip install "lsrl_lab\[atari\]"') as err:
        make_atari("Pong")
    assert "headless" in str(err.value)


def test_importing_lsrl_lab_needs_neither_ale_py_nor_cv2():
    code = ("import sys; sys.modules['ale_py'] = sys.modules['cv2'] = None; "
            "import lsrl_lab, lsrl_lab.envs, lsrl_lab.envs.atari; print(len(lsrl_lab.envs.atari.GAMES))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == "56", done.stderr


def test_unknown_game_is_reported_before_the_missing_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ale_py", None)
    with pytest.raises(LsrlError, match="Pong"):
        make_atari("Pongg")


# -------------------------------------------------------------------------------------------------
# every game builds and steps
# -------------------------------------------------------------------------------------------------


@needs_atari
@pytest.mark.parametrize("game", GAMES)
def test_every_game_builds_and_steps(game):
    env = make_atari(game)
    assert env.observation_space == gymnasium.spaces.Box(0, 255, (84, 84), np.uint8)
    assert env.action_space == gymnasium.spaces.Discrete(len(env.unwrapped.ale.getMinimalActionSet()))
    assert env.fire == ("FIRE" in env.unwrapped.get_action_meanings())
    if env.fire:
        assert env.unwrapped.get_action_meanings()[FIRE] == "FIRE"  # the FIRE reset presses action 1
    obs, info = env.reset(seed=0)
    assert obs.shape == (84, 84) and obs.dtype == np.uint8 and info["new_game"]
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        assert obs.shape == (84, 84) and obs.dtype == np.uint8
        assert isinstance(info["game_over"], bool)


# -------------------------------------------------------------------------------------------------
# ALE settings
# -------------------------------------------------------------------------------------------------


@needs_atari
def test_ale_settings_are_the_papers():
    env = make_atari("Pong")
    ale = env.unwrapped.ale
    assert ale.getFloat("repeat_action_probability") == 0.0  # v5's default would be 0.25
    assert ale.getInt("max_num_frames_per_episode") == 108_000
    env.reset(seed=0)
    for _ in range(10):
        before = ale.getEpisodeFrameNumber()
        env.step(NOOP)
        assert ale.getEpisodeFrameNumber() - before == 4  # action repeat 4


@needs_atari
def test_no_gymnasium_wrappers_that_limit_or_check():
    env = make_atari("Pong")
    chain = []
    while isinstance(env, gymnasium.Wrapper):
        chain.append(type(env).__name__)
        env = env.env
    assert chain == ["LifeLossAndFireReset", "AtariPreprocessing"]  # no TimeLimit, OrderEnforcing, checker
    assert type(env).__name__ == "AtariEnv"


@needs_atari
def test_games_are_truncated_at_108k_frames():
    env = make_atari("Breakout", evaluation=True)
    env.reset(seed=0)
    ale = env.unwrapped.ale
    while ale.getEpisodeFrameNumber() < 108_000 - 40:  # NOOPs: the first ball is lost, then Breakout waits
        ale.act(NOOP)
    for _ in range(11):
        _, _, terminated, truncated, info = env.step(NOOP)
        if terminated or truncated:
            break
    assert truncated and not terminated and info["game_over"]
    assert ale.getEpisodeFrameNumber() == 108_000 and 0 < info["lives"] < 5
    _, info = env.reset()
    assert info["new_game"] and info["lives"] == 5 and info["episode_frame_number"] <= 30 + 8


@needs_atari
def test_rewards_are_not_clipped():
    env = make_atari("SpaceInvaders", evaluation=True)
    env.reset(seed=0)
    rewards = [env.step(FIRE)[1] for _ in range(150)]
    assert max(rewards) > 1  # an invader is worth 5 to 30 points


# -------------------------------------------------------------------------------------------------
# life loss and FIRE
# -------------------------------------------------------------------------------------------------


def _noop_until_done(env, limit=300):
    for _ in range(limit):
        _, _, terminated, truncated, info = env.step(NOOP)
        if terminated or truncated:
            return terminated, truncated, info
    raise AssertionError(f"no episode end in {limit} NOOP steps")


@needs_atari
def test_training_life_loss_is_terminal_and_reset_continues_the_game():
    env = make_atari("Breakout")
    _, info = env.reset(seed=0)
    ale = env.unwrapped.ale
    assert info["lives"] == 5
    for lives in (4, 3, 2, 1):
        terminated, truncated, info = _noop_until_done(env)
        assert terminated and not truncated and not info["game_over"] and info["lives"] == lives
        frame_at_loss = ale.getEpisodeFrameNumber()
        _, info = env.reset()
        # same game: lives kept, frame counter runs on by the no-op step and the two FIRE steps
        assert not info["new_game"] and info["lives"] == lives == ale.lives()
        assert ale.getEpisodeFrameNumber() == frame_at_loss + 3 * 4
    terminated, truncated, info = _noop_until_done(env)
    assert terminated and info["game_over"] and info["lives"] == 0
    _, info = env.reset()
    assert info["new_game"] and info["lives"] == 5 and ale.getEpisodeFrameNumber() <= 30 + 8


@needs_atari
def test_seeded_reset_after_a_life_loss_starts_a_new_game():
    env = make_atari("Breakout")
    env.reset(seed=0)
    terminated, _, info = _noop_until_done(env)
    assert terminated and not info["game_over"]
    _, info = env.reset(seed=1)
    assert info["new_game"] and info["lives"] == 5


@needs_atari
def test_evaluation_plays_through_life_losses():
    env = make_atari("Breakout", evaluation=True)
    _, info = env.reset(seed=0)
    lives, losses = info["lives"], 0
    for _ in range(2000):  # FIRE serves each ball; the paddle stays put and misses it
        _, _, terminated, truncated, info = env.step(FIRE)
        if terminated or truncated:
            break
        losses += info["lives"] < lives
        lives = info["lives"]
    assert terminated and info["game_over"] and info["lives"] == 0
    assert losses == 4  # four lives lost mid-game without an episode end


@needs_atari
def test_reset_presses_fire_in_breakout():
    env = make_atari("Breakout")
    assert env.fire
    _, info = env.reset(seed=0)
    assert 1 + 8 <= info["episode_frame_number"] <= 30 + 8  # 1..30 no-op frames + FIRE and action 2
    terminated, _, info = _noop_until_done(env, limit=100)  # the ball was served: NOOPs lose it
    assert terminated and not info["game_over"]
    env.reset()
    terminated, _, info = _noop_until_done(env, limit=100)  # served again after the life loss
    assert terminated and info["lives"] == 3
    # control: the same game without the FIRE reset never serves the ball
    inner = env.env  # AtariPreprocessing
    inner.reset(seed=0)
    for _ in range(300):
        _, _, terminated, truncated, info = inner.step(NOOP)
        assert not (terminated or truncated) and info["lives"] == 5


@needs_atari
def test_no_fire_where_the_game_has_none():
    env = make_atari("Freeway")
    assert not env.fire
    _, info = env.reset(seed=0)
    assert 1 <= info["episode_frame_number"] <= 30  # the no-op frames only


# -------------------------------------------------------------------------------------------------
# seeding
# -------------------------------------------------------------------------------------------------


def _frames(env, seed, steps=150):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    frames, resets = [obs], 0
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
        frames.append(obs)
        if terminated or truncated:
            obs, _ = env.reset()  # unseeded: continues the seeded RNG
            frames.append(obs)
            resets += 1
    return np.stack(frames), resets


@needs_atari
def test_same_seed_same_frames():
    a, resets = _frames(make_atari("Breakout"), seed=7)
    b, _ = _frames(make_atari("Breakout"), seed=7)
    assert resets >= 1 and np.array_equal(a, b)
    env = make_atari("Breakout")
    first = env.reset(seed=7)[0]
    for _ in range(20):
        env.step(FIRE)
    assert np.array_equal(env.reset(seed=7)[0], first)  # reseeding the same env starts over


@needs_atari
def test_different_seeds_different_noop_starts():
    env = make_atari("Freeway")
    noops = [env.reset(seed=s)[1]["episode_frame_number"] for s in range(8)]
    assert all(1 <= n <= 30 for n in noops) and len(set(noops)) >= 3
    assert noops == [env.reset(seed=s)[1]["episode_frame_number"] for s in range(8)]


# -------------------------------------------------------------------------------------------------
# max over the last two frames
# -------------------------------------------------------------------------------------------------


@needs_atari
def test_frame_is_max_of_last_two_grey_screens():
    import cv2

    env = make_atari("Pong")
    env.reset(seed=0)
    ale = env.unwrapped.ale
    action_set = env.unwrapped._action_set
    rng = np.random.default_rng(0)

    def resize(screen):
        return cv2.resize(screen, (84, 84), interpolation=cv2.INTER_AREA)

    not_last, not_all_four = 0, 0
    for _ in range(40):
        action = int(rng.integers(env.action_space.n))
        before = ale.cloneState()
        obs = env.step(action)[0]
        after = ale.cloneState()
        ale.restoreState(before)  # replay the same 4 frames by hand
        screens = []
        for _ in range(4):
            ale.act(action_set[action])
            screens.append(ale.getScreenGrayscale())
        ale.restoreState(after)
        assert np.array_equal(obs, resize(np.maximum(screens[2], screens[3])))
        not_last += not np.array_equal(obs, resize(screens[3]))
        not_all_four += not np.array_equal(obs, resize(np.max(screens, axis=0)))
    assert not_last > 0 and not_all_four > 0  # the pooling is real, and over two frames only


def test_evaluation_presses_fire_after_a_lost_life():
    """A policy that never presses FIRE still ends a Breakout game: the evaluation env serves after every
    lost life (without it the game freezes and runs ~27K agent steps to the frame cap)."""
    env = make_atari("Breakout", evaluation=True)
    env.reset(seed=0)
    steps, done, lives = 0, False, []
    while not done:
        _, _, terminated, truncated, info = env.step(0)     # NOOP forever
        done, steps = terminated or truncated, steps + 1
        lives.append(info["lives"])
    assert terminated and not truncated and lives[-1] == 0 and steps < 5_000
