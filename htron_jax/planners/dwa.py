"""Dynamic Window Approach (Fox, Burgard and Thrun 1997), the paper's DWA baseline.

Every control period (0.1 s) the planner
1. builds the dynamic window: the (v, omega) reachable from the measured body velocity within
   one period under acceleration limits of 2.5 m/s^2 and 3.2 rad/s^2 (ROS dwa_local_planner's
   defaults; our simulated Husky reaches 1 m/s in ~0.2 s, so these bind, not the physics),
   intersected with the velocity limits: forward only, v in [0, 1] m/s, |omega| <= 1 rad/s;
2. samples it on a 7 x 15 grid; each sample is a constant-velocity arc of curvature omega / v;
3. rejects inadmissible arcs: those that come within `collision_radius` of a lidar point
   (the env's d_collision 0.6 m plus a 0.15 m margin) during the horizon (1.5 s of travel,
   plus one check point beyond). The scan is the only obstacle sensor: terrain is seen only
   where the lidar hits it, and where there is no scan (goal, terrain scenarios) the world is
   empty;
4. scores the admissible ones with Fox et al.'s objective
       G(v, w) = w_heading * heading + w_clearance * clearance + w_speed * speed
   heading   = 1 - |bearing of the goal from the arc's pose 1 m along it| / pi   in [0, 1]
   clearance = free arc length along the curvature (Fox's dist), capped at 3 m, / 3 m
   speed     = v / max_speed
   with the published weights heading 2.4, clearance 3.2, speed 0.1; commands the best.
   If nothing is admissible it brakes and turns towards the side with more free space.
   Inside the goal radius it stops.

Where we differ from a literal reading of Fox et al., and why (found on the walled-field test,
where the literal version parks in front of the wall or creeps along it at ~0.1 m/s):
- heading and clearance are both taken along the arc's *curvature* (1 m and up to 3 m of it),
  not at a time-horizon pose: a time-based heading lets a slow sample borrow the clearance of a
  curving arc without turning at all, so creeping wins;
- a half-turn cap on the free length (a circle of radius R gives pi R of useful path), and
  samples slower than 0.1 m/s are scored on the line straight ahead: spinning on the spot is
  not "free space";
- an arc already closer than collision_radius to a point is admissible only if it gets no
  closer (skid-steer turns drift a few cm a step): the robot may back away, never creep in.
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct

from htron_jax.planners.sensing import (
    goal_in_robot_frame,
    min_distance_to_points,
    more_room_on_the_left,
    scan_points,
)


@struct.dataclass
class DWAConfig:
    """DWA parameters; floats are pytree leaves (vmappable), sample counts are static."""

    w_heading: float = 2.4
    w_clearance: float = 3.2
    w_speed: float = 0.1
    clearance_cap: float = 3.0  # metres of free arc that count as "fully clear"
    accel_v: float = 2.5  # m/s^2 (ROS dwa_local_planner default acc_lim_x)
    accel_omega: float = 3.2  # rad/s^2 (ROS dwa_local_planner default acc_lim_th)
    collision_margin: float = 0.15  # metres added to the env's d_collision (0.6 m)
    horizon_s: float = 1.5  # length in time of each simulated arc
    min_turn_speed: float = 0.1  # m/s: slower samples are scored on the straight line ahead
    heading_lookahead: float = 1.0  # metres along the arc where the goal heading is measured
    v_samples: int = struct.field(pytree_node=False, default=7)
    omega_samples: int = struct.field(pytree_node=False, default=15)
    clearance_samples: int = struct.field(pytree_node=False, default=15)  # points along each arc (0.2 m apart)
    max_scan_points: int = struct.field(pytree_node=False, default=180)


def arc_poses(v, omega, times):
    """Robot-frame poses (x, y, yaw) at `times` along the constant-velocity arc (v, omega).

    Closed form of the unicycle x' = v cos(yaw), y' = v sin(yaw), yaw' = omega from the
    origin, written with sinc so omega -> 0 (a straight line) needs no special case.
    """
    a = omega * times
    x = v * times * jnp.sinc(a / jnp.pi)  # v sin(a) / omega
    y = v * times * jnp.sin(a / 2) * jnp.sinc(a / (2 * jnp.pi))  # v (1 - cos a) / omega
    return x, y, a


def dynamic_window(cfg: DWAConfig, v_now, omega_now, dt, max_speed, max_yaw_rate):
    """Grid of (v, omega) samples [v_samples * omega_samples] reachable within one period."""
    v_lo = jnp.clip(v_now - cfg.accel_v * dt, 0.0, max_speed)
    v_hi = jnp.clip(v_now + cfg.accel_v * dt, 0.0, max_speed)
    w_lo = jnp.clip(omega_now - cfg.accel_omega * dt, -max_yaw_rate, max_yaw_rate)
    w_hi = jnp.clip(omega_now + cfg.accel_omega * dt, -max_yaw_rate, max_yaw_rate)
    vs = v_lo + (v_hi - v_lo) * jnp.linspace(0.0, 1.0, cfg.v_samples)
    ws = w_lo + (w_hi - w_lo) * jnp.linspace(0.0, 1.0, cfg.omega_samples)
    v_grid, w_grid = jnp.meshgrid(vs, ws, indexing="ij")
    return v_grid.ravel(), w_grid.ravel()


def arc_curvature(cfg: DWAConfig, v, omega):
    """Curvature omega / v (1/m) of each sample's arc. Below min_turn_speed the robot follows
    no curvature yet: it is scored on the line straight ahead (else creeping at ~0 m/s along
    a "free" curvature would look clear without ever turning)."""
    return jnp.where(v >= cfg.min_turn_speed, omega / jnp.maximum(v, 1e-3), 0.0)


def free_path_length(cfg: DWAConfig, curvature, points, collision_radius):
    """Fox et al.'s dist(v, omega): arc length along the arc's curvature before the robot comes
    within `collision_radius` of a scan point, capped at `clearance_cap` and at half a turn.

    The arc is followed by arc length (not time), so the value does not depend on speed; the
    half-turn cap (a circle of radius R offers pi R of useful path before it turns back on
    itself) keeps spinning on the spot from looking like free space. Also returns `hit_at`,
    the arc length of the first collision (inf if none within the cap), for admissibility.
    """
    ds = cfg.clearance_cap / cfg.clearance_samples
    s = ds * jnp.arange(1, cfg.clearance_samples + 1)  # [S]
    x, y, _ = arc_poses(1.0, curvature[:, None], s[None, :])  # unit speed: time = arc length
    colliding = min_distance_to_points(jnp.stack([x, y], -1), points) <= collision_radius  # [N, S]
    hit_at = jnp.where(jnp.any(colliding, axis=1), s[jnp.argmax(colliding, axis=1)], jnp.inf)
    half_turn = jnp.pi / jnp.maximum(jnp.abs(curvature), 1e-6)
    return jnp.minimum(jnp.minimum(hit_at - ds, half_turn), cfg.clearance_cap), hit_at


def dwa_scores(cfg: DWAConfig, v, omega, goal_xy, points, collision_radius, max_speed):
    """Fox et al.'s objective for each (v, omega) sample; -inf for inadmissible arcs.

    Admissible: the arc is free for the distance travelled over the horizon, v * horizon_s,
    plus one sample beyond. "Free" means `collision_radius` from every scan point or, when the
    robot is already closer than that (skid-steer turns drift), no closer than it is now: so
    it may back away from an obstacle but never creep towards one.
    """
    closest_now = jnp.min(jnp.linalg.norm(points, axis=-1))
    radius = jnp.minimum(collision_radius, closest_now - 0.01)
    curvature = arc_curvature(cfg, v, omega)
    free, hit_at = free_path_length(cfg, curvature, points, radius)
    admissible = hit_at > v * cfg.horizon_s + cfg.clearance_cap / cfg.clearance_samples
    end_x, end_y, end_yaw = arc_poses(1.0, curvature, cfg.heading_lookahead)
    bearing = jnp.arctan2(goal_xy[1] - end_y, goal_xy[0] - end_x) - end_yaw
    heading = 1.0 - jnp.abs(jnp.arctan2(jnp.sin(bearing), jnp.cos(bearing))) / jnp.pi
    clearance = jnp.maximum(free, 0.0) / cfg.clearance_cap
    speed = v / max_speed
    score = cfg.w_heading * heading + cfg.w_clearance * clearance + cfg.w_speed * speed
    return jnp.where(admissible, score, -jnp.inf)


def make_dwa(env, config: DWAConfig | None = None):
    """`act(state) -> action` in [-1, 1]^2 for one (unbatched) env state; jit/vmap it freely."""
    cfg = config or DWAConfig()
    env_cfg = env.config
    max_speed, max_yaw_rate, dt = env_cfg.max_speed, env_cfg.max_yaw_rate, env.dt
    collision_radius = env_cfg.d_collision + cfg.collision_margin
    goal_radius = env_cfg.goal_radius

    def act(state):
        velocity = env.body_velocity(state)  # odometry: the window is centred on it
        v_now, omega_now = velocity["v"], velocity["omega"]
        points = scan_points(env, state, cfg.max_scan_points)
        goal_xy = goal_in_robot_frame(env, state)
        v, omega = dynamic_window(cfg, v_now, omega_now, dt, max_speed, max_yaw_rate)
        score = dwa_scores(cfg, v, omega, goal_xy, points, collision_radius, max_speed)
        best = jnp.argmax(score)
        # No admissible arc: brake as hard as the window allows and turn towards open space.
        turn = jnp.where(more_room_on_the_left(points, env_cfg.lidar_range), jnp.max(omega), jnp.min(omega))
        blocked = ~jnp.isfinite(score[best])
        v_cmd = jnp.where(blocked, jnp.min(v), v[best])
        w_cmd = jnp.where(blocked, turn, omega[best])
        at_goal = jnp.linalg.norm(goal_xy) <= goal_radius
        return jnp.where(at_goal, env.rest_action(), env.velocity_to_action(v_cmd, w_cmd))

    return act
