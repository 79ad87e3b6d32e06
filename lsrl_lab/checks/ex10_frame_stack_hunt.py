"""Exercise 10's checks (`exercises/ex10_frame_stack_hunt.py`, solved in `solutions/`), the frame-stack hunt
(App. B: 4 stacked frames or states per observation): the measurement (the leak detector) and the fix (the frame
stacks), each with its catalogue of known mistakes, the fix with its HUNT_HINTS."""

from __future__ import annotations

import numpy as np

from .engine import HUNT_HINTS, _catalogued, _name, compare, register_mistakes

# --- section 1, the measurement: which stacks leak another episode's frames -------------------------------

def _reference_leaks(stacked_ids):
    ids = np.asarray(stacked_ids)
    return ((ids != 0) & (ids != ids[:, -1:])).any(axis=1)


@_catalogued
def check_leak_detector(leaky_rows, cases: int = 50, seed=None) -> None:
    """`leaky_rows(stacked_ids)` -> (T,) bool: rows of a (T, k) array of episode ids (0 = padding) that hold a frame
    of another episode than their newest one."""
    def draw(rng):
        return {"stacked_ids": _leak_ids(rng)}

    edge = [{"stacked_ids": np.array([[0, 0, 0, 1], [0, 0, 1, 1], [1, 1, 1, 2], [1, 1, 2, 2], [0, 2, 2, 2]])}]
    compare(lambda stacked_ids: leaky_rows(stacked_ids), _reference_leaks, draw, edge_cases=edge, draws=cases,
            name="leaky_rows", label=f"leak detector ({_name(leaky_rows)})", seed=seed, rel_tol=0, abs_tol=0)


def _leak_ids(rng: np.random.Generator) -> np.ndarray:
    """Episode ids (from 1) stacked by a stacker that may leak, zeros where it padded."""
    steps, k = int(rng.integers(2, 30)), int(rng.choice([2, 3, 4]))
    starts = np.concatenate([[True], rng.random(steps - 1) < 0.25])
    ids = np.cumsum(starts).astype(np.float32)[:, None]
    cut = str(rng.choice(["never", "start", "late", "first only"]))
    return _stacks_with(cut=cut)(ids, starts, k)[:, :, 0]


register_mistakes(check_leak_detector, "leaky_rows", {
    "zeros are padding, not another episode: a row that starts with zeros and then holds only its own episode "
    "does not leak": lambda ids: (np.asarray(ids) != np.asarray(ids)[:, -1:]).any(axis=1),
    "a leak can hide in the middle of a row (after the padding): compare every frame with the newest, not only "
    "the oldest one": lambda ids: (np.asarray(ids)[:, 0] != 0) & (np.asarray(ids)[:, 0] != np.asarray(ids)[:, -1]),
    "a row leaks when it holds another episode than its newest frame's; comparing with the row before is "
    "something else": lambda ids: np.concatenate([[False], (np.asarray(ids)[1:, -1] != np.asarray(ids)[:-1, -1])]),
})


# --- section 3, the fix: stacks cut at each episode's first frame -----------------------------------------

def _stack_cases(rng: np.random.Generator):
    steps, dim, k = int(rng.integers(1, 40)), int(rng.integers(1, 4)), int(rng.choice([2, 3, 4]))
    starts = rng.random(steps) < 0.2
    starts[0] = True
    return {"frames": rng.integers(1, 9, (steps, dim)).astype(np.float32), "episode_starts": starts, "k": k}


def _reference_stacks(frames, episode_starts, k):
    from ..replay import FrameStack
    stacker = FrameStack(k, np.asarray(frames).shape[1:], np.float32)
    return np.stack([stacker.reset(f) if start else stacker.push(f) for f, start in zip(frames, episode_starts)])


@_catalogued
def check_frame_stacks(stack_frames, cases: int = 50, seed=None) -> None:
    """`stack_frames(frames, episode_starts, k)` -> (T, k, ...): the k newest frames up to each step, newest last,
    zeros before the episode's first frame, as the agent's `replay.FrameStack` builds them while it plays."""
    f = np.arange(1, 8, dtype=np.float32)[:, None]
    edge = [{"frames": f, "episode_starts": np.array([1, 0, 0, 1, 0, 0, 0], bool), "k": 4},
            {"frames": f[:3], "episode_starts": np.array([1, 1, 1], bool), "k": 2}]
    compare(stack_frames, _reference_stacks, _stack_cases, edge_cases=edge, draws=cases, name="stack_frames",
            label=f"frame stacks ({_name(stack_frames)})", seed=seed, rel_tol=0, abs_tol=0)


def _stacks_with(*, cut="start", pad="zeros", newest_last=True):
    def wrong(frames, episode_starts, k):
        frames, starts = np.asarray(frames), np.asarray(episode_starts, bool).copy()
        flagged = starts.copy()
        if cut in ("late", "patched"):
            starts = np.concatenate([[True], starts[:-1]])
        elif cut == "early":
            starts = np.concatenate([starts[1:], [False]])
            starts[0] = True
        elif cut == "first only":
            starts = np.zeros_like(starts)
            starts[0] = True
        elif cut == "never":
            starts = np.zeros_like(starts)
        out, begin = [], 0
        for t in range(len(frames)):
            begin = t if starts[t] else begin
            rows = []
            for j in range(t - k + 1, t + 1):
                if cut == "never":  # plain indexing: a negative index wraps round to the end of the buffer
                    rows.append(frames[j % len(frames)])
                elif j >= begin and j >= 0:
                    rows.append(frames[j])
                else:
                    rows.append(frames[begin] if pad == "first" else np.zeros_like(frames[0]))
            if cut == "patched" and flagged[t]:  # the cut left late, only the flagged step's own stack zeroed
                rows = [np.zeros_like(frames[0])] * (k - 1) + [frames[t]]
            out.append(np.stack(rows if newest_last else rows[::-1]))
        return np.stack(out)
    return wrong


register_mistakes(check_frame_stacks, "stack_frames", {
    "not fixed: a stack must not reach back past its episode's first frame (nor, at the start of the buffer, "
    "wrap round to its end)": _stacks_with(cut="never"),
    "partial fix: every episode start cuts the stack, not only the first one at t = 0": _stacks_with(cut="first only"),
    "partial fix: the stack at a start flag is right, but the cut itself is still one step late, so the "
    "episode's second step loses its first frame; move the cut (begin = t) to the flagged step":
        _stacks_with(cut="patched"),
    "cut one step late: at an episode's first step the stack still holds the previous episode's last frame; the "
    "start flag marks the new episode's first frame": _stacks_with(cut="late"),
    "cut one step early: the frame just before a start flag is still the previous episode's, and its stack is "
    "whole": _stacks_with(cut="early"),
    "before an episode's first frame there is nothing: pad with zeros (as FrameStack does), not with copies of "
    "the first frame": _stacks_with(pad="first"),
    "the newest frame goes last: stack[t][-1] is frames[t]": _stacks_with(newest_last=False),
})

HUNT_HINTS["check_frame_stacks"] = [
    "print your stacks of an episode's first 4 steps next to what FrameStack gives: which entries differ?",
    "which step does episode_starts[t] mark: the first step of a new episode, or the last of the old one?",
    "move the episode's start to t when episode_starts[t] is set, before row t is filled",
]
