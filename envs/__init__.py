"""HTRON navigation envs: a Husky-class skid-steer robot on MJX heightfield terrain.

    import envs
    env = envs.make("htron_obstacles", backend="c", n_beams=360)
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    state = jax.jit(env.step)(state, jnp.array([1.0, 0.0]))

The names are also registered with Brax: `brax.envs.get_environment("htron_goal")`.
This package never imports `htron_jax` (the algorithms): use it from any JAX project,
including with Brax's own trainers (`brax.training.agents.ppo.train(environment=env, ...)`):
importing it applies the one compatibility fix in `envs.brax_compat`.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import io
import sys

# What mujoco-mjx print()s at import when its optional warp GPU backend is not installed.
WARP_MISSING = ("Failed to import warp: No module named 'warp'",
                "Failed to import mujoco_warp: No module named 'warp'")


def import_without_warp_notice(name: str = "mujoco.mjx"):
    """Import `name` with stdout captured, then print every captured line except WARP_MISSING's.

    mujoco.mjx (which brax imports) print()s those two lines whenever `warp` is absent, so every
    command started with them though nothing here uses warp. Only a missing warp is silenced:
    any other line, e.g. a broken warp install's error, is printed as it was."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured):
            return importlib.import_module(name)
    finally:
        sys.stdout.write("".join(line for line in captured.getvalue().splitlines(keepends=True)
                                 if line.rstrip("\n") not in WARP_MISSING))


import_without_warp_notice()

from brax import envs as brax_envs

from envs import brax_compat  # noqa: F401  (restores jax.device_put_replicated for brax 0.14.2)

from envs.config import SCENARIOS, NavConfig
from envs.mountain_car import PathologicalMountainCar
from envs.nav_env import HtronNavEnv
from envs.presets import PRESETS, preset_overrides

ENV_NAMES = {f"htron_{s}": s for s in SCENARIOS}
OTHER_ENVS = {"pathological_mountain_car": PathologicalMountainCar}  # the positive control (make reproduce-control)


def make(name: str, preset: str = "literal", **overrides):
    """Build an env by name (`htron_goal`, `htron_obstacles`, `htron_terrain`, or the bare
    scenario name) from a preset (`envs.presets`: "literal" or the study's "calibrated") with
    `NavConfig` overrides on top; unknown names/presets/options raise a clear error.
    `pathological_mountain_car` takes its constructor's options and no preset."""
    if name in OTHER_ENVS:
        if preset != "literal":
            raise ValueError(f"env {name!r} has no presets, got preset={preset!r}")
        return OTHER_ENVS[name](**overrides)
    scenario = ENV_NAMES.get(name, name if name in SCENARIOS else None)
    if scenario is None:
        raise ValueError(f"unknown env {name!r}; available: {sorted(ENV_NAMES) + sorted(OTHER_ENVS)}")
    if "scenario" in overrides:
        raise TypeError("pass the scenario through the env name, not as an override")
    return HtronNavEnv(scenario=scenario, preset=preset, **overrides)


for _name, _scenario in ENV_NAMES.items():
    brax_envs.register_environment(_name, functools.partial(HtronNavEnv, _scenario))
for _name, _cls in OTHER_ENVS.items():
    brax_envs.register_environment(_name, _cls)

__all__ = ["make", "HtronNavEnv", "PathologicalMountainCar", "OTHER_ENVS", "NavConfig", "ENV_NAMES", "SCENARIOS", "PRESETS", "preset_overrides"]
