"""Eq. 24's importance weights and reward gradient on tiny inputs against float64 hand computations."""

import jax
import jax.numpy as jnp
import numpy as np

from acganirl.irl import effective_sample_size, importance_weights, maxent_discriminator_loss, maxent_surrogate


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


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


def test_discriminator_loss_is_the_cross_entropy_of_r_minus_log_q():
    r_e, lq_e = np.array([1.0, -0.5]), np.array([-2.0, 0.3])
    r_s, lq_s = np.array([0.2, 3.0, -1.0]), np.array([0.5, 1.0, -0.2])
    loss = float(maxent_discriminator_loss(*(jnp.asarray(v, jnp.float32) for v in (r_e, lq_e, r_s, lq_s))))
    expected = -np.mean(np.log(_sigmoid(r_e - lq_e))) - np.mean(np.log(1 - _sigmoid(r_s - lq_s)))
    np.testing.assert_allclose(loss, expected, rtol=1e-6)
    big = maxent_discriminator_loss(jnp.array([1e4]), jnp.zeros(1), jnp.array([-1e4]), jnp.zeros(1))
    assert np.isfinite(float(big)) and float(big) < 1e-6


def test_discriminator_gradient_is_eq_24_under_the_mixture_proposal():
    """Finn et al. 2016: at the optimal bias (log Z), -grad of the cross-entropy of sigmoid(r - log q) equals

    mean_D grad r - sum_j w_j grad r(x_j) over demonstrations and samples together, with self-normalised
    weights w_j ~ exp(r_j) / ((exp(r_j) + q_j) / 2), i.e. eq. 24 with the proposal (p_phi + q) / 2.
    """
    rng = np.random.default_rng(1)
    n = 6
    x_e, x_s = rng.normal(0.5, 1.0, (n, 3)), rng.normal(-0.5, 1.0, (n, 3))
    lq_e, lq_s = rng.normal(-1.0, 0.5, n), rng.normal(0.0, 0.5, n)
    theta = rng.normal(size=3)

    def dbias(b):  # d loss / d bias of r = x . theta + b
        return -np.mean(1 - _sigmoid(x_e @ theta + b - lq_e)) + np.mean(_sigmoid(x_s @ theta + b - lq_s))

    lo, hi = -30.0, 30.0  # dbias increases with b: bisect to its root
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if dbias(mid) < 0 else (lo, mid)
    b = (lo + hi) / 2

    def neg_loss(t):
        r_e = jnp.asarray(x_e, jnp.float32) @ t + b
        r_s = jnp.asarray(x_s, jnp.float32) @ t + b
        return -maxent_discriminator_loss(r_e, jnp.asarray(lq_e, jnp.float32), r_s, jnp.asarray(lq_s, jnp.float32))

    grad = np.asarray(jax.grad(neg_loss)(jnp.asarray(theta, jnp.float32)), np.float64)
    x_all, lq_all = np.concatenate([x_e, x_s]), np.concatenate([lq_e, lq_s])
    r_all = x_all @ theta + b
    w = np.exp(r_all) / (0.5 * (np.exp(r_all) + np.exp(lq_all)))
    np.testing.assert_allclose(w.mean(), 1.0, rtol=1e-6)  # at the optimal log Z the weights already normalise
    np.testing.assert_allclose(grad, x_e.mean(0) - (w / w.sum()) @ x_all, rtol=1e-4, atol=1e-5)
