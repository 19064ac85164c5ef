"""The env's one typed configuration, validated in one place (`NavConfig.validate`)."""

from __future__ import annotations

import dataclasses
import math
from typing import Optional, Tuple

SCENARIOS = ("goal", "obstacles", "terrain")

# Default layouts: goal ~20 m from the start, the robot starting sideways to it (as in the
# paper's figures the robot must turn before it can drive to the goal).
DEFAULT_START = {"goal": (-10.0, -5.0), "obstacles": (-10.0, -5.0), "terrain": (-10.0, -5.0)}
DEFAULT_GOAL = {"goal": (8.0, 4.0), "obstacles": (8.0, 4.0), "terrain": (8.0, 4.0)}

TREE_RADIUS_M = (0.15, 0.4)  # trees' radii are drawn uniformly in this range (envs/layout.py)
# JAX runs with x64 off: ints are int32 and floats float32, so a config value past these ranges
# would overflow (a count) or become inf (a float) inside the compiled program.
INT32_MAX = 2**31 - 1
FLOAT32_MAX = 3.4028234663852886e38  # numpy.finfo(numpy.float32).max
MAX_SEED = 2**32 - 1  # jax.random.PRNGKey keeps 32 bits of a seed: 2**32 would give seed 0's terrain
MAX_EPISODE_LENGTH = 2**24  # float32 counts every integer up to 2**24 (steps_to_goal is a float32 step count)


def max_trees(terrain_size_m: float) -> int:
    """The trees a `terrain_size_m` map holds side by side: a square grid at the spacing of two of the
    largest trees the layout draws (2 x TREE_RADIUS_M[1]), so they do not overlap whatever radii are
    drawn. The layout itself keeps no spacing between trees; past this count they only pile up,
    while each one costs every lidar beam a ray test per step."""
    return int(terrain_size_m / (2 * TREE_RADIUS_M[1])) ** 2  # `/` then int: 100 // 0.8 is 124.0 in floats


