"""Where an episode ended (the trap PPO falls into), one definition for every reader.

The paper says PPO "converges to the halfway point". An episode is at the goal if it reached it
(d <= 1 m); otherwise it is classed by where it ended, d_end / d0 (its distance to the goal at
the end over the start's; 1 - goal_progress / d0): past the halfway bump (< 1/4), near it
(1/4 to 3/4: the bump of Eq. 3 sits at d0 / 2), or short of it (> 3/4, at or behind the start).
"""

from __future__ import annotations

import numpy as np

END_STATES = ("goal", "past_halfway", "near_halfway", "short_of_halfway")


def end_distance_frac(goal_progress, d0):
    """d_end / d0 from an episode's summed goal_progress (d0 - d_end) and its d0 (numpy or jax
    arrays: Table 1 computes it inside its jitted evaluation)."""
    return 1.0 - goal_progress / d0


def end_states(reached_goal, frac) -> dict:
    """{state: boolean array} over END_STATES; every episode is in exactly one."""
    goal = np.asarray(reached_goal) > 0
    frac = np.asarray(frac, float)
    if goal.shape != frac.shape:
        raise ValueError(f"end_states: reached_goal {goal.shape} and end_distance_frac {frac.shape} differ in shape")
    if not np.all(np.isfinite(frac)):
        raise ValueError(f"end_states: end_distance_frac must be finite, got {frac[~np.isfinite(frac)][:4].tolist()}")
    return {"goal": goal, "past_halfway": ~goal & (frac < 0.25),
            "near_halfway": ~goal & (frac >= 0.25) & (frac <= 0.75), "short_of_halfway": ~goal & (frac > 0.75)}
