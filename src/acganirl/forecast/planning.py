"""The MaxEnt planning layer: soft value iteration with four moves and an end action, visitation, plan sampling.

The scene's grid MDP (:mod:`acganirl.forecast.grid`): states are the G x G cells,
actions the four moves and END; a move off the grid is not allowed (masked), END
stops the plan in its cell. Two learned maps price a plan (P2T's path and goal
rewards): each move out of cell s pays ``path[s]``, ending in s pays ``goal[s]``. A
plan makes at most T moves (``horizon``) and must end by then.

Soft value iteration (finite horizon, time-indexed), backwards from t = T::

    V_T(s)        = goal(s)                                         (only END is left)
    Q_t(s, move)  = path(s) + V_{t+1}(s'),   s' = the neighbour it reaches (-inf off the grid)
    Q_t(s, END)   = goal(s)
    V_t(s)        = log sum_a exp Q_t(s, a),      pi_t(a | s) = exp(Q_t(s, a) - V_t(s))

The expert's plan (its grid path, then END; :func:`~acganirl.forecast.grid.padded_expert_paths`)
has log-likelihood ``sum_t log pi_t(a_t | s_t)``. Its gradient in the maps is the
visitation difference of MaxEnt IRL (Ziebart et al. 2008; deep: Wulfmeier et al.
2015), which :func:`expected_visitation` computes forwards from the start cell:

    d/d path(s) = (moves the expert makes out of s) - E_pi[moves out of s],
    d/d goal(s) = [expert ends in s] - E_pi[ends in s],

so training on the negative log-likelihood *is* the visitation loss. The log-likelihood telescopes
to the plan's reward minus V_0 at its start (:func:`plan_log_likelihood`), and the gradient of V_0
is that expected visitation, computed forwards (a custom VJP) rather than by differentiating
through the value iteration (tests check both against the definition).
Arrays are action-major, [A, G, G], as in :mod:`acganirl.grid.mdp`.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from acganirl.forecast.grid import END, N_ACTIONS

NEG_INF = -1e9
"""Stands in for -inf in masked Q-values (keeps gradients and logsumexp finite)."""


def _neighbours(v):
    """[..., G, G] -> the value of the cell each move reaches (ahead, back, left, right), four [..., G, G] arrays;
    :data:`NEG_INF` where the move leaves the grid."""
    pad_row = jnp.full((*v.shape[:-2], 1, v.shape[-1]), NEG_INF, v.dtype)
    pad_col = jnp.full((*v.shape[:-1], 1), NEG_INF, v.dtype)
    ahead = jnp.concatenate([v[..., 1:, :], pad_row], axis=-2)  # from row i, the value of row i + 1
    back = jnp.concatenate([pad_row, v[..., :-1, :]], axis=-2)
    left = jnp.concatenate([v[..., :, 1:], pad_col], axis=-1)
    right = jnp.concatenate([pad_col, v[..., :, :-1]], axis=-1)
    return ahead, back, left, right


def move_inflow(flow):
    """[4, G, G] mass leaving each cell by each move -> [G, G] mass arriving (moves off the grid carry none)."""
    zero_row = jnp.zeros((1, flow.shape[2]), flow.dtype)
    zero_col = jnp.zeros((flow.shape[1], 1), flow.dtype)
    ahead = jnp.concatenate([zero_row, flow[0, :-1]], axis=0)  # row i + 1 receives row i's "ahead" mass
    back = jnp.concatenate([flow[1, 1:], zero_row], axis=0)
    left = jnp.concatenate([zero_col, flow[2, :, :-1]], axis=1)
    right = jnp.concatenate([flow[3, :, 1:], zero_col], axis=1)
    return ahead + back + left + right


def _backup(path, goal, v_next):
    """V_t from V_{t+1}: the log-sum-exp over the four moves and END, written out element by element so that
    XLA fuses it into one loop over the cells (a stacked [5, G, G] logsumexp ran 9x slower on the CPU)."""
    q = [path + n for n in _neighbours(v_next)] + [goal]
    top = q[0]
    for x in q[1:]:
        top = jnp.maximum(top, x)
    return top + jnp.log(sum(jnp.exp(x - top) for x in q))


@partial(jax.jit, static_argnames=("horizon",))
def soft_values(path, goal, horizon: int):
    """V_t(s) [T + 1, G, G], t = 0 .. T (module docstring)."""

    def backup(v_next, _):
        v = _backup(path, goal, v_next)
        return v, v

    _, v = jax.lax.scan(backup, goal, None, length=horizon, reverse=True)
    return jnp.concatenate([v, goal[None]], axis=0)


@partial(jax.jit, static_argnames=("horizon",))
def soft_q_values(path, goal, horizon: int):
    """Q_t(s, a) [T + 1, 5, G, G] and V_t(s) [T + 1, G, G], t = 0 .. T, for maps path, goal [G, G]."""
    v = soft_values(path, goal, horizon)
    moves = path[None, None] + jnp.stack(_neighbours(v[1:]), axis=1)  # [T, 4, G, G]: path(s) + V_{t+1}(s')
    moves = jnp.concatenate([moves, jnp.full((1, 4, *goal.shape), NEG_INF, goal.dtype)], axis=0)  # t = T: END only
    return jnp.concatenate([moves, jnp.broadcast_to(goal, (horizon + 1, 1, *goal.shape))], axis=1), v


def _visitation(path, goal, v, d0):
    """E_pi[moves out of s] and E_pi[ends in s], [G, G] each, of plans started from the (unnormalised) cell
    distribution ``d0`` [G, G], with the values ``v`` [T + 1, G, G] of :func:`soft_values`."""

    def forward(d, values):
        v_now, v_next = values
        leave = [jnp.exp(path + n - v_now) for n in _neighbours(v_next)]  # pi_t(move | s), 0 off the grid
        end = jnp.exp(goal - v_now)
        inflow = move_inflow(jnp.stack([d * p for p in leave]))
        return inflow, (d * sum(leave), d * end)

    d_last, (moves, ends) = jax.lax.scan(forward, d0, (v[:-1], v[1:]))
    return moves.sum(0), ends.sum(0) + d_last  # at t = T every plan left ends


@partial(jax.custom_vjp, nondiff_argnums=(2,))
def _start_values(path, goal, horizon: int):
    """V_0 [G, G]; its vector-Jacobian product is the visitation from the cotangent (module docstring)."""
    return soft_values(path, goal, horizon)[0]


def _start_values_forward(path, goal, horizon):
    v = soft_values(path, goal, horizon)
    return v[0], (path, goal, v)


def _start_values_backward(horizon, residuals, cotangent):
    # dV_0(s0) / dpath(s) = E[moves out of s], dV_0(s0) / dgoal(s) = E[ends in s] from s0: linear in the start
    # distribution, so the cotangent map itself is the start distribution.
    path, goal, v = residuals
    return _visitation(path, goal, v, cotangent)


_start_values.defvjp(_start_values_forward, _start_values_backward)


def plan_log_likelihood(path, goal, cells, actions, horizon: int):
    """log p of expert plans under the maps: cells, actions [..., T + 1] (moves, END, then -1 padding;
    :func:`~acganirl.forecast.grid.padded_expert_paths`) -> [...]. The planner runs once for all of them.

    sum_t log pi_t(a_t | s_t) telescopes (Q_t(s_t, move) = path(s_t) + V_{t+1}(s_{t+1})) to the plan's reward
    minus the start value, sum over moves of path(s_t) + goal(s_end) - V_0(s_0), so only V_0 is needed; its
    gradient is the visitation (:func:`_start_values`), computed forwards rather than by differentiating the
    value iteration (a highway-env training step 1.3-1.5x faster on the CPU, BENCHMARKS.md; the same values and
    gradients)."""
    size = goal.shape[0]
    cell = jnp.clip(cells, 0, size * size - 1)
    moves = (actions >= 0) & (actions < END)
    reward = (jnp.sum(jnp.where(moves, path.reshape(-1)[cell], 0.0), axis=-1)
              + jnp.sum(jnp.where(actions == END, goal.reshape(-1)[cell], 0.0), axis=-1))
    return reward - _start_values(path, goal, horizon).reshape(-1)[cell[..., 0]]


@partial(jax.jit, static_argnames=("horizon",))
def expected_visitation(path, goal, start_cell, horizon: int):
    """E_pi[moves out of s] [G, G] and E_pi[ends in s] [G, G] of plans from ``start_cell`` (module docstring)."""
    d0 = jnp.zeros_like(goal).reshape(-1).at[start_cell].set(1.0).reshape(goal.shape)
    return _visitation(path, goal, soft_values(path, goal, horizon), d0)


@partial(jax.jit, static_argnames=("horizon", "n_samples"))
def sample_plans(key, path, goal, start_cell, horizon: int, n_samples: int):
    """``n_samples`` plans from pi: cells [n, T + 1] (each plan's end cell repeated after it ends), end step [n],
    and each plan's log-probability [n], ``sum_t log pi_t(a_t | s_t)`` over its moves and its END (the value
    :func:`plan_log_likelihood` gives the same plan)."""
    q, v = soft_q_values(path, goal, horizon)
    size = goal.shape[0]
    log_policy = (q - v[:, None]).reshape(horizon + 1, N_ACTIONS, -1)  # [T + 1, 5, S]
    steps = jnp.array([size, -size, 1, -1, 0], jnp.int32)

    def step(carry, inputs):
        cell, done, length, log_prob = carry
        t, k = inputs
        logits = log_policy[t][:, cell].T  # [n, 5]
        # inverse CDF: one uniform per plan and step, not five Gumbels (64 scenes x 200 plans: 325 ms, not 398)
        below = jnp.cumsum(jnp.exp(logits), axis=-1) < jax.random.uniform(k, (n_samples, 1))
        action = jnp.minimum(jnp.sum(below, axis=-1), END)
        taken = jnp.take_along_axis(logits, action[:, None], axis=-1)[:, 0]
        log_prob = log_prob + jnp.where(done, 0.0, taken)
        ends = done | (action == END)
        nxt = jnp.where(ends, cell, cell + steps[action]).astype(jnp.int32)
        return (nxt, ends, length + (~ends).astype(jnp.int32), log_prob), nxt

    start = jnp.full(n_samples, start_cell, jnp.int32)
    keys = jax.random.split(key, horizon + 1)
    carry = (start, jnp.zeros(n_samples, bool), jnp.zeros(n_samples, jnp.int32), jnp.zeros(n_samples, goal.dtype))
    (_, _, lengths, log_probs), cells = jax.lax.scan(step, carry, (jnp.arange(horizon + 1), keys))
    return jnp.concatenate([start[:, None], cells.T[:, :-1]], axis=1), lengths, log_probs
