"""Finite-horizon soft value iteration, state visitation and the MaxEnt reward gradient on the grid.

MaxEnt IRL with known dynamics (Ziebart et al. 2008; Wulfmeier et al. 2015 for a
deep reward), the exact counterpart of the paper's sample-based eqs. 21-24. For a
demonstration of L cells s_0 .. s_{L-1} (L - 1 moves) and a cell reward r [S], with
the reward convention of :mod:`acganirl.grid.mdp`:

Soft (log-space) value iteration, backwards in time, gamma = ``mdp.discount``::

    V_{L-1}(s) = r(s)                                             (the last cell pays, no move)
    Q_t(s, a)  = r(s) + move_penalty(s, a) + gamma * V_{t+1}(next_state(s, a))
    V_t(s)     = log sum_a exp Q_t(s, a),    log pi_t(a | s) = Q_t(s, a) - V_t(s),   t = L-2 .. 0

Expected visitation, forwards from the demonstrations' empirical start distribution d_0::

    d_{t+1}(s') = sum_{s, a: next_state(s, a) = s'} d_t(s) pi_t(a | s)

Each d_t is a distribution, so the visitation sums to L, as the demonstrations'
per-step empirical distributions (D_t, weighted per trajectory) do.

Log-likelihood of a state sequence, with time weights w_t::

    log p(tau) = sum_{t=0}^{L-2} w_t log p_t(s_{t+1} | s_t),   p_t(s' | s) = sum_{a: next_state(s, a) = s'} pi_t(a | s)

(two actions reach the same cell only by bumping into a corner, and then have equal Q).
Its gradient in r is ``sum_t w_t (D_t - d_t)``: demonstration minus expected visitation.
This is **exact** for ``weighting="discounted"`` (w_t = gamma^t; the discounted causal
likelihood, since sum_t gamma^t log pi_t(a_t|s_t) telescopes to sum_t gamma^t r(s_t) - V_0(s_0)
plus terms free of r) and for ``weighting="uniform"`` (w_t = 1, Ziebart's counts) when
gamma = 1. With ``"uniform"`` and gamma < 1 it is the usual moment-matching direction
(Wulfmeier et al.): its fixed points match the demonstrations' state counts.
"""

from __future__ import annotations

from functools import partial
from typing import Literal

import jax
import jax.numpy as jnp

from acganirl.grid.mdp import GridMDP, transition_rewards

VisitationWeighting = Literal["uniform", "discounted"]


def _logsumexp_actions(q):
    """log sum_a exp q[:, a] over 4 actions, written out (faster than jax.nn.logsumexp on tiny axes)."""
    top = jnp.max(q, axis=1)
    return top + jnp.log(jnp.sum(jnp.exp(q - top[:, None]), axis=1))


@partial(jax.jit, static_argnames=("horizon", "unroll"))
def soft_value_iteration(mdp: GridMDP, cell_reward, horizon: int, unroll: int = 1):
    """Time-varying soft-optimal policy of an L-cell horizon (module docstring).

    Returns ``log_policy`` [L-1, S, A] (log pi_t(a|s), t = 0 .. L-2; each row's
    exponentials sum to one) and ``values`` [L, S] (V_t, t = 0 .. L-1).
    """
    rewards = transition_rewards(mdp, cell_reward)

    def backup(v_next, _):
        q = rewards + mdp.discount * v_next[mdp.next_state]
        v = _logsumexp_actions(q)
        return v, (q - v[:, None], v_next)

    v0, (log_policy, later_values) = jax.lax.scan(backup, cell_reward, None, length=horizon - 1,
                                                  reverse=True, unroll=unroll)
    return log_policy, jnp.concatenate([v0[None], later_values])


@partial(jax.jit, static_argnames=("unroll",))
def state_visitation(mdp: GridMDP, log_policy, start_distribution, unroll: int = 1):
    """Per-step state distributions d_t [L, S] of the policy from ``start_distribution`` [S]; sums to L."""

    def propagate(d, log_pi):
        flow = d[:, None] * jnp.exp(log_pi)
        return jnp.zeros_like(d).at[mdp.next_state].add(flow), d

    last, earlier = jax.lax.scan(propagate, start_distribution, log_policy, unroll=unroll)
    return jnp.concatenate([earlier, last[None]])


def normalized_weights(n_trajectories: int, weights=None):
    """Per-trajectory weights scaled to sum to one (uniform when None)."""
    if weights is None:
        return jnp.full(n_trajectories, 1.0 / n_trajectories)
    weights = jnp.asarray(weights, jnp.float32)
    return weights / weights.sum()


def demo_visitation(trajectories, n_states: int, weights=None):
    """Weighted per-step empirical state distributions D_t [L, S] of ``trajectories`` [n, L]; sums to L."""
    n, length = trajectories.shape
    w = normalized_weights(n, weights)
    steps = jnp.broadcast_to(jnp.arange(length), (n, length))
    return jnp.zeros((length, n_states), w.dtype).at[steps, trajectories].add(jnp.broadcast_to(w[:, None], (n, length)))


def time_weights(mdp: GridMDP, length: int, weighting: VisitationWeighting, dtype=jnp.float32):
    """w_t, t = 0 .. L-1: ones (``"uniform"``) or gamma^t (``"discounted"``)."""
    if weighting == "uniform":
        return jnp.ones(length, dtype)
    if weighting == "discounted":
        return jnp.asarray(mdp.discount, dtype) ** jnp.arange(length, dtype=dtype)
    raise ValueError(f"unknown visitation weighting {weighting!r}: use 'uniform' or 'discounted'")


def demo_log_likelihood(mdp: GridMDP, log_policy, trajectories, weights=None,
                        weighting: VisitationWeighting = "uniform"):
    """Weighted mean over trajectories of sum_t w_t log p_t(s_{t+1} | s_t) (module docstring)."""
    n, length = trajectories.shape
    here, there = trajectories[:, :-1], trajectories[:, 1:]
    log_pi = log_policy[jnp.arange(length - 1)[None, :], here]  # [n, L-1, A]
    reaches = mdp.next_state[here] == there[..., None]
    log_step = jax.nn.logsumexp(jnp.where(reaches, log_pi, -jnp.inf), axis=-1)
    w_t = time_weights(mdp, length, weighting, log_step.dtype)[:-1]
    return jnp.sum(normalized_weights(n, weights).astype(log_step.dtype) * (log_step @ w_t))


def reward_gradient(mdp: GridMDP, demo_visits, expected_visits, weighting: VisitationWeighting = "uniform"):
    """sum_t w_t (D_t - d_t) [S]: the ascent direction of the demonstrations' log-likelihood in r."""
    w_t = time_weights(mdp, demo_visits.shape[0], weighting, demo_visits.dtype)
    return w_t @ (demo_visits - expected_visits)


def maxent_gradient(mdp: GridMDP, cell_reward, trajectories, weights=None,
                    weighting: VisitationWeighting = "uniform"):
    """One MaxEnt step's gradient in the cell reward: soft VI, visitation from D_0, then D - d (time-weighted)."""
    demo_visits = demo_visitation(trajectories, mdp.n_states, weights).astype(cell_reward.dtype)
    log_policy, _ = soft_value_iteration(mdp, cell_reward, trajectories.shape[1])
    expected_visits = state_visitation(mdp, log_policy, demo_visits[0])
    return reward_gradient(mdp, demo_visits, expected_visits, weighting)
