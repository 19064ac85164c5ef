"""Soft actor-critic (SAC, Haarnoja et al. 2018): the off-policy learner a user would pick.

Why our own and not `brax.training.agents.sac.train`: Brax's trainer is one loop that owns its
env stepping, evaluation and checkpointing, so this project's engine could not chunk it,
checkpoint and resume it, vmap it over seeds or step it in a joint program, and it reports
other episode metrics. Here SAC is a pure update on the shared rollout, like every method;
experiments/bench/sac.py compares its learning curve with Brax's SAC on the same env.

The update follows Brax's SAC (brax/training/agents/sac): a tanh-squashed Gaussian policy,
twin Q networks with polyak-averaged targets, a learned temperature alpha and Adam; each
gradient step updates alpha, the critics and the actor from the same starting state.
One engine update:
  1. collect `episodes_per_update` episodes with the stochastic policy (the shared rollout;
     the action tanh(u) is projected onto ||a||_inf <= action_bound as every method's is);
  2. append their valid steps to the replay buffer (replay.py, part of the train state);
  3. once it holds `min_replay` transitions, take grad_steps_per_env_step x (the update's env
     steps) gradient steps on batches drawn from it. Before that none, as in Brax's prefill
     with the untrained policy.
A time-out (the rollout's `truncated`) bootstraps from the true next observation, which the
rollout keeps. Brax's auto-reset has lost it, so Brax drops those steps from the critic loss.
The `sigma` of init(rng, sigma) is the other methods' fixed policy scale. SAC learns its own, so
its state has no sigma and init ignores the argument: a sweep over sigmas stays valid (its runs
are equal).
"""

from typing import Any, Callable, NamedTuple, Optional, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from htron_jax import replay
from htron_jax.config import (AlgorithmConfig, check_choice, check_interval, check_positive,
                              check_positive_int)
from htron_jax.distributions import gaussian_log_prob
from htron_jax.export import NumpyLayers
from htron_jax.networks import ACTIVATIONS, MLP, mlp_layers
from htron_jax.rollout import check_env
from htron_jax.train_state import Algorithm, TrainState, assemble_algorithm

MIN_STD = 0.001  # added to softplus(raw scale), as Brax's NormalTanhDistribution


class SACConfig(AlgorithmConfig):
    """SAC hyperparameters. The defaults are Brax's SAC as a user calls it, untuned: batch 256,
    learning rate 3e-4, discount 0.99, min replay 2,000, tau 0.005, and Brax's num_envs 16 with
    grad_updates_per_step 4, i.e. 4 gradient steps per 16 env steps = 0.25 per env step. Also
    Brax's: 2 x 256 relu networks with lecun-uniform kernels, alpha's own Adam (at the learning
    rate unless set) from alpha = 1, and a target entropy of -0.5 per action dimension (Haarnoja et al. use -1).
    The replay buffer holds the whole run unless `replay_capacity` is set (Brax's default)."""

    learning_rate: float = 3e-4  # Adam, policy and Q networks
    alpha_learning_rate: Optional[float] = None  # Adam on log(alpha); None: learning_rate's (tuned as one)
    tau: float = 0.005  # polyak step of the target Q networks
    target_entropy_per_action_dim: float = -0.5
    batch_size: int = struct.field(pytree_node=False, default=256)  # transitions per gradient step
    min_replay: int = struct.field(pytree_node=False, default=2000)  # transitions before the first step
    grad_steps_per_env_step: float = struct.field(pytree_node=False, default=0.25)
    replay_capacity: Optional[int] = struct.field(pytree_node=False, default=None)  # None: the whole run
    hidden_sizes: tuple = struct.field(pytree_node=False, default=(256, 256))
    network_init: str = struct.field(pytree_node=False, default="lecun_uniform")
    activation: str = struct.field(pytree_node=False, default="relu")

    def check_method_fields(self, episode_length):
        check_choice("distribution", self.distribution, ("gaussian",))  # tanh-squashed
        check_choice("activation", self.activation, ACTIVATIONS)
        if self.alpha_learning_rate is not None:
            check_positive("alpha_learning_rate", self.alpha_learning_rate)
        check_interval("tau", self.tau, 0.0, 1.0, high_open=False)
        check_interval("target_entropy_per_action_dim", self.target_entropy_per_action_dim, -np.inf, np.inf)
        check_positive_int("batch_size", self.batch_size)
        check_positive_int("min_replay", self.min_replay)
        check_positive("grad_steps_per_env_step", self.grad_steps_per_env_step)
        if self.replay_capacity is not None:
            check_positive_int("replay_capacity", self.replay_capacity)
        if episode_length is None:
            return
        gradient_steps_per_update(self, episode_length)
        capacity, per_update = replay_capacity(self, episode_length), self.episodes_per_update * episode_length
        run = self.num_updates * per_update
        if capacity < per_update:
            raise ValueError(f"replay_capacity must hold one update's {per_update} env steps, got {capacity}")
        if self.min_replay > min(capacity, run):
            raise ValueError(f"min_replay={self.min_replay} is more than the replay buffer ({capacity}) or the run "
                             f"({self.num_updates} updates x {per_update} env steps) can hold: no gradient step "
                             "would ever be taken")


