"""Finite-horizon soft value iteration, state visitation and the MaxEnt reward gradient on the grid.

MaxEnt IRL with known dynamics (Ziebart et al. 2008; Wulfmeier et al. 2015 for a
deep reward), the exact counterpart of the paper's sample-based eqs. 21-24. For a
demonstration of L cells s_0 .. s_{L-1} (L - 1 moves) and a cell reward r [S], with
the reward convention of :mod:`acganirl.grid.mdp` and gamma = ``mdp.discount``:

Soft (log-space) value iteration, backwards in time::

    V_{L-1}(s) = r(s)                                             (the last cell pays, no move)
    Q_t(s, a)  = r(s) + move_penalty(s, a) + gamma * V_{t+1}(next_state(s, a))
    V_t(s)     = log sum_a exp Q_t(s, a),    pi_t(a | s) = exp(Q_t(s, a) - V_t(s)),   t = L-2 .. 0

Expected visitation, forwards from the demonstrations' empirical start distribution d_0::

    d_{t+1}(s') = sum_{s, a: next_state(s, a) = s'} d_t(s) pi_t(a | s)

Each d_t is a distribution, so the visitation sums to L, as the demonstrations'
per-step empirical distributions D_t (weighted per trajectory) do.

Log-likelihood of the state sequences, with time weights w_t::

    log p(tau) = sum_{t=0}^{L-2} w_t log p_t(s_{t+1} | s_t),   p_t(s' | s) = sum_{a: next_state(s, a) = s'} pi_t(a | s)

(two actions reach the same cell only by bumping in a corner, and then have equal Q).
Its gradient in r is ``sum_t w_t (D_t - d_t)``: demonstration minus expected visitation.
This is **exact** for ``weighting="discounted"`` (w_t = gamma^t, the discounted causal
likelihood: sum_t gamma^t log pi_t(a_t | s_t) telescopes to sum_t gamma^t r(s_t) - V_0(s_0)
plus terms free of r) and for ``weighting="uniform"`` (w_t = 1, Ziebart's state counts)
when gamma = 1. With ``"uniform"`` and gamma < 1 it is the usual moment-matching
direction (Wulfmeier et al.): its fixed points match the demonstrations' state counts.

Arrays over actions are action-major, ``policy[t, a, s] = pi_t(a | s)``: XLA vectorises
the reductions over a leading axis of 4 better than over a trailing one.
"""

from __future__ import annotations

from functools import partial
from typing import Literal

import jax
import jax.numpy as jnp
from flax import struct

from acganirl.grid.mdp import GridMDP, inflow, successor_values

VisitationWeighting = Literal["uniform", "discounted"]


@struct.dataclass
class SoftPolicy:
    """The time-varying soft-optimal policy of an L-cell horizon and its soft values."""

    policy: jax.Array
    """[L-1, A, S] pi_t(a | s), t = 0 .. L-2; sums to one over a."""
    values: jax.Array
    """[L, S] soft values V_t(s), t = 0 .. L-1; ``values[0]`` is the soft value map."""


@partial(jax.jit, static_argnames=("horizon", "unroll"))
def soft_value_iteration(mdp: GridMDP, cell_reward, horizon: int, unroll: int = 1) -> SoftPolicy:
    """Backward soft Bellman recursion over ``horizon`` = L cells (module docstring)."""
    rewards = cell_reward[None, :] + mdp.move_penalty.T.astype(cell_reward.dtype)  # r(s, a), action-major

    def backup(v_next, _):
        q = rewards + mdp.discount * successor_values(mdp, v_next)
        top = jnp.max(q, axis=0)
        weights = jnp.exp(q - top)
        total = jnp.sum(weights, axis=0)
        return top + jnp.log(total), (weights * (1.0 / total), v_next)

    v0, (policy, later_values) = jax.lax.scan(backup, cell_reward, None, length=horizon - 1,
                                              reverse=True, unroll=unroll)
    return SoftPolicy(policy=policy, values=jnp.concatenate([v0[None], later_values]))


def soft_value_map(mdp: GridMDP, cell_reward, horizon: int):
    """[N, N] soft value V_0 of an L-cell horizon under ``cell_reward`` [S]."""
    return soft_value_iteration(mdp, cell_reward, horizon).values[0].reshape(mdp.size, mdp.size)


@partial(jax.jit, static_argnames=("unroll",))
def state_visitation(mdp: GridMDP, policy, start_distribution, unroll: int = 1):
    """Per-step state distributions d_t [L, S] of ``policy`` [L-1, A, S] from ``start_distribution`` [S]; sums to L."""

    def propagate(d, pi):
        return inflow(mdp, d[None, :] * pi), d

    last, earlier = jax.lax.scan(propagate, start_distribution, policy, unroll=unroll)
    return jnp.concatenate([earlier, last[None]])


