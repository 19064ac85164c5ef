"""The fast suite's one MJX program: the goal env on the default engine (what `envs.make` gives),
its reset and its CONTRACT_STEPS-step scan compiled once (conftest.compiled_env) and used twice:
for the contract every registered env meets (tests/test_env_api.py runs it on the others) and
for the engines' agreement over the goal scene's hills (tests/test_physics.py: the other scenes
and the calibrated layouts, slow)."""

from __future__ import annotations

import jax
import numpy as np

from env_helpers import CONTRACT_STEPS, SEQUENCE, check_env_contract
from experiments.bench import physics_checks as pc


def test_mjx_goal_env_meets_the_contract(compiled_env):
    check_env_contract(compiled_env("htron_goal", episode_length=CONTRACT_STEPS), "htron_goal", "mjx", CONTRACT_STEPS)


def test_mjx_and_c_agree_on_the_goal_scene_hills(compiled_env):
    """`make bench-physics` point 1 (fast subset): spin, drive, arc, stop from the default start, over the
    goal scene's hills, end within 0.15 m and 5 % of yaw change in the two engines."""
    paths = {}
    for backend in ("mjx", "c"):
        ce = compiled_env("htron_goal", episode_length=CONTRACT_STEPS, **({} if backend == "mjx" else {"backend": "c"}))
        assert ce.env.config.backend == backend
        actions = pc.command_actions(ce.env, SEQUENCE)
        paths[backend] = np.asarray(ce.qpos_path(jax.random.PRNGKey(0), actions, CONTRACT_STEPS))[None]
    assert paths["mjx"].shape == paths["c"].shape == (1, 66, 7)
    gap, yaw_gap = pc.end_point_gap(paths["mjx"], paths["c"]), pc.yaw_change_gap_pct(paths["mjx"], paths["c"])
    assert np.all(gap <= 0.15) and np.all(yaw_gap <= 5.0), (gap, yaw_gap)
    assert pc.path_length(paths["c"])[0] > 3.0  # it did drive