def gradient_steps_per_update(config: SACConfig, episode_length: int) -> int:
    """Gradient steps of one update once the buffer is ready: grad_steps_per_env_step x its env steps
    (a whole number; a run takes at most num_updates times this, `train/grad_steps` counts them)."""
    env_steps = config.episodes_per_update * episode_length
    exact = config.grad_steps_per_env_step * env_steps
    steps = int(round(exact))
    if steps < 1 or abs(steps - exact) > 1e-6 * exact:
        raise ValueError(f"grad_steps_per_env_step x env steps per update = {config.grad_steps_per_env_step} x "
                         f"{env_steps} = {exact:g} must be a whole number >= 1")
    return steps


def alpha_learning_rate(config: SACConfig):
    """The temperature's Adam step: its own field, or the networks' learning rate (Brax's default
    run has both at 3e-4; the study's tuning moves all three together)."""
    return config.learning_rate if config.alpha_learning_rate is None else config.alpha_learning_rate


def replay_capacity(config: SACConfig, episode_length: int) -> int:
    """The buffer's rows: `replay_capacity`, or every env step of the run (num_updates of them)."""
    if config.replay_capacity is not None:
        return config.replay_capacity
    return config.num_updates * config.episodes_per_update * episode_length


class SquashedGaussianPolicy(nn.Module):
    """obs -> tanh(loc), the deterministic action (evaluation's); `gaussian` gives the pre-tanh
    Gaussian's (loc, scale), scale = softplus(raw) + MIN_STD, from one MLP with 2 x action_size outputs."""

    action_size: int
    hidden_sizes: Sequence[int]
    network_init: str
    activation: str

    def setup(self):
        self.torso = MLP(hidden_sizes=tuple(self.hidden_sizes), out_size=2 * self.action_size, out_gain=1.0,
                         network_init=self.network_init, activation=self.activation)

    def gaussian(self, obs):
        loc, raw_scale = jnp.split(self.torso(obs), 2, axis=-1)
        return loc, jax.nn.softplus(raw_scale) + MIN_STD

    def __call__(self, obs):
        return jnp.tanh(self.gaussian(obs)[0])


class TwinQ(nn.Module):
    """(obs, action) -> [..., 2]: two independent Q networks on the concatenated input."""

    hidden_sizes: Sequence[int]
    network_init: str
    activation: str

    @nn.compact
    def __call__(self, obs, action):
        x = jnp.concatenate([obs, action], axis=-1)
        return jnp.concatenate([MLP(hidden_sizes=tuple(self.hidden_sizes), out_size=1, out_gain=1.0,
                                    network_init=self.network_init, activation=self.activation, name=f"q_{i}")(x)
                                for i in range(2)], axis=-1)


def squashed_gaussian_log_prob(u, loc, scale):
    """log density of a = tanh(u), u ~ N(loc, scale^2) per dimension, summed; u is the pre-tanh
    sample. log|d tanh(u)/du| = 2 (log 2 - u - softplus(-2u)) stays finite where tanh saturates."""
    log_det = 2.0 * (jnp.log(2.0) - u - jax.nn.softplus(-2.0 * u))
    return gaussian_log_prob(u, loc, scale) - jnp.sum(log_det, axis=-1)


def sample_action(policy, policy_params, obs, rng):
    """(a = tanh(u), log pi(a | obs)), u drawn by reparameterisation (so gradients flow through a)."""
    loc, scale = policy.apply(policy_params, obs, method=SquashedGaussianPolicy.gaussian)
    u = loc + scale * jax.random.normal(rng, loc.shape, loc.dtype)
    return jnp.tanh(u), squashed_gaussian_log_prob(u, loc, scale)


