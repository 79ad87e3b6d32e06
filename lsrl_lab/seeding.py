"""Evaluation seeds (protocol §5): every evaluation episode of every run gets a seed of its own.

The run layer's limits (`config.RunSettings`) and the loop (`loop.evaluate`'s seeds) both read them here.
"""

MAX_EVAL_EPISODES = 2**12  # episodes per evaluation that get seeds of their own
MAX_STEPS = 2**28          # env steps per run that get evaluation seeds of their own


def eval_seed(seed: int, step: int, episode: int) -> int:
    """The seed of evaluation episode `episode` at env step `step` of training seed `seed`.

    Distinct for every (seed, step, episode) with step < 2**28 and episode < 2**12, so evaluations never
    share an episode across training seeds, steps or budgets (protocol §5).
    """
    return ((seed + 1) * MAX_STEPS + step) * MAX_EVAL_EPISODES + episode
