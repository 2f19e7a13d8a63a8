"""Eq. 24's importance weights and reward gradient on tiny inputs against float64 hand computations."""

import jax
import jax.numpy as jnp
import numpy as np

from acganirl.irl import effective_sample_size, importance_weights, maxent_surrogate


def test_weights_sum_to_one_and_match_hand_computation():
    r = np.array([0.5, -1.0, 2.0, 0.0])
    log_pi = np.array([-1.0, -0.5, -3.0, -2.0])
    w = np.asarray(importance_weights(jnp.asarray(r, jnp.float32), jnp.asarray(log_pi, jnp.float32)), np.float64)
    raw = np.exp(r) / np.exp(log_pi)  # eq. 24: w_j = exp(r_j) / pi_j
    np.testing.assert_allclose(w, raw / raw.sum(), rtol=1e-6)
    assert abs(w.sum() - 1.0) < 1e-6


def test_weights_stay_finite_for_huge_rewards():
    r = jnp.array([1e4, 1e4 - 1.0, -1e4], jnp.float32)
    w = np.asarray(importance_weights(r, jnp.zeros(3)))
    assert np.all(np.isfinite(w)) and abs(w.sum() - 1) < 1e-6
    np.testing.assert_allclose(w[:2], [1 / (1 + np.exp(-1)), np.exp(-1) / (1 + np.exp(-1))], rtol=1e-5)
    assert w[2] == 0.0


def test_effective_sample_size_bounds():
    assert float(effective_sample_size(jnp.full(8, 1 / 8))) == 8.0
    assert float(effective_sample_size(jnp.array([1.0, 0.0, 0.0]))) == 1.0


def test_reward_gradient_is_expert_mean_minus_weighted_sample_mean():
    """With a linear reward r(x) = theta . x, grad = mean x_expert - sum_j w_j x_j exactly."""
    rng = np.random.default_rng(0)
    x_expert, x_sample = rng.normal(size=(5, 3)), rng.normal(size=(7, 3))
    log_pi = rng.normal(size=7)
    theta = rng.normal(size=3)

    def surrogate(t):
        return maxent_surrogate(jnp.asarray(x_expert, jnp.float32) @ t, jnp.asarray(x_sample, jnp.float32) @ t,
                                jnp.asarray(log_pi, jnp.float32))

    grad = np.asarray(jax.grad(surrogate)(jnp.asarray(theta, jnp.float32)), np.float64)
    logits = x_sample @ theta - log_pi
    w = np.exp(logits - logits.max())
    w /= w.sum()
    np.testing.assert_allclose(grad, x_expert.mean(0) - w @ x_sample, rtol=1e-5, atol=1e-6)