@struct.dataclass
class SACTrainState(TrainState):
    """TrainState plus what only an off-policy learner carries (no fixed scale: SAC learns its own)."""

    target_q: Any  # polyak average of params['q']
    buffer: replay.ReplayBuffer
    grad_steps: jax.Array  # gradient steps taken so far (int32)


def replay_rows(transitions, final_obs):
    """(rows [T * n, ...], valid [T * n]) of a rollout: obs, action, reward, discount, next_obs.

    The next observation of step t is step t + 1's (after an episode ended, its frozen state's,
    never used: discount 0), and the final state's at the last step. discount is 0 at a
    terminal step and 1 elsewhere, so a time-out bootstraps."""
    next_obs = jnp.concatenate([transitions.obs[1:], final_obs[None]], axis=0)
    terminal = transitions.done * (1.0 - transitions.truncated)
    rows = dict(obs=transitions.obs, action=transitions.action, reward=transitions.reward,
                discount=1.0 - terminal, next_obs=next_obs)
    flat = jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:]), rows)
    return flat, transitions.valid.reshape(-1)


class Losses(NamedTuple):
    """Brax's three SAC losses (brax/training/agents/sac/losses.py), in the order a gradient step
    takes them; each is reported as the metric `train/<name>_loss`."""

    alpha: Callable  # (log_alpha, policy_params, batch, rng)
    critic: Callable  # (q_params, policy_params, target_q, alpha, batch, rng)
    actor: Callable  # (policy_params, q_params, alpha, batch, rng)


LOSS_METRICS = {name: f"train/{name}_loss" for name in Losses._fields}


def make_losses(policy, q, config: SACConfig, target_entropy) -> Losses:
    """The three losses on a batch of replay rows."""

    def alpha_loss(log_alpha, policy_params, batch, rng):
        _, log_prob = sample_action(policy, policy_params, batch["obs"], rng)
        return jnp.mean(jnp.exp(log_alpha) * jax.lax.stop_gradient(-log_prob - target_entropy))

    def critic_loss(q_params, policy_params, target_q, alpha, batch, rng):
        next_action, next_log_prob = sample_action(policy, policy_params, batch["next_obs"], rng)
        next_v = jnp.min(q.apply(target_q, batch["next_obs"], next_action), axis=-1) - alpha * next_log_prob
        target = jax.lax.stop_gradient(batch["reward"] + config.gamma * batch["discount"] * next_v)
        return 0.5 * jnp.mean(jnp.square(q.apply(q_params, batch["obs"], batch["action"]) - target[:, None]))

    def actor_loss(policy_params, q_params, alpha, batch, rng):
        action, log_prob = sample_action(policy, policy_params, batch["obs"], rng)
        return jnp.mean(alpha * log_prob - jnp.min(q.apply(q_params, batch["obs"], action), axis=-1))

    return Losses(alpha=alpha_loss, critic=critic_loss, actor=actor_loss)


