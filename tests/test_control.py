"""The positive control's read-outs (experiments/control) on hand-made inputs, and a tiny grid run."""

from __future__ import annotations

import numpy as np
import pytest

from envs.mountain_car import PathologicalMountainCar
from experiments.control.summary import cell_rows, seed_rows
from experiments.control.train import check_bounds, train_grid
from experiments.common.stats import wilson_ci95


def test_seed_and_cell_rows_from_hand_made_metrics():
    # [sigma=1, delta=1, seed=2, update=5]: seed 0 reaches the global goal at episodes 2 and 5,
    # seed 1 never does but reaches the local goal at episode 4.
    glob = np.zeros((1, 1, 2, 5))
    glob[0, 0, 0, [1, 4]] = 1
    loc = np.zeros((1, 1, 2, 5))
    loc[0, 0, 1, 3] = 1
    ret = np.arange(10.0).reshape(1, 1, 2, 5)
    rows = seed_rows("htron", {"reached_global": glob, "reached_local": loc, "return": ret}, [0.25], [20.0], [0, 1],
                     paper_budget=3, last=2)
    assert [r["ever_global"] for r in rows] == [1, 0]
    assert [r["first_global_episode"] for r in rows] == [2, ""]
    assert [r["ever_global_by_paper_budget"] for r in rows] == [1, 0]
    assert [r["last_global_episodes"] for r in rows] == [1, 0]  # episodes 4-5 of seed 0: one success
    assert [r["last_local_episodes"] for r in rows] == [0, 1]  # seed 1: episode 4 of 5 is in the last 2
    assert [r["last_mean_return"] for r in rows] == [3.5, 8.5]
    (cell,) = cell_rows(rows, last=2)
    assert cell["seeds"] == 2 and cell["ever_global"] == 0.5 and cell["ever_local"] == 0.5
    assert cell["last_global_rate"] == 0.25  # 1 success in 2 seeds x 2 episodes
    lo, hi = wilson_ci95(1, 4)
    assert (cell["last_global_rate_lo"], cell["last_global_rate_hi"]) == (round(lo, 4), round(hi, 4))
    assert cell["last_mean_return"] == 6.0


def test_deltas_beyond_the_env_bound_are_refused():
    check_bounds(PathologicalMountainCar(action_bound=20.0), [1.0, 20.0])
    with pytest.raises(ValueError, match="exceeds the env's own action bound"):
        check_bounds(PathologicalMountainCar(action_bound=20.0), [1.0, 50.0])


def test_a_tiny_grid_trains_and_is_deterministic():
    """Deterministic however the grid is split, and its axes are what they say: the (seed 0,
    delta 20) cell gives exactly the numbers of that cell trained alone, and the delta 1 and
    delta 20 cells differ (sigma 0.25 Cauchy samples leave the delta-1 box on ~16 % of steps)."""
    env = PathologicalMountainCar(episode_length=5)
    run = lambda seeds, deltas: train_grid(env, "htron", seeds, [0.25], deltas, num_updates=4,  # noqa: E731
                                           chunk_updates=2)
    first, alone = run([0, 1], [1.0, 20.0]), run([0], [20.0])
    assert first["reached_global"].shape == (1, 2, 2, 4)
    for key in first:
        np.testing.assert_array_equal(first[key][:, 1:, :1], alone[key], err_msg=key)
    assert np.isfinite(first["return"]).all()
    assert not np.array_equal(first["return"][:, 0], first["return"][:, 1])  # delta matters
