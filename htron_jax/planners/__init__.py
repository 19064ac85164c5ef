"""The paper's classical baselines (Table 1) as pure JAX policies over the HTRON envs.

    import jax, envs
    from htron_jax.planners import make_planner, evaluate_planner
    env = envs.make("htron_obstacles", backend="c")
    act = make_planner("dwa", env)              # act(state) -> action in [-1, 1]^2
    metrics = jax.jit(lambda r: evaluate_planner(env, act, r, 16, 300))(jax.random.PRNGKey(0))

`act` works on one unbatched env state and is jittable and vmappable. A planner reads only what
the real robot senses (pose, body velocities, goal, lidar scan, local elevation grid), never
`state.info["obstacles"]` or the global terrain. Metrics follow the learned methods' convention
(`htron_jax.rollout.episode_metrics`).
"""

from __future__ import annotations

from htron_jax.planners.dwa import DWAConfig, make_dwa
from htron_jax.planners.ego_graph import EgoGraphConfig, make_ego_graph
from htron_jax.planners.evaluate import evaluate_planner, run_episodes

PLANNERS = {"dwa": (make_dwa, DWAConfig), "ego_graph": (make_ego_graph, EgoGraphConfig)}


def make_planner(name: str, env, **overrides):
    """`act(state) -> action` for planner `name` ('dwa' or 'ego_graph') on `env`; keyword
    overrides replace fields of its config (`DWAConfig` / `EgoGraphConfig`)."""
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; available: {sorted(PLANNERS)}")
    make, config_cls = PLANNERS[name]
    return make(env, config_cls(**overrides))


__all__ = ["make_planner", "evaluate_planner", "run_episodes", "PLANNERS", "DWAConfig", "EgoGraphConfig",
           "make_dwa", "make_ego_graph"]
