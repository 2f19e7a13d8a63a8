"""How well a recovered cell reward matches the true one on the grid.

* ``reward_correlation``: Pearson correlation of the recovered and the true reward over
  the S cells (cell rewards only; the known move penalty is left out). Rewards are
  identifiable only up to a shift (every trajectory visits L cells) and shaping, and
  Pearson ignores shift and scale.
* ``expected_value_difference`` (EVD): with pi_rec greedy on Q* of the recovered reward
  (hard-max planning, infinite horizon, the known move penalty included),
  EVD = sum_s mu(s) [V*_true(s) - V^{pi_rec}_true(s)] >= 0, both values under the
  **true** reward; mu is uniform over all cells unless a start distribution is given.
* ``greedy_agreement``: the fraction of cells where pi_rec's action is optimal under
  the true reward (within ``tolerance`` of max_a Q*_true, so ties count as agreement).
* ``trajectory_returns``: the undiscounted true return of state sequences, each of the
  L cells paying its reward once and each bump (a step that stays put: there is no
  "stay" move) the penalty -1, as in :mod:`acganirl.grid.mdp`; it compares virtual
  experts with the demonstrations.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from acganirl.grid.mdp import OFF_GRID_PENALTY, GridMDP
from acganirl.grid.planning import greedy_actions, optimal_q_values, policy_values


def reward_correlation(recovered, true) -> float:
    """Pearson correlation over cells of two [S] rewards."""
    return float(np.corrcoef(np.asarray(recovered, np.float64), np.asarray(true, np.float64))[0, 1])


def expected_value_difference(mdp: GridMDP, true_reward, recovered_reward, start_distribution=None) -> float:
    """sum_s mu(s) [V*_true(s) - V^{pi_rec}_true(s)], mu uniform when None (module docstring)."""
    true_reward = jnp.asarray(true_reward, jnp.float32)
    best = optimal_q_values(mdp, true_reward).max(axis=1)
    recovered_policy = greedy_actions(optimal_q_values(mdp, jnp.asarray(recovered_reward, jnp.float32)))
    achieved = policy_values(mdp, true_reward, recovered_policy)
    mu = jnp.full(mdp.n_states, 1.0 / mdp.n_states) if start_distribution is None else jnp.asarray(start_distribution)
    return float(jnp.sum(mu * (best - achieved)))


def greedy_agreement(mdp: GridMDP, true_reward, recovered_reward, tolerance: float = 1e-4) -> float:
    """Fraction of cells where the recovered reward's greedy action is optimal under the true reward."""
    q_true = optimal_q_values(mdp, jnp.asarray(true_reward, jnp.float32))
    actions = greedy_actions(optimal_q_values(mdp, jnp.asarray(recovered_reward, jnp.float32)))
    chosen = q_true[jnp.arange(mdp.n_states), actions]
    return float(jnp.mean(chosen >= q_true.max(axis=1) - tolerance))


def trajectory_returns(cell_reward, states) -> np.ndarray:
    """[n] undiscounted true returns of state sequences [n, L]: cell rewards plus -1 per bump (module docstring)."""
    states = np.asarray(states, np.int64)
    bumps = (states[:, 1:] == states[:, :-1]).sum(axis=1)
    return np.asarray(cell_reward, np.float64)[states].sum(axis=1) + OFF_GRID_PENALTY * bumps


def recovery_metrics(mdp: GridMDP, true_reward, recovered_reward, start_distribution=None) -> dict[str, float]:
    """All three metrics, named as in the module docstring."""
    return {
        "reward_correlation": reward_correlation(recovered_reward, true_reward),
        "expected_value_difference": expected_value_difference(mdp, true_reward, recovered_reward, start_distribution),
        "greedy_agreement": greedy_agreement(mdp, true_reward, recovered_reward),
    }