def _finite(v) -> bool:
    """A real number that stays finite in float32."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= FLOAT32_MAX


@dataclasses.dataclass(frozen=True)
class NavConfig:
    """Everything that defines an HTRON navigation env. Paper values where it gives them.

    Units: metres, seconds, radians. Actions are normalised to [-1, 1]^2 and scaled by
    `max_speed` / `max_yaw_rate`.
    """

    scenario: str = "goal"
    backend: str = "mjx"  # "mjx" (default, GPU path) or "c" (MuJoCo C engine, fast CPU sweeps)
    episode_length: int = 300  # control steps of 0.1 s (paper, Fig. 2 caption)
    end_at_goal: bool = False  # paper: keep going; staying at the goal keeps earning
    # Terrain
    terrain_seed: int = 0
    terrain_grid: int = 128  # cells per side (static: MJX compiles the hfield size)
    terrain_size_m: float = 100.0  # side of the square map (paper: 100 m x 100 m)
    elevation_map: Optional[str] = None  # .npy (metres) or 16-bit .png; replaces procedural terrain
    elevation_max_m: Optional[float] = None  # height of PNG value 65535
    randomize_terrain: bool = False  # new procedural terrain per episode (MJX backend only)
    terrain_bumps: int = 40  # steep bumps of the terrain scenario's procedural scene (relief stays <= ~4 m)
    # Start and goal
    start_xy: Optional[Tuple[float, float]] = None  # None: the scenario's default layout
    goal_xy: Optional[Tuple[float, float]] = None
    start_yaw: Optional[float] = None  # None: facing 90 deg to the right of the goal
    randomize_start_goal: bool = False
    goal_distance_range: Tuple[float, float] = (15.0, 25.0)
    goal_radius: float = 1.0  # "reached" when closer than this
    # Robot command scaling
    max_speed: float = 1.0  # m/s at |v| = 1 (Husky A200 max 1.0 m/s)
    max_yaw_rate: float = 1.0  # rad/s at |omega| = 1
    # How the normalised linear command a[0] in [-1, 1] maps to a speed (the paper gives the range
    # of a, not the map): "symmetric" v = a[0] max_speed (reverse allowed); "forward"
    # v = (a[0] + 1) / 2 max_speed in [0, max_speed], a forward-speed command. Planners drive
    # forward only, so they behave the same under both.
    linear_command: str = "symmetric"
    # Rewards (Eqs. 3-5)
    beta_goal: float = 10.0  # beta_g: goal bump height (halfway bump is beta_g / 2)
    sigma_goal: float = 0.05  # sigma_g (<= 0.1, paper), in `sigma_goal_units`
    sigma_goal_units: str = "d0"  # "d0": a fraction of the initial goal distance (0.05 x 20 m = 1 m); "m": metres
    goal_distance_obs: str = "raw"  # d_goal in the observation: "raw" metres (paper) or "d0" (d_goal / d0)
    heading_window: float = math.pi / 4  # r_heading = 1{|alpha_goal| <= pi/4}
    collision_penalty: float = -100.0  # Eq. (4)
    d_collision: float = 0.6  # metres from the robot centre (chassis half-length 0.495 + margin)
    stable_penalty: float = -5.0  # Eq. (5): paid each step with |roll| or |pitch| >= tilt_limit
    tilt_limit: float = math.pi / 4
    flip_angle: float = math.radians(60.0)  # tilt of the body z-axis that ends the episode
    signed_alpha: bool = True  # False: the paper's unsigned alpha_goal in [0, pi]
    # Lidar (scenario 2)
    n_beams: int = 720
    lidar_range: float = 10.0
    lidar_samples: int = 32  # ray-march samples per beam over the terrain
    lidar_terrain_stride: int = 4  # march the terrain on every 4th beam (2 deg at 720 beams)
    lidar_height: float = 0.45  # sensor above the chassis centre plane
    n_trees: int = 20
    n_walls: int = 6

    def validate(self) -> "NavConfig":
        def fail(msg):
            raise ValueError(f"NavConfig: {msg}")

        if self.scenario not in SCENARIOS:
            fail(f"scenario must be one of {SCENARIOS}, got {self.scenario!r}")
        if self.sigma_goal_units not in ("d0", "m"):
            fail(f"sigma_goal_units must be 'd0' or 'm', got {self.sigma_goal_units!r}")
        if self.linear_command not in ("symmetric", "forward"):
            fail(f"linear_command must be 'symmetric' or 'forward', got {self.linear_command!r}")
        if self.goal_distance_obs not in ("raw", "d0"):
            fail(f"goal_distance_obs must be 'raw' or 'd0', got {self.goal_distance_obs!r}")
        if self.backend not in ("mjx", "c"):
            fail(f"backend must be 'mjx' or 'c', got {self.backend!r}")
        for name in ("episode_length", "terrain_grid", "n_beams", "lidar_samples", "lidar_terrain_stride"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                fail(f"{name} must be a positive integer, got {v!r}")
            if v > INT32_MAX:
                fail(f"{name} must be <= {INT32_MAX} (an int32), got {v!r}")
        if self.episode_length > MAX_EPISODE_LENGTH:
            fail(f"episode_length must be <= {MAX_EPISODE_LENGTH} (float32 counts steps exactly only that far), "
                 f"got {self.episode_length}")
        if self.n_beams % self.lidar_terrain_stride:
            fail(f"n_beams ({self.n_beams}) must be a multiple of lidar_terrain_stride ({self.lidar_terrain_stride})")
        if not (8 <= self.terrain_grid and self.terrain_grid**2 <= INT32_MAX):
            fail(f"terrain_grid must be >= 8 with terrain_grid**2 <= {INT32_MAX} (int32 cell index), "
                 f"got {self.terrain_grid}")
        for name in ("n_trees", "n_walls", "terrain_seed", "terrain_bumps"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                fail(f"{name} must be a non-negative integer, got {v!r}")
        if self.terrain_seed > MAX_SEED:
            fail(f"terrain_seed must be <= {MAX_SEED} (a PRNG key holds 32 bits of seed), got {self.terrain_seed}")
        for name in ("n_walls", "terrain_bumps"):
            if getattr(self, name) > INT32_MAX:
                fail(f"{name} must be <= {INT32_MAX} (an int32), got {getattr(self, name)!r}")
        positive = (
            "terrain_size_m", "goal_radius", "max_speed", "max_yaw_rate",
            "beta_goal", "sigma_goal", "heading_window", "d_collision", "tilt_limit",
            "flip_angle", "lidar_range", "lidar_height",
        )
        for name in positive:
            v = getattr(self, name)
            if not _finite(v) or v <= 0:
                fail(f"{name} must be a positive finite number, got {v!r}")
        cap = max_trees(self.terrain_size_m)
        if self.n_trees > cap:
            fail(f"n_trees={self.n_trees} is more than the {cap} trees a {self.terrain_size_m:g} m map holds "
                 f"side by side ({2 * TREE_RADIUS_M[1]:g} m apart, the largest tree's diameter)")
        if self.sigma_goal > 0.1:
            fail(f"sigma_goal must be <= 0.1 (paper: sigma_g in [0, 0.1]), got {self.sigma_goal}")
        for name in ("collision_penalty", "stable_penalty"):
            v = getattr(self, name)
            if not _finite(v) or v > 0:
                fail(f"{name} must be a finite number <= 0 (a penalty), got {v!r}")
        if self.start_yaw is not None and not _finite(self.start_yaw):
            fail(f"start_yaw must be a finite number of radians or None, got {self.start_yaw!r}")
        lo, hi = self.goal_distance_range
        if not (_finite(lo) and _finite(hi) and 0 < lo <= hi):
            fail(f"goal_distance_range must satisfy 0 < low <= high, got {self.goal_distance_range}")
        half = self.terrain_size_m / 2
        for name in ("start_xy", "goal_xy"):
            v = getattr(self, name)
            if v is not None:
                if len(v) != 2 or not all(_finite(c) for c in v):
                    fail(f"{name} must be two finite numbers, got {v!r}")
                if max(abs(c) for c in v) > half - 3:
                    fail(f"{name}={v} is outside the map interior (|x|, |y| <= {half - 3})")
        start, goal = self.start, self.goal
        gap = math.dist(start, goal)
        if not self.randomize_start_goal and gap <= self.goal_radius:
            fail(f"start {tuple(start)} and goal {tuple(goal)} are {gap:.3g} m apart, within goal_radius "
                 f"({self.goal_radius}): the episode would start at the goal; move start_xy or goal_xy")
        if self.randomize_start_goal and lo <= self.goal_radius:
            fail(f"goal_distance_range {self.goal_distance_range} must start beyond goal_radius ({self.goal_radius})")
        if self.randomize_start_goal and hi > half - 8:
            fail(f"goal_distance_range {self.goal_distance_range} does not fit the {self.terrain_size_m} m map "
                 f"(high end must be <= {half - 8})")
        if self.elevation_max_m is not None and (
            not _finite(self.elevation_max_m) or not 0 < self.elevation_max_m <= self.terrain_size_m
        ):
            fail(f"elevation_max_m must be in (0, terrain_size_m = {self.terrain_size_m}] metres, "
                 f"got {self.elevation_max_m!r}")
        if self.randomize_terrain and self.backend != "mjx":
            fail("randomize_terrain needs backend='mjx' (the C backend has one fixed terrain)")
        if self.randomize_terrain and self.elevation_map is not None:
            fail("randomize_terrain and elevation_map are exclusive")
        return self

    @property
    def start(self):
        return self.start_xy if self.start_xy is not None else DEFAULT_START[self.scenario]

    @property
    def goal(self):
        return self.goal_xy if self.goal_xy is not None else DEFAULT_GOAL[self.scenario]
