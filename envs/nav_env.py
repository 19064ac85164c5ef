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
- Eq. (4) r_obs = -100 when min(D_obs) <= d_collision, and the episode ends (a collision).
- Eq. (5) r_stable = stable_penalty (< 0) each step with |roll| >= pi/4 or |pitch| >= pi/4: the
  paper calls it a penalty but writes an indicator; we make the sign explicit.
- Episodes run `episode_length` steps unless the robot collides, flips (body tilt >= flip_angle)
  or leaves the map; `end_at_goal=True` also ends them at the goal.
- Actions: NaN -> 0, then clipped to [-1, 1] (any Cauchy sample is safe); a physics step that
  would produce NaN/inf keeps the previous state and ends the episode (`metrics['physics_error']`).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import Env, State

from envs import lidar, robot, terrain
from envs.config import NavConfig
from envs.physics import make_physics

HFIELD_Z_SCALE_RANDOM = 6.0  # metres of hfield range when terrain is drawn per episode


def quat_to_mat(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    return jnp.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def roll_pitch_yaw(q):
    """Z-Y-X Euler angles of a MuJoCo (w, x, y, z) quaternion."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    roll = jnp.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = jnp.arcsin(jnp.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = jnp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def strong_float32(tree):
    """Floats -> strongly typed float32, so `reset` and `step` return identical pytree types
    (a weak-typed leaf in `reset` would make `jit(step)` compile twice)."""

    def cast(x):
        x = jnp.asarray(x)
        return x.astype(jnp.float32) if jnp.issubdtype(x.dtype, jnp.floating) else x

    return jax.tree.map(cast, tree)


def wrap_angle(a):
    return jnp.arctan2(jnp.sin(a), jnp.cos(a))


def gaussian_bump(x, sigma):
    """Peak-normalised bump: 1 at x = 0, ~0 beyond 3 sigma."""
    return jnp.exp(-0.5 * (x / sigma) ** 2)


def reward_terms(cfg: NavConfig, d_goal, d0, alpha, min_scan, roll, pitch):
    """Named reward terms of Eqs. (3)-(5) for one step (only the scenario's terms)."""
    terms = {
        # Eq. (3): r_heading = 1{|alpha_goal| <= pi/4}
        "heading": (jnp.abs(alpha) <= cfg.heading_window).astype(jnp.float32),
        # Eq. (3): r_dist = beta_g/2 N(d0/2, sigma_g) + beta_g N(0, sigma_g), peak-normalised
        "dist": cfg.beta_goal / 2 * gaussian_bump((d_goal - d0 / 2) / d0, cfg.sigma_goal)
        + cfg.beta_goal * gaussian_bump(d_goal / d0, cfg.sigma_goal),
    }
    if cfg.scenario == "obstacles":
        # Eq. (4): r_obs = -100 if min(D_obs) <= d_collision
        terms["obs"] = jnp.where(min_scan <= cfg.d_collision, cfg.collision_penalty, 0.0)
    if cfg.scenario == "terrain":
        # Eq. (5): r_stable, paid as a penalty
        unstable = (jnp.abs(roll) >= cfg.tilt_limit) | (jnp.abs(pitch) >= cfg.tilt_limit)
        terms["stable"] = jnp.where(unstable, cfg.stable_penalty, 0.0)
    return terms


class HtronNavEnv(Env):
    """A skid-steer robot on heightfield terrain. See the module docstring for the MDP."""

    def __init__(self, scenario: str = "goal", **overrides):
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
                    cfg.terrain_grid, half, cfg.start, cfg.goal,
                )
            )
        z_scale = HFIELD_Z_SCALE_RANDOM if cfg.randomize_terrain else max(float(heights.max()), 0.1)
        self.hfield = robot.HfieldSpec(heights.shape[0], heights.shape[1], half, half, z_scale)
        self.heights = jnp.asarray(heights, jnp.float32)
        # The lidar marches a 4x finer copy with nearest lookups: one gather per sample.
        self.lidar_heights = lidar.upsample_heights(self.heights, 4)
        self.mj_model = robot.build_model(self.hfield, heights)
        self.physics = make_physics(cfg.backend, self.mj_model)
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
        start, goal, yaw = self._layout(k_layout)
        heights = self.heights
        if cfg.randomize_terrain:
            heights = terrain.procedural_terrain(
                k_terrain, cfg.scenario, self.hfield.nrow, self.hfield.ncol, self.hfield.half_x, start, goal
            )
            heights = jnp.minimum(heights, self.hfield.z_scale)
        obstacles = self._obstacles(k_obst, start, goal)
        z0 = terrain.height_at(heights, self.hfield.half_x, self.hfield.half_y, start[0], start[1])
        qpos = jnp.concatenate(
            [
                jnp.array([start[0], start[1], z0 + robot.WHEEL_RADIUS + robot.CHASSIS_Z + 0.05]),
                jnp.array([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)]),
                jnp.zeros(self.mj_model.nq - 7),
            ]
        ).astype(jnp.float32)
        pstate = self.physics.init(qpos, jnp.zeros(self.mj_model.nv, jnp.float32))
        d0 = jnp.linalg.norm(goal - start)
        info = {
            "rng": rng,
            "step": jnp.zeros((), jnp.int32),
            "goal": goal,
            "d0": d0,
            "prev_action": jnp.zeros(2),
            "obstacles": obstacles,
            "elevation_sq": jnp.zeros(()),
            "truncation": jnp.zeros(()),
        }
        if cfg.randomize_terrain:
            info["heights"] = heights
        zero = jnp.zeros((), jnp.float32)
        metrics = {f"reward/{k}": zero for k in self._reward_names()}
        metrics.update(
            success=zero, reached_goal=zero, steps_to_goal=jnp.asarray(float(cfg.episode_length)),
            elevation_cost=zero, collisions=zero, flips=zero, physics_error=zero, distance_to_goal=d0,
        )
        obs, sense = self._observe(pstate, info)
        info["scan"] = sense["scan"]
        return State(strong_float32(pstate), obs, zero, zero, strong_float32(metrics), strong_float32(info))

    def step(self, state: State, action: jax.Array) -> State:
        cfg = self.config
        info = dict(state.info)
        # NaN -> 0 then clip: any (Cauchy) sample is a valid command.
        action = jnp.clip(jnp.nan_to_num(action, nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0)
        ctrl = self._wheel_speeds(action)
        hfield_data = None
        if cfg.randomize_terrain:
            hfield_data = robot.normalised_heights_jnp(info["heights"], self.hfield.z_scale)
        new_p = self.physics.step(state.pipeline_state, ctrl, hfield_data)
        finite = jnp.all(jnp.isfinite(new_p.qpos)) & jnp.all(jnp.isfinite(new_p.qvel))
        pstate = jax.tree.map(lambda n, o: jnp.where(finite, n, o), new_p, state.pipeline_state)
        info["prev_action"] = action
        info["step"] = state.info["step"] + 1
        obs, sense = self._observe(pstate, info)
        info["scan"] = sense["scan"]

        terms = reward_terms(cfg, sense["d_goal"], info["d0"], sense["alpha"], sense["min_scan"],
                             sense["roll"], sense["pitch"])
        reward = sum(terms.values())

        dz = pstate.qpos[2] - state.pipeline_state.qpos[2]
        info["elevation_sq"] = state.info["elevation_sq"] + dz**2
        m = state.metrics
        collided = (sense["min_scan"] <= cfg.d_collision) if cfg.scenario == "obstacles" else jnp.array(False)
        flipped = sense["tilt"] >= cfg.flip_angle
        half = self.hfield.half_x - 2.0
        off_map = (jnp.abs(pstate.qpos[0]) > half) | (jnp.abs(pstate.qpos[1]) > half)
        at_goal = sense["d_goal"] <= cfg.goal_radius
        first_reach = at_goal & (m["reached_goal"] == 0)
        collisions = m["collisions"] + collided
        flips = jnp.maximum(m["flips"], flipped.astype(jnp.float32))
        reached = jnp.maximum(m["reached_goal"], at_goal.astype(jnp.float32))
        truncated = info["step"] >= cfg.episode_length
        done = collided | flipped | off_map | ~finite | truncated
        if cfg.end_at_goal:
            done = done | at_goal
        info["truncation"] = (truncated & ~(collided | flipped | off_map | ~finite)).astype(jnp.float32)
        metrics = {f"reward/{k}": v for k, v in terms.items()}
        metrics.update(
            reached_goal=reached,
            success=reached * (collisions == 0) * (flips == 0),
            steps_to_goal=jnp.where(first_reach, info["step"].astype(jnp.float32), m["steps_to_goal"]),
            elevation_cost=jnp.sqrt(info["elevation_sq"]),
            collisions=collisions,
            flips=flips,
            physics_error=jnp.maximum(m["physics_error"], (~finite).astype(jnp.float32)),
            distance_to_goal=sense["d_goal"],
        )
        return state.replace(pipeline_state=strong_float32(pstate), obs=obs, reward=strong_float32(reward),
                             done=done.astype(jnp.float32), metrics=strong_float32(metrics),
                             info=strong_float32(info))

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

    def _wheel_speeds(self, action):
        """Skid-steer kinematics: (v, omega) -> wheel angular speeds (FL, RL, FR, RR)."""
        cfg = self.config
        v, w = action[0] * cfg.max_speed, action[1] * cfg.max_yaw_rate
        half_track = cfg.track_factor * robot.TRACK / 2
        left, right = (v - w * half_track) / robot.WHEEL_RADIUS, (v + w * half_track) / robot.WHEEL_RADIUS
        return jnp.array([left, left, right, right])

    def _layout(self, rng):
        cfg = self.config
        start, goal = jnp.asarray(cfg.start, jnp.float32), jnp.asarray(cfg.goal, jnp.float32)
        if cfg.randomize_start_goal:
            k1, k2, k3, k4 = jax.random.split(rng, 4)
            lo, hi = cfg.goal_distance_range
            dist = jax.random.uniform(k2, (), minval=lo, maxval=hi)
            bearing = jax.random.uniform(k3, (), minval=-math.pi, maxval=math.pi)
            room = self.hfield.half_x - 5.0 - hi
            start = jax.random.uniform(k1, (2,), minval=-room, maxval=room)
            goal = start + dist * jnp.array([jnp.cos(bearing), jnp.sin(bearing)])
            yaw = jax.random.uniform(k4, (), minval=-math.pi, maxval=math.pi)
        else:
            to_goal = jnp.arctan2(goal[1] - start[1], goal[0] - start[0])
            yaw = jnp.asarray(cfg.start_yaw if cfg.start_yaw is not None else to_goal - math.pi / 2)
        return start, goal, yaw

    def _obstacles(self, rng, start, goal):
        """Trees (circles) and walls (segments) placed uniformly around the start-goal box,
        re-drawn per reset; any that would come within 2.5 m of the start or the goal is moved
        off the map (so the counts, and the compiled shapes, stay static)."""
        cfg = self.config
        n_t = cfg.n_trees if cfg.scenario == "obstacles" else 0
        n_w = cfg.n_walls if cfg.scenario == "obstacles" else 0
        clear = 2.5
        lo = jnp.minimum(start, goal) - 6.0
        hi = jnp.maximum(start, goal) + 6.0
        k1, k2, k3, k4, k5 = jax.random.split(rng, 5)
        tree_xy = jax.random.uniform(k1, (n_t, 2), minval=lo, maxval=hi)
        tree_r = jax.random.uniform(k2, (n_t,), minval=0.15, maxval=0.4)
        centre = jax.random.uniform(k3, (n_w, 2), minval=lo, maxval=hi)
        length = jax.random.uniform(k4, (n_w,), minval=3.0, maxval=8.0)
        ang = jax.random.uniform(k5, (n_w,), minval=0.0, maxval=math.pi)
        half_dir = 0.5 * length[:, None] * jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1)
        wall_a, wall_b = centre - half_dir, centre + half_dir
        far = jnp.array([1e4, 1e4])

        def dist_to_segment(p, a, b):
            ab = b - a
            t = jnp.clip(jnp.sum((p - a) * ab, -1) / jnp.maximum(jnp.sum(ab * ab, -1), 1e-9), 0.0, 1.0)
            return jnp.linalg.norm(a + t[..., None] * ab - p, axis=-1)

        bad_tree = (jnp.linalg.norm(tree_xy - start, axis=-1) - tree_r < clear) | (
            jnp.linalg.norm(tree_xy - goal, axis=-1) - tree_r < clear
        )
        bad_wall = (dist_to_segment(start, wall_a, wall_b) < clear) | (dist_to_segment(goal, wall_a, wall_b) < clear)
        tree_xy = jnp.where(bad_tree[:, None], far, tree_xy)
        wall_a = jnp.where(bad_wall[:, None], far, wall_a)
        wall_b = jnp.where(bad_wall[:, None], far + 1.0, wall_b)
        return {"tree_xy": tree_xy, "tree_r": tree_r, "wall_a": wall_a, "wall_b": wall_b}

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
        parts = [jnp.array([d_goal, alpha_obs]), info["prev_action"]]
        scan = jnp.zeros((0,))
        min_scan = jnp.asarray(jnp.inf)
        if cfg.scenario == "obstacles":
            sensor = q[:3] + rot @ jnp.array([0.0, 0.0, cfg.lidar_height])
            if cfg.randomize_terrain:  # per-episode terrain: bilinear on the coarse grid
                heights, lookup = info["heights"], terrain.height_at
            else:
                heights, lookup = self.lidar_heights, lidar.nearest_height
            scan = lidar.scan(sensor, rot, info["obstacles"], heights, self.hfield.half_x, self.hfield.half_y,
                              cfg.n_beams, cfg.lidar_range, cfg.lidar_samples, cfg.lidar_terrain_stride, lookup)
            min_scan = jnp.min(scan)
            parts.append(scan)
        if cfg.scenario == "terrain":
            parts.append(jnp.array([roll, pitch]))
        obs = jnp.concatenate(parts).astype(jnp.float32)
        sense = dict(d_goal=d_goal, alpha=alpha, roll=roll, pitch=pitch, tilt=tilt, scan=scan, min_scan=min_scan)
        return obs, sense
