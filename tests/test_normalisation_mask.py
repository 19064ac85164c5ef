"""The per-episode return normalisation (the ablation `return_normalisation='per_episode'`) as
the trainers apply it: its mean and std run over the steps the estimate sums, never over steps
after the episode ended (padding) or past HTRON's geometric horizon (weight 0)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from toy_envs import PointGoalEnv

from htron_jax import Transition, get_distribution, make_config, make_trainer

T, N, GAMMA = 8, 2, 0.5  # gamma 0.5: HTRON's horizon is short (mean ~2.4 steps), so some steps weigh 0
VALID = np.ones((T, N), np.float32)
VALID[5:, 1] = 0.0  # episode 1 ended after 5 steps: 3 padded steps


def hand_made_batch(seed=0):
    rng = np.random.default_rng(seed)
    f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    zero = f32(np.zeros((T, N)))
    return Transition(obs=f32(rng.normal(size=(T, N, 2))), action=f32(rng.normal(size=(T, N, 2))),
                      reward=f32(rng.normal(size=(T, N)) * VALID), done=zero, truncated=zero, valid=f32(VALID),
                      log_prob=zero, value=zero, metrics={})


def expected_surrogate(trainer, state, batch, weights):
    """-mean_n sum_t log pi(a_t | s_t) z_t, z the weighted reward-to-go standardised (numpy) over
    the steps with valid > 0 and weight > 0 of its own episode, 0 on the others."""
    mean = trainer.policy_network.apply(state.params["policy"], batch.obs)
    log_prob = np.asarray(get_distribution(trainer.config.distribution).log_prob(batch.action, mean, state.sigma))
    rtg = np.cumsum((weights * np.asarray(batch.reward))[::-1], axis=0)[::-1]
    z = np.zeros((T, N))
    for n in range(N):
        keep = (VALID[:, n] > 0) & (weights[:, n] > 0)
        z[keep, n] = (rtg[keep, n] - rtg[keep, n].mean()) / (rtg[keep, n].std() + 1e-8)
    return -np.mean(np.sum(log_prob * z, axis=0))


@pytest.mark.parametrize("method", ["reinforce", "htron"])
def test_per_episode_normalisation_counts_only_the_summed_steps(method):
    """Reinforce (w_t = gamma^t > 0): the padded steps stay out; HTRON (w_t = gamma^(t/2) 1{t <= T_k}):
    the steps past the drawn horizon stay out too. The surrogate the update reports is the closed form."""
    config = make_config(method, gamma=GAMMA, episodes_per_update=N, hidden_sizes=(8,),
                         return_normalisation="per_episode")
    trainer = make_trainer(PointGoalEnv(), config, episode_length=T)
    batch = hand_made_batch()
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0), 0.5)
    _, metrics = jax.jit(lambda s, b: trainer.algorithm.learn(s, b, None))(state, batch)
    t = np.arange(T)[:, None]
    if method == "htron":
        horizon = np.asarray(metrics["train/horizon"])
        assert horizon[0] < T - 2, horizon  # this seed's draw leaves weight-0 steps in the full episode
        weights = np.where(t <= horizon[None], GAMMA ** (t / 2), 0.0) * VALID
    else:
        weights = np.broadcast_to(GAMMA ** t, (T, N)).astype(float)
    expected = expected_surrogate(trainer, state, batch, weights)
    np.testing.assert_allclose(np.asarray(metrics["train/surrogate"])[0], expected, rtol=1e-4, atol=1e-5)
