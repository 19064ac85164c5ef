"""HTRON: Heavy-Tailed Reinforce for Outdoor Navigation (Algorithm 1 of the paper).

Per update k:
  1. collect one trajectory with the Cauchy policy (Eq. 6), actions projected onto
     ||a||_inf <= delta before the env sees them (rollout.collect_episodes);
  2. estimate the policy gradient with Eq. (7), a random geometric horizon T_k making it
     unbiased for the discounted objective, and clip it per coordinate, ||g||_inf <= phi;
  3. take an Adam step (Eq. 8) in the ascent direction.
With `num_envs` > 1 the Eq. (7) estimates of the trajectories are averaged.
"""

import jax
import jax.numpy as jnp
import optax
from flax import struct

from htron_jax import config_checks
from htron_jax.distributions import get_distribution
from htron_jax.networks import DEFAULT_HIDDEN_SIZES, make_policy_network
from htron_jax.rollout import check_env, collect_episodes, episode_metrics, make_policy_fn
from htron_jax.train_state import Algorithm, TrainState, fresh_train_state


@struct.dataclass
class HTRONConfig:
    """HTRON hyperparameters. The paper gives no numbers except sigma (0.25, passed to init) and
    300-step episodes; the rest are common defaults."""

    learning_rate: float = 1e-3  # eta, Adam step size (Eq. 8)
    gamma: float = 0.99  # discount; T_k ~ Geom(1 - sqrt(gamma))
    grad_clip: float = 1.0  # phi: per-coordinate clip ||grad J||_inf <= phi
    action_bound: float = 1.0  # delta: actions projected onto ||a||_inf <= delta
    adam_b1: float = 0.9  # beta_1
    adam_b2: float = 0.999  # beta_2
    adam_eps: float = 1e-8  # epsilon
    num_envs: int = struct.field(pytree_node=False, default=1)  # trajectories per update (paper: 1)
    episode_length: int = struct.field(pytree_node=False, default=300)  # steps per episode (paper: 300)
    num_updates: int = struct.field(pytree_node=False, default=100)  # updates in make_train's run
    hidden_sizes: tuple = struct.field(pytree_node=False, default=DEFAULT_HIDDEN_SIZES)
    distribution: str = struct.field(pytree_node=False, default="cauchy")  # 'gaussian' = ablation

    def validate(self):
        config_checks.check_common(self)
        config_checks.check_positive("grad_clip", self.grad_clip)
        config_checks.check_adam(self)
        return self


def sample_horizon(rng, gamma, num_envs: int, episode_length: int):
    """T_k ~ Geom(1 - gamma^(1/2)), one per trajectory, capped at episode_length - 1.

    T_k counts FAILURES before the first success, support {0, 1, 2, ...}, so
    P(T_k >= t) = gamma^(t/2) and E[T_k + 1] = 1 / (1 - sqrt(gamma)) terms are summed in Eq. (7).
    That tail probability is what makes Eq. (7) unbiased: E[1{t <= T_k}] gamma^(t/2) = gamma^t.
    Capping at the last step of the episode leaves it unbiased for the episode_length-step
    discounted return (P(min(T_k, L-1) >= t) = gamma^(t/2) for every t <= L-1).
    """
    trials = jax.random.geometric(rng, 1.0 - jnp.sqrt(gamma), (num_envs,))  # support {1, 2, ...}
    return jnp.minimum(trials - 1, episode_length - 1)


def horizon_weights(horizon, gamma, episode_length: int):
    """w_t = gamma^(t/2) * 1{t <= T_k}, shape [episode_length, num_envs]."""
    t = jnp.arange(episode_length, dtype=jnp.float32)[:, None]
    return jnp.where(t <= horizon[None, :], jnp.power(gamma, t / 2.0), 0.0)


# Eq. (7)
def htron_surrogate(log_probs, rewards, weights):
    """A loss whose gradient is MINUS the Eq. (7) estimate, averaged over trajectories.

    Eq. (7): sum_{t <= T_k} gamma^(t/2) r_t sum_{tau <= t} grad log pi(a_tau | s_tau)
           = sum_tau grad log pi(a_tau | s_tau) * sum_{t >= tau} w_t r_t      (swap the sums)
    with w_t = gamma^(t/2) 1{t <= T_k} (horizon_weights times the valid mask), so it is the
    log-probs times a reverse cumulative sum. All inputs are [T, num_envs]; log_probs carry the
    gradient, the other two are data.
    """
    weighted_reward_to_go = jax.lax.cumsum(weights * rewards, axis=0, reverse=True)
    per_trajectory = jnp.sum(log_probs * jax.lax.stop_gradient(weighted_reward_to_go), axis=0)
    return -jnp.mean(per_trajectory)


# Eq. (8) with Algorithm 1 step 3's clip
def clipped_adam(learning_rate, grad_clip, b1, b2, eps):
    """Clip each gradient coordinate to [-phi, phi], then Adam.

    optax minimises, so the surrogate above is the NEGATED objective: this is ascent on J.
    optax.adam is the bias-corrected Adam of Kingma & Ba (as in the PyTorch Adam the paper used);
    Eq. (8) is written without the bias correction.
    """
    return optax.chain(optax.clip(grad_clip), optax.adam(learning_rate, b1=b1, b2=b2, eps=eps))


def make_algorithm(env, config: HTRONConfig) -> Algorithm:
    config.validate()
    obs_size, action_size = check_env(env)
    distribution = get_distribution(config.distribution)
    policy = make_policy_network(action_size, config.hidden_sizes)
    num_envs, episode_length = config.num_envs, config.episode_length

    def optimizer():
        return clipped_adam(config.learning_rate, config.grad_clip, config.adam_b1, config.adam_b2, config.adam_eps)

    def init(rng, sigma):
        rng, init_rng = jax.random.split(rng)
        params = {"policy": policy.init(init_rng, jnp.zeros((1, obs_size)))}
        return fresh_train_state(params, optimizer(), sigma, rng)

    def update(state: TrainState):
        rng, rollout_rng, horizon_rng = jax.random.split(state.rng, 3)
        policy_fn = make_policy_fn(policy, distribution, state.params["policy"], state.sigma)
        transitions, final_env_state = collect_episodes(
            env, policy_fn, rollout_rng, num_envs, episode_length, config.action_bound
        )
        horizon = sample_horizon(horizon_rng, config.gamma, num_envs, episode_length)
        weights = horizon_weights(horizon, config.gamma, episode_length) * transitions.valid

        def loss_fn(params):
            mean = policy.apply(params["policy"], transitions.obs)
            log_probs = distribution.log_prob(transitions.action, mean, state.sigma)
            return htron_surrogate(log_probs, transitions.reward, weights)

        loss, grads = jax.value_and_grad(loss_fn)(state.params)
        updates, opt_state = optimizer().update(grads, state.opt_state, state.params)
        params = optax.apply_updates(state.params, updates)

        metrics = episode_metrics(transitions, final_env_state)
        metrics["train/horizon"] = horizon.astype(jnp.float32)
        metrics["train/surrogate"] = jnp.full((num_envs,), loss)
        grad_inf_norm = optax.tree_utils.tree_max(jax.tree_util.tree_map(jnp.abs, grads))  # before the phi clip
        metrics["train/grad_inf_norm"] = jnp.full((num_envs,), grad_inf_norm)
        new_state = state.replace(params=params, opt_state=opt_state, rng=rng, update_step=state.update_step + 1)
        return new_state, metrics

    return Algorithm(init=init, update=update, policy_network=policy)
