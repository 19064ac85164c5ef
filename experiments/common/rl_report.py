"""RL's reporting standard beside the Welch/Holm read-outs (amendment 14 (f)), computed with the
`rliable` library (Agarwal et al., NeurIPS 2021): the interquartile mean (IQM) of normalised
scores with stratified-bootstrap intervals, the probability that one method improves on another,
and performance profiles. Our code only normalises and arranges the scores."""

from __future__ import annotations

import contextlib

import numpy as np
from rliable import library as rly
from rliable import metrics

REPS = 10_000  # bootstrap resamples, declared in the amendment
SEED = 0


@contextlib.contextmanager
def numpy_seeded(seed: int):
    """numpy's global RNG seeded for the block and restored after: rliable 1.2.0's
    StratifiedBootstrap draws its resamples with `np.random.choice` (update_indices), not from the
    `random_state` it is given, so without this the same scores give other intervals on every call
    (measured; tests/test_equivalence.py)."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def normalised(returns, random_return: float, planner_return: float, cell: str = ""):
    """(R - R_random) / (R_planner - R_random): 0 is a random policy, 1 the best planner. A cell whose
    planner does no better than random has no scale: an error naming it (the amendment leaves it out)."""
    scale = float(planner_return) - float(random_return)
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"cell {cell!r}: the best planner's return {planner_return!r} is not above the random "
                         f"policy's {random_return!r}: no normalised scale")
    return (np.asarray(returns, float) - float(random_return)) / scale


def iqm(scores: dict, reps: int = REPS, seed: int = SEED) -> dict:
    """{method: (IQM, low, high)} of `scores` {method: [runs, cells]}: rliable's stratified bootstrap
    (runs resampled within each cell), 95 % percentile intervals."""
    with numpy_seeded(seed):
        point, interval = rly.get_interval_estimates(scores, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps,
                                                     random_state=np.random.RandomState(seed))
    return {m: (float(point[m][0]), float(interval[m][0, 0]), float(interval[m][1, 0])) for m in scores}


def probability_of_improvement(scores: dict, method: str, others, reps: int = REPS, seed: int = SEED) -> dict:
    """{other: (P(method > other), low, high)}: rliable's probability of improvement over the cells,
    with its stratified-bootstrap 95 % interval."""
    pairs = {other: (scores[method], scores[other]) for other in others}
    with numpy_seeded(seed):
        point, interval = rly.get_interval_estimates(pairs, metrics.probability_of_improvement, reps=reps,
                                                     random_state=np.random.RandomState(seed))
    return {o: (float(np.ravel(point[o])[0]), float(np.ravel(interval[o])[0]), float(np.ravel(interval[o])[-1]))
            for o in others}


def performance_profiles(scores: dict, taus, seed: int = SEED):
    """({method: fraction of runs with score > tau}, {method: its 95 % interval}) over `taus`."""
    with numpy_seeded(seed):
        return rly.create_performance_profile(scores, np.asarray(taus, float))
