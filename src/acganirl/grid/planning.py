"""Exact (hard-max) planning on the grid: optimal values, greedy policies, policy evaluation.

Infinite-horizon discounted values under the reward convention of
:mod:`acganirl.grid.mdp`, r(s, a) = cell_reward[s] + move_penalty[s, a]:

    Q(s, a) = r(s, a) + gamma * V(next_state[s, a]),    V*(s) = max_a Q*(s, a)   (Bellman optimality),
    V^pi(s) = r(s, pi(s)) + gamma * V^pi(next_state[s, pi(s)])                   (a deterministic policy pi).

Both are iterated to a fixed point (a gamma-contraction) until no value moves by
more than ``tolerance``; the error left is then at most gamma / (1 - gamma) * tolerance.
These are the value maps of the paper's Fig. 4 and the yardsticks of the metrics.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from acganirl.errors import UserError
from acganirl.grid.mdp import GridMDP, transition_rewards

DEFAULT_TOLERANCE = 1e-6
MAX_SWEEPS = 10_000


def _iterate_to_fixed_point(sweep, values, tolerance, max_sweeps):
    def not_converged(carry):
        _, change, k = carry
        return (change > tolerance) & (k < max_sweeps)

    def body(carry):
        v, _, k = carry
        new = sweep(v)
        return new, jnp.max(jnp.abs(new - v)), k + 1

    start = (values, jnp.asarray(jnp.inf, values.dtype), jnp.asarray(0))
    return jax.lax.while_loop(not_converged, body, start)[0]


def _check_discount(mdp: GridMDP):
    if not 0.0 <= mdp.discount < 1.0:
        raise UserError(f"infinite-horizon planning needs a discount in [0, 1), got {mdp.discount}")


@partial(jax.jit, static_argnames=("max_sweeps",))
def optimal_q_values(mdp: GridMDP, cell_reward, tolerance=DEFAULT_TOLERANCE, max_sweeps: int = MAX_SWEEPS):
    """Q*(s, a) under ``cell_reward`` [S] by value iteration with a hard max; returns [S, A]."""
    _check_discount(mdp)
    rewards = transition_rewards(mdp, cell_reward)
    v = _iterate_to_fixed_point(lambda v: jnp.max(rewards + mdp.discount * v[mdp.next_state], axis=1),
                                jnp.zeros_like(cell_reward), tolerance, max_sweeps)
    return rewards + mdp.discount * v[mdp.next_state]


def optimal_values(mdp: GridMDP, cell_reward, tolerance=DEFAULT_TOLERANCE):
    """V*(s) = max_a Q*(s, a) under ``cell_reward`` [S]: the hard-optimal value map."""
    return optimal_q_values(mdp, cell_reward, tolerance).max(axis=1)


def optimal_value_map(mdp: GridMDP, cell_reward, tolerance=DEFAULT_TOLERANCE):
    """[N, N] hard-optimal value V* under ``cell_reward`` [S] (the value maps of Fig. 4)."""
    return optimal_values(mdp, cell_reward, tolerance).reshape(mdp.size, mdp.size)


def greedy_actions(q_values):
    """argmax_a Q(s, a) per state, ties to the lowest action index; [S, A] -> [S] int."""
    return jnp.argmax(q_values, axis=1)


@partial(jax.jit, static_argnames=("max_sweeps",))
def policy_values(mdp: GridMDP, cell_reward, actions, tolerance=DEFAULT_TOLERANCE, max_sweeps: int = MAX_SWEEPS):
    """V^pi(s) of the deterministic policy ``actions`` [S] under ``cell_reward`` [S]."""
    _check_discount(mdp)
    states = jnp.arange(mdp.n_states)
    reward = transition_rewards(mdp, cell_reward)[states, actions]
    successor = mdp.next_state[states, actions]
    return _iterate_to_fixed_point(lambda v: reward + mdp.discount * v[successor],
                                   jnp.zeros_like(cell_reward), tolerance, max_sweeps)
