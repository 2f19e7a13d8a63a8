"""Reward recovery by grid MaxEnt IRL on 10 x 10 grids with 200-1000 demonstrations from uniformly random starts.

Two kinds of demonstrator, because they answer two questions:

* a **soft-optimal** demonstrator (the MaxEnt model's own: the time-varying soft policy of
  3 x the true reward) checks that the learner is consistent: the recovered cell reward
  has Pearson correlation >= 0.9 with the true one (over all cells; cell rewards only);
* the paper's **hard-optimal** expert (Sec. IV.B; optimal for the true reward at
  gamma = 0.9, random among tied actions) is not a MaxEnt demonstrator. Its reward is
  recovered as a policy: the recovered reward's optimal policy loses almost no true
  value (EVD) and takes optimal actions almost everywhere. The cell correlation stays
  near 0.75 (0.66-0.79 over seeds 0-4; about 0.8 even with exact expert visitation):
  the learner marks the cells next to the goal, which the hovering expert never
  enters, as worse than other empty cells, and scattered cells that no expert seeks
  are not identifiable. The test holds that correlation to a regression floor only.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acganirl.grid import (ExpertConfig, MaxEntGridConfig, RewardMapConfig, cell_features, expert_trajectories,
                           generate_reward_map, make_grid_mdp, recovery_metrics, reward_correlation,
                           soft_value_iteration, train_maxent)

SIZE = 10


def _soft_optimal_demos(mdp, reward, n, length, seed):
    """Sample the soft-optimal time-varying policy of ``reward`` from uniformly random start cells."""
    policy = soft_value_iteration(mdp, reward, length).policy  # [L-1, A, S]
    key_start, key_walk = jax.random.split(jax.random.PRNGKey(seed))

    def step(states, inputs):
        pi, key = inputs
        actions = jax.random.categorical(key, jnp.log(pi[:, states].T))
        return mdp.next_state[states, actions], states

    starts = jax.random.randint(key_start, (n,), 0, mdp.n_states)
    last, states = jax.lax.scan(step, starts, (policy, jax.random.split(key_walk, length - 1)))
    return jnp.concatenate([states, last[None]]).T


@pytest.fixture(scope="module")
def grid():
    reward_map = generate_reward_map(RewardMapConfig(size=SIZE, seed=0))
    return make_grid_mdp(SIZE), reward_map


@pytest.mark.parametrize("reward_model", ["tabular", "conv"])
def test_recovers_the_reward_of_a_soft_optimal_demonstrator(grid, reward_model):
    mdp, reward_map = grid
    demos = _soft_optimal_demos(mdp, 3.0 * jnp.asarray(reward_map.flat), n=1000, length=50, seed=0)
    result = train_maxent(mdp, demos, MaxEntGridConfig(reward_model=reward_model), features=cell_features(reward_map))
    assert reward_correlation(result.cell_reward, reward_map.flat) >= 0.9
    assert float(result.log_likelihood[-1]) > float(result.log_likelihood[0])


def test_recovers_the_paper_experts_policy_from_200_trajectories(grid):
    mdp, reward_map = grid
    demos = expert_trajectories(mdp, reward_map.flat, ExpertConfig(n_trajectories=200, length=50, seed=0))
    result = train_maxent(mdp, demos.states, MaxEntGridConfig())
    metrics = recovery_metrics(mdp, reward_map.flat, result.cell_reward)
    assert metrics["expected_value_difference"] < 0.1  # of V* ~ 5 on average over cells
    assert metrics["greedy_agreement"] >= 0.9
    assert metrics["reward_correlation"] >= 0.6  # regression floor; see the module docstring
    goal = reward_map.cells.reshape(-1) == 1
    assert float(np.asarray(result.cell_reward)[goal].mean()) > float(np.asarray(result.cell_reward)[~goal].mean()) + 1
