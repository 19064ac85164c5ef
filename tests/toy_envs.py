"""Tiny pure-JAX environments with the Brax `Env` API, for fast algorithm tests."""

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State


class PointGoalEnv(Env):
    """A 2-D point robot that must reach a goal with a sparse reward (a toy Scenario 1).

    The goal is drawn on a circle of radius `goal_distance` around the start; the observation
    is the goal's offset from the robot; an action a in [-1, 1]^2 moves the robot by
    `step_size * a`. Reward 1 on the step the robot comes within `goal_radius` of the goal,
    which ends the episode; 0 otherwise. Metrics follow Brax's contract (summed over steps):
    `reward/goal` and `success` are 1 on the reaching step, `steps_to_goal` is the step count
    on that step, so each sums to the episode's value.
    """

    def __init__(self, goal_distance=0.6, goal_radius=0.25, step_size=0.2):
        self.goal_distance = goal_distance
        self.goal_radius = goal_radius
        self.step_size = step_size

    def reset(self, rng):
        angle = jax.random.uniform(rng, (), minval=-jnp.pi, maxval=jnp.pi)
        goal = self.goal_distance * jnp.array([jnp.cos(angle), jnp.sin(angle)])
        position = jnp.zeros(2)
        zero = jnp.zeros(())
        metrics = {"reward/goal": zero, "success": zero, "steps_to_goal": zero}
        info = {"position": position, "goal": goal, "steps": zero}
        return State(pipeline_state=None, obs=goal - position, reward=zero, done=zero, metrics=metrics, info=info)

    def step(self, state, action):
        position = state.info["position"] + self.step_size * jnp.clip(action, -1.0, 1.0)
        goal = state.info["goal"]
        steps = state.info["steps"] + 1.0
        reached = (jnp.linalg.norm(goal - position) <= self.goal_radius).astype(jnp.float32)
        metrics = {"reward/goal": reached, "success": reached, "steps_to_goal": steps * reached}
        info = {"position": position, "goal": goal, "steps": steps}
        return state.replace(obs=goal - position, reward=reached, done=reached, metrics=metrics, info=info)

    @property
    def observation_size(self):
        return 2

    @property
    def action_size(self):
        return 2

    @property
    def backend(self):
        return "jax"


class CountdownEnv(Env):
    """Deterministic env that ends after exactly `episode_steps` steps, for the metrics contract.

    Each step pays reward 3 = `reward/one` (1) + `reward/two` (2) and the metric `tick` 1 (so
    every metric sums to a multiple of the episode length); `info['counter']` counts steps, and
    so does the observation.
    `info['last_action']` records the last action the env received, to check the projection.
    Stepping an episode that already ended returns NaN observations, rewards and metrics.
    """

    def __init__(self, episode_steps=3, action_size=2):
        self.episode_steps = episode_steps
        self._action_size = action_size

    def reset(self, rng):
        zero = jnp.zeros(())
        metrics = {"reward/one": zero, "reward/two": zero, "tick": zero}
        info = {"last_action": jnp.zeros(self._action_size), "counter": zero}
        return State(pipeline_state=None, obs=jnp.zeros(1), reward=zero, done=zero, metrics=metrics, info=info)

    def step(self, state, action):
        counter = state.info["counter"] + 1.0
        done = (counter >= self.episode_steps).astype(jnp.float32)
        # stepping an episode that already ended returns NaN everywhere: the rollout must never use it
        poison = jnp.where(state.done > 0, jnp.nan, 1.0)
        metrics = {"reward/one": poison, "reward/two": 2.0 * poison, "tick": poison}
        info = {"last_action": action, "counter": counter * poison}
        return state.replace(obs=counter[None] * poison, reward=3.0 * poison, done=done, metrics=metrics, info=info)

    @property
    def observation_size(self):
        return 1

    @property
    def action_size(self):
        return self._action_size

    @property
    def backend(self):
        return "jax"
