"""Soft value iteration, visitation and the MaxEnt gradient against float64 hand computations on tiny grids."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acganirl.errors import UserError
from acganirl.grid import (MaxEntGridConfig, demo_counts, demo_visitation, expected_counts, make_grid_mdp,
                           make_maxent_trainer, maxent_gradient, maxent_log_likelihood, rollout,
                           soft_value_iteration, state_visitation, train_maxent)

# 2 x 2 grid, states (0, 0) (0, 1) (1, 0) (1, 1) = 0 1 2 3; actions up, down, left, right
NEXT_2X2 = np.array([[0, 2, 0, 1], [1, 3, 0, 1], [0, 2, 2, 3], [1, 3, 2, 3]])
BUMP_2X2 = NEXT_2X2 == np.arange(4)[:, None]


def _hand_soft_vi(r, gamma, horizon):
    """V_{L-1} = r; Q_t(s, a) = r(s) - [a bumps] + gamma V_{t+1}(next(s, a)); V_t = log sum_a exp Q_t."""
    values = [r]
    policies = []
    for _ in range(horizon - 1):
        q = r[:, None] - 1.0 * BUMP_2X2 + gamma * values[0][NEXT_2X2]
        v = np.log(np.exp(q).sum(axis=1))
        values.insert(0, v)
        policies.insert(0, np.exp(q - v[:, None]))  # [S, A]
    return np.array(values), np.array(policies)


def _random_demos(mdp, n, length, seed):
    key_start, key_walk = jax.random.split(jax.random.PRNGKey(seed))
    starts = jax.random.randint(key_start, (n,), 0, mdp.n_states)
    return rollout(mdp, jnp.zeros((mdp.n_states, 4)), starts, length, key_walk).states


def test_soft_values_and_visitation_match_hand_computation_on_2x2():
    r = np.array([0.3, -0.2, 1.0, 0.5])
    d0 = np.array([0.5, 0.0, 0.25, 0.25])
    with jax.enable_x64(True):
        mdp = make_grid_mdp(2)
        np.testing.assert_array_equal(np.asarray(mdp.next_state), NEXT_2X2)
        soft = soft_value_iteration(mdp, jnp.asarray(r), 3)
        visits = state_visitation(mdp, soft.policy, jnp.asarray(d0))
        assert soft.values.dtype == jnp.float64
        values, policies = _hand_soft_vi(r, 0.9, 3)
        np.testing.assert_allclose(np.asarray(soft.values), values, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(np.asarray(soft.policy).transpose(0, 2, 1), policies, rtol=1e-12, atol=1e-6)
        # d_1(s') = sum_{s, a: next(s, a) = s'} d_0(s) pi_0(a | s), and d_2 likewise from d_1 and pi_1
        d = [d0]
        for pi in policies:
            flow = d[-1][:, None] * pi
            d.append(np.array([flow[NEXT_2X2 == s].sum() for s in range(4)]))
        np.testing.assert_allclose(np.asarray(visits), np.array(d), atol=1e-6)
        # V_0 by the closed form for horizon 2 from the cell (0, 0): r + log sum_a exp(-bump + 0.9 r(next))
        v0_h2 = 0.3 + np.log(2 * np.exp(-1 + 0.9 * 0.3) + np.exp(0.9 * 1.0) + np.exp(0.9 * -0.2))
        np.testing.assert_allclose(float(soft_value_iteration(mdp, jnp.asarray(r), 2).values[0, 0]), v0_h2, atol=1e-6)


def test_policy_rows_sum_to_one_and_visitation_sums_to_horizon():
    mdp = make_grid_mdp(5)
    reward = 3.0 * jax.random.normal(jax.random.PRNGKey(0), (mdp.n_states,))
    soft = soft_value_iteration(mdp, reward, 12)
    assert soft.policy.shape == (11, 4, 25)
    np.testing.assert_allclose(np.asarray(soft.policy.sum(axis=1)), 1.0, atol=1e-6)
    demos = _random_demos(mdp, 7, 12, seed=1)
    weights = jnp.arange(1.0, 8.0)
    demo = demo_visitation(demos, mdp.n_states, weights)
    expected = state_visitation(mdp, soft.policy, demo[0])
    np.testing.assert_allclose(np.asarray(expected.sum(axis=1)), 1.0, atol=1e-5)
    assert float(expected.sum()) == pytest.approx(12, rel=1e-5) and float(demo.sum()) == pytest.approx(12, rel=1e-6)
    np.testing.assert_allclose(np.asarray(expected_counts(mdp, soft.policy, demo[0])), np.asarray(expected.sum(0)),
                               rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("discount, weighting", [(1.0, "uniform"), (0.9, "discounted")])
def test_gradient_is_demo_minus_expected_visitation_by_finite_differences(discount, weighting):
    """Both exact cases of soft_planning's docstring: Ziebart's counts at gamma = 1, gamma^t-weighted counts else."""
    with jax.enable_x64(True):
        mdp = make_grid_mdp(3, discount=discount)
        demos = _random_demos(mdp, 5, 4, seed=2)
        weights = jnp.array([1.0, 2.0, 0.5, 1.0, 3.0])
        reward = jax.random.normal(jax.random.PRNGKey(3), (mdp.n_states,), jnp.float64)

        def log_lik(r):
            return float(maxent_log_likelihood(mdp, r, demos, weights, weighting))

        eps = 1e-5
        fd = np.array([(log_lik(reward + eps * e) - log_lik(reward - eps * e)) / (2 * eps) for e in jnp.eye(9)])
        analytic = np.asarray(maxent_gradient(mdp, reward, demos, weights, weighting))
        np.testing.assert_allclose(analytic, fd, atol=1e-7)
        np.testing.assert_allclose(analytic, jax.grad(maxent_log_likelihood, argnums=1)(
            mdp, reward, demos, weights, weighting), atol=1e-10)
        assert float(demo_counts(mdp, demos, weights, weighting).sum()) == pytest.approx(
            sum(discount**t for t in range(4)))


def test_uniform_counts_with_discount_are_moment_matching_not_a_gradient():
    """The documented caveat: at gamma < 1, Ziebart's counts differ from the likelihood's gradient."""
    with jax.enable_x64(True):
        mdp = make_grid_mdp(3, discount=0.9)
        demos = _random_demos(mdp, 5, 4, seed=2)
        reward = jax.random.normal(jax.random.PRNGKey(3), (mdp.n_states,), jnp.float64)
        exact = jax.grad(maxent_log_likelihood, argnums=1)(mdp, reward, demos, None, "uniform")
        assert float(jnp.abs(maxent_gradient(mdp, reward, demos, None, "uniform") - exact).max()) > 1e-3


def test_trajectory_weights_act_as_repetition():
    mdp = make_grid_mdp(4)
    demos = _random_demos(mdp, 3, 6, seed=4)
    reward = jax.random.normal(jax.random.PRNGKey(5), (mdp.n_states,))
    weighted = maxent_gradient(mdp, reward, demos, jnp.array([2.0, 1.0, 1.0]))
    repeated = maxent_gradient(mdp, reward, jnp.concatenate([demos, demos[:1]]))
    np.testing.assert_allclose(np.asarray(weighted), np.asarray(repeated), atol=1e-5)


def test_trainer_takes_one_step_along_the_gradient_and_compiles_once():
    mdp = make_grid_mdp(4)
    demos = _random_demos(mdp, 6, 5, seed=6)
    train = make_maxent_trainer(mdp, MaxEntGridConfig(iterations=1, learning_rate=0.1))
    result = train(demos)
    # Adam's first step from zero moves every cell by lr * sign(gradient)
    gradient = np.asarray(maxent_gradient(mdp, jnp.zeros(mdp.n_states), demos))
    moved = np.abs(gradient) > 1e-6
    np.testing.assert_allclose(np.asarray(result.cell_reward)[moved], 0.1 * np.sign(gradient[moved]), rtol=1e-4)
    assert result.log_likelihood.shape == (1,) and result.visitation_gap.shape == (1,)
    train(_random_demos(mdp, 6, 5, seed=7))
    assert train._cache_size() == 1


def test_trainer_rejects_bad_demonstrations():
    mdp = make_grid_mdp(3)
    for bad in [np.zeros((2, 1), int), np.full((2, 3), 9), np.zeros((2, 3)), np.zeros(4, int)]:
        with pytest.raises(UserError):
            train_maxent(mdp, bad, MaxEntGridConfig(iterations=1))
    with pytest.raises(UserError, match="weights"):
        train_maxent(mdp, np.zeros((2, 3), int), MaxEntGridConfig(iterations=1), weights=[1.0, -1.0])
    with pytest.raises(UserError, match="conv"):
        train_maxent(mdp, np.zeros((2, 3), int), MaxEntGridConfig(reward_model="conv", iterations=1))