@partial(jax.jit, static_argnames=("weighting", "unroll"))
def expected_counts(mdp: GridMDP, policy, start_distribution, weighting: VisitationWeighting = "uniform",
                    unroll: int = 1):
    """sum_t w_t d_t [S]: :func:`state_visitation` summed over time as it runs (no [L, S] array is kept)."""
    w_t = time_weights(mdp, policy.shape[0] + 1, weighting, policy.dtype)

    def propagate(carry, step):
        d, total = carry
        pi, w = step
        return (inflow(mdp, d[None, :] * pi), total + w * d), None

    (last, total), _ = jax.lax.scan(propagate, (start_distribution, jnp.zeros_like(start_distribution)),
                                    (policy, w_t[:-1]), unroll=unroll)
    return total + w_t[-1] * last


def normalized_weights(n_trajectories: int, weights=None):
    """Per-trajectory weights scaled to sum to one (uniform when None)."""
    if weights is None:
        return jnp.full(n_trajectories, 1.0 / n_trajectories)
    weights = jnp.asarray(weights)
    return weights / weights.sum()


def demo_visitation(trajectories, n_states: int, weights=None):
    """Weighted per-step empirical state distributions D_t [L, S] of ``trajectories`` [n, L]; sums to L."""
    n, length = trajectories.shape
    w = jnp.broadcast_to(normalized_weights(n, weights)[:, None], (n, length))
    steps = jnp.broadcast_to(jnp.arange(length), (n, length))
    return jnp.zeros((length, n_states), w.dtype).at[steps, trajectories].add(w)


def demo_counts(mdp: GridMDP, trajectories, weights=None, weighting: VisitationWeighting = "uniform"):
    """sum_t w_t D_t [S]: the demonstrations' time-weighted state counts per (normalised) trajectory."""
    visits = demo_visitation(trajectories, mdp.n_states, weights)
    return time_weights(mdp, trajectories.shape[1], weighting, visits.dtype) @ visits


def time_weights(mdp: GridMDP, length: int, weighting: VisitationWeighting, dtype=jnp.float32):
    """w_t, t = 0 .. L-1: ones (``"uniform"``) or gamma^t (``"discounted"``)."""
    if weighting == "uniform":
        return jnp.ones(length, dtype)
    if weighting == "discounted":
        return jnp.asarray(mdp.discount, dtype) ** jnp.arange(length, dtype=dtype)
    raise ValueError(f"unknown visitation weighting {weighting!r}: use 'uniform' or 'discounted'")


def trajectory_log_likelihood(mdp: GridMDP, cell_reward, values, trajectories, weights=None,
                              weighting: VisitationWeighting = "uniform"):
    """Weighted mean over ``trajectories`` [n, L] of sum_t w_t log p_t(s_{t+1} | s_t), from the soft ``values``.

    log pi_t(a | s) = Q_t(s, a) - V_t(s) is read off the values instead of the
    policy, so it stays finite where pi_t underflows; an impossible move gives -inf.
    """
    n, length = trajectories.shape
    here, there = trajectories[:, :-1], trajectories[:, 1:]
    reaches = mdp.next_state[here] == there[..., None]  # [n, L-1, A]
    penalty = jnp.max(jnp.where(reaches, mdp.move_penalty[here], -jnp.inf), axis=-1)  # equal over reaching actions
    steps = jnp.arange(length - 1)[None, :]
    log_step = (cell_reward[here] + penalty + mdp.discount * values[steps + 1, there] - values[steps, here]
                + jnp.log(reaches.sum(axis=-1).astype(values.dtype)))
    w_t = time_weights(mdp, length, weighting, values.dtype)[:-1]
    return jnp.sum(normalized_weights(n, weights).astype(values.dtype) * (log_step @ w_t))


@partial(jax.jit, static_argnames=("weighting",))
def maxent_log_likelihood(mdp: GridMDP, cell_reward, trajectories, weights=None,
                          weighting: VisitationWeighting = "uniform"):
    """The demonstrations' log-likelihood under the soft-optimal policy of ``cell_reward`` [S]."""
    soft = soft_value_iteration(mdp, cell_reward, trajectories.shape[1])
    return trajectory_log_likelihood(mdp, cell_reward, soft.values, trajectories, weights, weighting)


@partial(jax.jit, static_argnames=("weighting",))
def maxent_gradient(mdp: GridMDP, cell_reward, trajectories, weights=None,
                    weighting: VisitationWeighting = "uniform"):
    """sum_t w_t (D_t - d_t) [S], the ascent direction of the log-likelihood in r: soft value iteration,
    visitation from the demonstrations' start distribution D_0, then demonstration minus expected counts."""
    start = demo_visitation(trajectories[:, :1], mdp.n_states, weights)[0].astype(cell_reward.dtype)
    soft = soft_value_iteration(mdp, cell_reward, trajectories.shape[1])
    expected = expected_counts(mdp, soft.policy, start, weighting)
    return demo_counts(mdp, trajectories, weights, weighting).astype(cell_reward.dtype) - expected