def make_algorithm(env, config: SACConfig, episode_length: int) -> Algorithm:
    obs_size, action_size = check_env(env)
    policy = SquashedGaussianPolicy(action_size, tuple(config.hidden_sizes), config.network_init, config.activation)
    q = TwinQ(tuple(config.hidden_sizes), config.network_init, config.activation)
    steps_per_update = gradient_steps_per_update(config, episode_length)
    capacity = replay_capacity(config, episode_length)
    optimizers = {"policy": optax.adam(config.learning_rate), "q": optax.adam(config.learning_rate),
                  "log_alpha": optax.adam(alpha_learning_rate(config))}
    losses = make_losses(policy, q, config, config.target_entropy_per_action_dim * action_size)

    def init(rng, sigma):  # sigma, the other methods' fixed scale, is ignored: SAC learns its own
        del sigma
        rng, policy_rng, q_rng = jax.random.split(rng, 3)
        obs, action = jnp.zeros((1, obs_size)), jnp.zeros((1, action_size))
        params = {"policy": policy.init(policy_rng, obs), "q": q.init(q_rng, obs, action),
                  "log_alpha": jnp.zeros((), jnp.float32)}  # alpha = 1, as Brax
        row = dict(obs=jnp.zeros(obs_size), action=jnp.zeros(action_size), reward=jnp.zeros(()),
                   discount=jnp.zeros(()), next_obs=jnp.zeros(obs_size))
        return SACTrainState(params=params, opt_state={k: opt.init(params[k]) for k, opt in optimizers.items()},
                             rng=rng, update_step=jnp.zeros((), jnp.int32),
                             target_q=params["q"], buffer=replay.init_buffer(row, capacity),
                             grad_steps=jnp.zeros((), jnp.int32))

    def act(state: SACTrainState):
        def act_fn(rng, env_state):
            action, log_prob = sample_action(policy, state.params["policy"], env_state.obs, rng)
            return action, log_prob, jnp.zeros(log_prob.shape)

        return act_fn

    def grad_step(buffer):
        def step(carry, rng):
            params, opt_state, target_q = carry
            sample_rng, alpha_rng, critic_rng, actor_rng = jax.random.split(rng, 4)
            batch = replay.sample(buffer, sample_rng, config.batch_size)
            alpha = jnp.exp(params["log_alpha"])
            l_alpha, g_alpha = jax.value_and_grad(losses.alpha)(params["log_alpha"], params["policy"], batch, alpha_rng)
            l_critic, g_q = jax.value_and_grad(losses.critic)(params["q"], params["policy"], target_q, alpha, batch,
                                                              critic_rng)
            l_actor, g_policy = jax.value_and_grad(losses.actor)(params["policy"], params["q"], alpha, batch, actor_rng)
            grads = {"policy": g_policy, "q": g_q, "log_alpha": g_alpha}
            new_params, new_opt_state = {}, {}
            for k, opt in optimizers.items():
                updates, new_opt_state[k] = opt.update(grads[k], opt_state[k], params[k])
                new_params[k] = optax.apply_updates(params[k], updates)
            target_q = jax.tree_util.tree_map(lambda t, p: (1.0 - config.tau) * t + config.tau * p,
                                              target_q, new_params["q"])
            values = Losses(alpha=l_alpha, critic=l_critic, actor=l_actor)._asdict()
            reported = {LOSS_METRICS[name]: v for name, v in values.items()}
            return (new_params, new_opt_state, target_q), dict(reported, **{"train/alpha": jnp.exp(new_params["log_alpha"])})

        return step

    def learn_step(state: SACTrainState, transitions, final_env_state, rng):
        buffer = replay.add(state.buffer, *replay_rows(transitions, final_env_state.obs))
        carry = (state.params, state.opt_state, state.target_q)

        def train():
            carry_out, reported = jax.lax.scan(grad_step(buffer), carry, jax.random.split(rng, steps_per_update))
            return carry_out, {k: v.mean() for k, v in reported.items()}

        def wait():  # buffer not ready: no step, losses reported as 0 (train/grad_steps shows it)
            zeros = {k: jnp.zeros((), jnp.float32) for k in LOSS_METRICS.values()}
            return carry, dict(zeros, **{"train/alpha": jnp.exp(state.params["log_alpha"])})

        ready = buffer.size >= config.min_replay  # vmapped over seeds, cond runs both branches and selects
        (params, opt_state, target_q), diagnostics = jax.lax.cond(ready, train, wait)
        grad_steps = state.grad_steps + ready.astype(jnp.int32) * steps_per_update
        diagnostics.update({"train/grad_steps": grad_steps, "train/replay_size": buffer.size})
        return state.replace(params=params, opt_state=opt_state, target_q=target_q, buffer=buffer,
                             grad_steps=grad_steps), diagnostics

    def policy_params(state: SACTrainState):
        return {"network": state.params["policy"]}

    def make_policy(params, deterministic: bool):
        def act(obs, rng):
            if deterministic:
                return policy.apply(params["network"], obs)
            return sample_action(policy, params["network"], obs, rng)[0]

        return act

    def numpy_layers(params):
        layers = mlp_layers(params["network"]["params"]["torso"])
        w, b = layers[-1]  # SquashedGaussianPolicy.gaussian: the first half of the outputs is the mean
        layers[-1] = (w[:, : w.shape[1] // 2], b[: b.shape[0] // 2])
        return NumpyLayers(layers, config.activation, squash=True)

    return assemble_algorithm(env, init, policy, act, learn_step, config.episodes_per_update, episode_length,
                              config.action_bound, True, policy_params, make_policy, numpy_layers)
