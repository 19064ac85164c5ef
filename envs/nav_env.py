"""HTRON navigation env (paper section 3.2.1) with Brax's `Env`/`State` API.

Scenario 1 `goal`:      obs [d_goal, alpha_goal, v_prev, omega_prev],    r = r_heading + r_dist
Scenario 2 `obstacles`: obs + 360-degree scan D_obs (n_beams),            r += r_obs
Scenario 3 `terrain`:   obs + [roll, pitch],                              r += r_stable

Interpretation choices (the paper leaves them open), all configurable in `NavConfig`:
- Eq. (3) r_dist: two *peak-normalised* Gaussian bumps (height beta_g/2 at half the episode's
  initial goal distance d0, beta_g at the goal); their argument is d_goal / d0, so sigma_g is a
  fraction of d0 (0.05 * 20 m = 1 m). The paper's `N(d_goal/2, ...)` literally compares d_goal to
  itself; the halfway point is what its text describes.
- alpha_goal is signed (left/right) unless `signed_alpha=False` (paper: [0, pi]).
- Eq. (4) r_obs = -100 when min(D_obs) <= d_collision over the tree and wall returns, and the
  episode ends (a collision). Ground returns stay in the observed scan but never count: a robot
  tilted on a slope sees the ground, which is not an obstacle.
- Eq. (5) r_stable = stable_penalty (< 0) each step with |roll| >= pi/4 or |pitch| >= pi/4: the
  paper calls it a penalty but writes an indicator; we make the sign explicit.
- `done` means a terminal: a collision, a flip (body tilt >= flip_angle), leaving the map, and
  the goal with `end_at_goal=True`. The time limit is the wrapper's, as in Brax and MuJoCo
  Playground (Brax's EpisodeWrapper: `truncation = 1`; our rollout: `truncated`, after
  `episode_length` steps, the default horizon of both).
- Metrics are per-step values whose sum over an episode is the episode's number (Brax's
  wrappers sum metrics); `HtronNavEnv.metric_names` lists them. Per-episode counters in `info`
  restart on a terminal and where Brax's EpisodeWrapper starts an episode (`info['steps'] == 0`;
  needs `action_repeat=1`), so none leaks across an auto-reset, whatever its episode length.
- Brax's AutoResetWrapper restores each env's FIRST state, so with random layouts a Brax trainer
  sees only `num_envs` of them; `envs.brax_training.wrap_fresh_layouts` resets afresh instead.
- Actions: NaN -> 0, then clipped to [-1, 1] = [-action_bound, action_bound] (any Cauchy sample
  is safe; a trainer asking for a larger projection bound is an error); a physics step that
  would produce NaN/inf keeps the previous state and ends the episode (`metrics['physics_error']`).
  The paper gives the range of a = (v, omega), not how v maps to a speed: `linear_command`
  "symmetric" (literal: v = a[0] max_speed, reverse allowed) or "forward" (v in [0, max_speed]).
- The robot (`envs/robot.py`, `envs/drive.py`): (v, omega) are the set-points of body-level
  drive servos; a zero command holds the pose latched when it became zero; `reset` puts the
  robot down on the plane of the ground under its wheels (`layout.resting_pose`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import Env, State

from envs import drive, layout, lidar, robot, terrain
from envs.config import NavConfig
from envs.geometry import quat_to_mat, roll_pitch_yaw, strong_float32, wrap_angle
from envs.physics import make_physics
from envs.presets import preset_overrides
from envs.rewards import reward_terms

__all__ = ["HtronNavEnv", "reward_terms"]

HFIELD_Z_SCALE_RANDOM = 6.0  # metres of hfield range when terrain is drawn per episode
LEVEL_SLOPE_DEG = 20.0  # random starts and goals on a fixed terrain: no slope steeper than this ...
LEVEL_RADIUS_M = 1.0  # ... within this radius (the robot footprint, 0.6 m, with a margin)


class HtronNavEnv(Env):
    """A skid-steer robot on heightfield terrain. See the module docstring for the MDP."""

    # The largest |a_i| the env applies (it clips to it): trainers refuse a larger projection
    action_bound = 1.0  # bound (Algorithm 1's delta), which would do nothing (config.check_action_bound)

    def __init__(self, scenario: str = "goal", preset: str = "literal", **overrides):
        overrides = {**preset_overrides(preset, scenario), **overrides}  # explicit options win
        self.preset = preset
        known = {f.name for f in dataclasses.fields(NavConfig)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(f"unknown env option(s) {unknown}; valid options: {sorted(known)}")
        self.config = cfg = NavConfig(scenario=scenario, **overrides).validate()
        half = cfg.terrain_size_m / 2
        if cfg.elevation_map is not None:
            heights = terrain.load_elevation_map(cfg.elevation_map, cfg.terrain_size_m, cfg.elevation_max_m)
        else:
            heights = np.asarray(
                terrain.procedural_terrain(
                    jax.random.PRNGKey(cfg.terrain_seed), cfg.scenario, cfg.terrain_grid,
                    cfg.terrain_grid, half, cfg.start, cfg.goal, cfg.terrain_bumps,
                )
            )
        z_scale = HFIELD_Z_SCALE_RANDOM if cfg.randomize_terrain else max(float(heights.max()), 0.1)
        self.hfield = robot.HfieldSpec(heights.shape[0], heights.shape[1], half, half, z_scale)
        self.heights = jnp.asarray(heights, jnp.float32)
        # The lidar marches a 4x finer copy with nearest lookups: one gather per sample.
        self.lidar_heights = lidar.upsample_heights(self.heights, 4)
        self.mj_model = robot.build_model(self.hfield, heights)
        self.physics = make_physics(cfg.backend, self.mj_model)
        # Random layouts on a fixed terrain are drawn on level ground (per-episode terrain is
        # flattened around whatever start and goal were drawn instead).
        self._level_mask = None
        if cfg.randomize_start_goal and not cfg.randomize_terrain:
            self._level_mask = jnp.asarray(layout.level_ground_mask(heights, half, LEVEL_SLOPE_DEG, LEVEL_RADIUS_M))
        self._obs_size = 4 + (cfg.n_beams if cfg.scenario == "obstacles" else 0) + (
            2 if cfg.scenario == "terrain" else 0
        )

    # ---- Brax Env API -------------------------------------------------------------------
    @property
    def observation_size(self) -> int:
        return self._obs_size

    @property
    def action_size(self) -> int:
        return 2

    @property
    def backend(self) -> str:
        return self.physics.name

    @property
    def dt(self) -> float:
        return robot.TIMESTEP * robot.SUBSTEPS

    def reset(self, rng: jax.Array) -> State:
        cfg = self.config
        rng, k_layout, k_obst, k_terrain = jax.random.split(rng, 4)
        start, goal, yaw = layout.draw_layout(cfg, k_layout, self.hfield.half_x, self._level_mask)
        heights = self.heights
        if cfg.randomize_terrain:
            heights = terrain.procedural_terrain(
                k_terrain, cfg.scenario, self.hfield.nrow, self.hfield.ncol, self.hfield.half_x, start, goal,
                cfg.terrain_bumps,
            )
            heights = jnp.minimum(heights, self.hfield.z_scale)
        obstacles = layout.place_obstacles(cfg, k_obst, start, goal)
        pose = layout.resting_pose(heights, self.hfield.half_x, self.hfield.half_y, start, yaw)
        qpos = jnp.concatenate([pose, jnp.zeros(self.mj_model.nq - 7)]).astype(jnp.float32)
        pstate = self.physics.init(qpos, jnp.zeros(self.mj_model.nv, jnp.float32))
        d0 = jnp.linalg.norm(goal - start)
        info = {
            "rng": rng,
            "goal": goal,
            "d0": d0,
            "obstacles": obstacles,
            **self._fresh_episode_info(d0, self.rest_action()),
        }
        if cfg.randomize_terrain:
            info["heights"] = heights
        zero = jnp.zeros((), jnp.float32)
        metrics = {name: zero for name in self.metric_names()}
        obs, sense = self._observe(pstate, info)
        info["scan"] = sense["scan"]
        return State(strong_float32(pstate), obs, zero, zero, strong_float32(metrics), strong_float32(info))

    @staticmethod
    def _fresh_episode_info(d0, rest_action):
        """Per-episode counters and flags in `info`, as at a reset; `step` restores them when
        an episode starts or ends (Brax's AutoResetWrapper keeps the rest of `info`)."""
        zero = jnp.zeros(())
        return {
            "step": jnp.zeros((), jnp.int32),
            "prev_action": rest_action,  # nothing applied yet: the command that means standing still
            "prev_d_goal": d0,
            "elevation_sq": zero,  # running sum of dz^2 this episode
            "reached_goal": zero,
            "reached_halfway": zero,
            "counted_success": zero,  # success +1 paid this episode, not yet voided
            "failed": zero,  # a collision or a flip happened this episode
            **drive.fresh_hold(),
        }

    def step(self, state: State, action: jax.Array) -> State:
        cfg = self.config
        info = dict(state.info)
        fresh = self._fresh_episode_info(info["d0"], self.rest_action())
        ep = {k: state.info[k] for k in fresh}
        if "steps" in state.info:  # under Brax's EpisodeWrapper: 0 on the first step of an episode
            ep = jax.tree.map(lambda f, e: jnp.where(state.info["steps"] == 0, f, e), fresh, ep)
        # NaN -> 0 then clip: any (Cauchy) sample is a valid command.
        bound = self.action_bound
        action = jnp.clip(jnp.nan_to_num(action, nan=0.0, posinf=bound, neginf=-bound), -bound, bound)
        v, omega = self.action_to_velocity(action)
        ctrl, hold = drive.setpoints(v, omega, state.pipeline_state.qpos, ep["holding"], ep["hold_pose"])
        hfield_data = None
        if cfg.randomize_terrain:
            hfield_data = robot.normalised_heights_jnp(info["heights"], self.hfield.z_scale)
        new_p = self.physics.step(state.pipeline_state, ctrl, hfield_data)
        finite = jnp.all(jnp.isfinite(new_p.qpos)) & jnp.all(jnp.isfinite(new_p.qvel))
        pstate = jax.tree.map(lambda n, o: jnp.where(finite, n, o), new_p, state.pipeline_state)
        info["step"] = ep["step"] + 1
        info["prev_action"] = action  # the observation shows the command just applied
        obs, sense = self._observe(pstate, info)
        info["scan"] = sense["scan"]

        terms = reward_terms(cfg, sense["d_goal"], info["d0"], sense["alpha"], sense["min_obstacle"],
                             sense["roll"], sense["pitch"])
        reward = sum(terms.values())

        collided = (sense["min_obstacle"] <= cfg.d_collision) if cfg.scenario == "obstacles" else jnp.array(False)
        flipped = sense["tilt"] >= cfg.flip_angle
        half = self.hfield.half_x - 2.0
        off_map = (jnp.abs(pstate.qpos[0]) > half) | (jnp.abs(pstate.qpos[1]) > half)
        at_goal = sense["d_goal"] <= cfg.goal_radius
        first_reach = at_goal & (ep["reached_goal"] == 0)
        first_halfway = (sense["d_goal"] <= info["d0"] / 2) & (ep["reached_halfway"] == 0)
        failing = (collided | flipped) & (ep["failed"] == 0)
        success_gain = first_reach & (ep["failed"] == 0) & ~failing
        success_loss = failing & (ep["counted_success"] > 0)
        dz = pstate.qpos[2] - state.pipeline_state.qpos[2]
        elevation_sq = ep["elevation_sq"] + dz**2
        done = collided | flipped | off_map | ~finite  # terminals only: the time limit is the wrapper's
        if cfg.end_at_goal:
            done = done | at_goal

        # Per-step events and increments: summed over an episode (as Brax's wrappers and our
        # rollout do) each gives the episode's value; see `metric_names`.
        metrics = dict(state.metrics)  # keep keys that wrappers added (e.g. EvalWrapper's 'reward')
        metrics.update({f"reward/{k}": v for k, v in terms.items()})
        metrics.update(
            reached_goal=first_reach.astype(jnp.float32),
            reached_halfway=first_halfway.astype(jnp.float32),
            success=success_gain.astype(jnp.float32) - success_loss.astype(jnp.float32),
            steps_to_goal=jnp.where(first_reach, info["step"].astype(jnp.float32), 0.0),
            elevation_cost=jnp.sqrt(elevation_sq) - jnp.sqrt(ep["elevation_sq"]),
            collisions=collided.astype(jnp.float32),
            flips=flipped.astype(jnp.float32),
            physics_error=(~finite).astype(jnp.float32),
            goal_progress=ep["prev_d_goal"] - sense["d_goal"],
        )
        ep_next = {
            "step": info["step"],
            "prev_action": action,
            "prev_d_goal": sense["d_goal"],
            "elevation_sq": elevation_sq,
            "reached_goal": jnp.maximum(ep["reached_goal"], at_goal.astype(jnp.float32)),
            "reached_halfway": jnp.maximum(ep["reached_halfway"], first_halfway.astype(jnp.float32)),
            "counted_success": jnp.where(success_loss, 0.0, jnp.maximum(ep["counted_success"], success_gain * 1.0)),
            "failed": jnp.maximum(ep["failed"], (collided | flipped).astype(jnp.float32)),
            **hold,
        }
        info.update(jax.tree.map(lambda f, n: jnp.where(done, f, n), fresh, ep_next))
        return state.replace(pipeline_state=strong_float32(pstate), obs=obs, reward=strong_float32(reward),
                             done=done.astype(jnp.float32), metrics=strong_float32(metrics),
                             info=strong_float32(info))

    def metric_names(self):
        """Keys of `state.metrics`. Each is a per-step value whose SUM over an episode is the
        episode's number, so Brax's wrappers (which sum metrics) report the right thing:

        reward/<term>     the scenario's reward terms (Eqs. 3-5)
        reached_goal      1 on the step the robot first comes within goal_radius
        reached_halfway   1 on the step d_goal first drops to d0 / 2 (the halfway bump of Eq. 3)
        success           +1 on first reaching the goal with no collision or flip so far, -1 on a
                          later collision or flip that voids it: sums to 1 for a success, else 0
        steps_to_goal     the step count on the first-reach step: sums to the steps to the goal
                          (0 if never reached)
        elevation_cost    increments of sqrt(sum dz^2): sums to ||dz|| (paper section 5.2)
        collisions, flips, physics_error   1 on each step it happens
        goal_progress     decrease of d_goal this step: sums to d0 - final d_goal
        """
        return [f"reward/{k}" for k in self._reward_names()] + [
            "reached_goal", "reached_halfway", "success", "steps_to_goal", "elevation_cost",
            "collisions", "flips", "physics_error", "goal_progress",
        ]

    # ---- what a planner (or a curious user) may read -----------------------------------
    def pose(self, state: State):
        """(x, y, yaw) of the robot, plus roll and pitch."""
        roll, pitch, yaw = roll_pitch_yaw(state.pipeline_state.qpos[3:7])
        q = state.pipeline_state.qpos
        return {"x": q[0], "y": q[1], "z": q[2], "yaw": yaw, "roll": roll, "pitch": pitch}

    def body_velocity(self, state: State):
        """Forward speed (m/s) and yaw rate (rad/s) in the robot frame."""
        q, qd = state.pipeline_state.qpos, state.pipeline_state.qvel
        rot = quat_to_mat(q[3:7])
        return {"v": (rot.T @ qd[:3])[0], "omega": qd[5]}

    def terrain_heights(self, state: State):
        return state.info["heights"] if self.config.randomize_terrain else self.heights

    def local_heightmap(self, state: State, size_m: float = 6.0, cells: int = 25):
        """Terrain heights (cells, cells) on a robot-centred, world-aligned grid: the local
        elevation map a real robot builds from its sensors; row = y, col = x."""
        p = self.pose(state)
        offsets = jnp.linspace(-size_m / 2, size_m / 2, cells)
        gx, gy = p["x"] + offsets[None, :], p["y"] + offsets[:, None]
        return terrain.height_at(self.terrain_heights(state), self.hfield.half_x, self.hfield.half_y,
                                 jnp.broadcast_to(gx, (cells, cells)), jnp.broadcast_to(gy, (cells, cells)))

    # ---- internals ----------------------------------------------------------------------
    def _reward_names(self):
        names = ["heading", "dist"]
        if self.config.scenario == "obstacles":
            names.append("obs")
        if self.config.scenario == "terrain":
            names.append("stable")
        return names

    def action_to_velocity(self, action):
        """A normalised command in [-1, 1]^2 -> (v m/s, omega rad/s), per `linear_command`."""
        cfg = self.config
        lin = (action[0] + 1.0) / 2.0 if cfg.linear_command == "forward" else action[0]
        return lin * cfg.max_speed, action[1] * cfg.max_yaw_rate

    def velocity_to_action(self, v, omega):
        """The inverse of `action_to_velocity`, clipped to [-1, 1]^2: how planners command speeds."""
        cfg = self.config
        lin = v / cfg.max_speed
        lin = 2.0 * lin - 1.0 if cfg.linear_command == "forward" else lin
        return jnp.clip(jnp.stack([lin, omega / cfg.max_yaw_rate]), -1.0, 1.0).astype(jnp.float32)

    def rest_action(self):
        """The command that means v = omega = 0."""
        return self.velocity_to_action(jnp.zeros(()), jnp.zeros(()))

    def _drive_setpoints(self, action):
        """The drive servos' set-points for a moving command (no hold): what benchmarks step."""
        return drive.moving_setpoints(*self.action_to_velocity(action))

    def _observe(self, pstate, info):
        cfg = self.config
        q = pstate.qpos
        roll, pitch, yaw = roll_pitch_yaw(q[3:7])
        rot = quat_to_mat(q[3:7])
        to_goal = info["goal"] - q[:2]
        d_goal = jnp.linalg.norm(to_goal)
        alpha = wrap_angle(jnp.arctan2(to_goal[1], to_goal[0]) - yaw)
        alpha_obs = alpha if cfg.signed_alpha else jnp.abs(alpha)
        tilt = jnp.arccos(jnp.clip(rot[2, 2], -1.0, 1.0))
        d_obs = d_goal if cfg.goal_distance_obs == "raw" else d_goal / info["d0"]
        parts = [jnp.array([d_obs, alpha_obs]), info["prev_action"]]
        scan = jnp.zeros((0,))
        min_obstacle = jnp.asarray(jnp.inf)
        if cfg.scenario == "obstacles":
            sensor = q[:3] + rot @ jnp.array([0.0, 0.0, cfg.lidar_height])
            if cfg.randomize_terrain:  # per-episode terrain: bilinear on the coarse grid
                heights, lookup = info["heights"], terrain.height_at
            else:
                heights, lookup = self.lidar_heights, lidar.nearest_height
            obstacle_range, ground_range = lidar.scan_components(
                sensor, rot, info["obstacles"], heights, self.hfield.half_x, self.hfield.half_y,
                cfg.n_beams, cfg.lidar_range, cfg.lidar_samples, cfg.lidar_terrain_stride, lookup)
            scan = lidar.combine(obstacle_range, ground_range, cfg.lidar_range)
            min_obstacle = jnp.min(obstacle_range)  # Eq. (4) on tree/wall returns only, not ground
            parts.append(scan)
        if cfg.scenario == "terrain":
            parts.append(jnp.array([roll, pitch]))
        obs = jnp.concatenate(parts).astype(jnp.float32)
        sense = dict(d_goal=d_goal, alpha=alpha, roll=roll, pitch=pitch, tilt=tilt, scan=scan,
                     min_obstacle=min_obstacle)
        return obs, sense
