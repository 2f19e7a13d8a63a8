"""The grid world of the paper's Sec. IV.B as arrays: known, deterministic dynamics.

Cells are numbered row-major, ``s = row * size + col``, row 0 at the top. The four
actions move one cell: ``0 = up`` (row - 1), ``1 = down``, ``2 = left`` (col - 1),
``3 = right``. A move that would leave the grid leaves the state unchanged and
pays :data:`OFF_GRID_PENALTY` (-1).

Reward convention, used by every planner and learner in :mod:`acganirl.grid`:

    r(s, a) = cell_reward[s] + move_penalty[s, a],

the cell the agent is **in** (the current state s, not the one it moves to) pays
its reward (0 or 1 for a true map), and the move pays -1 if it bumps into the
border. A trajectory of L cells s_0 .. s_{L-1} makes L - 1 moves; each of its L
cells pays its reward once.

``next_state[S, A]`` defines the dynamics. The hot loops of soft value iteration
and visitation use two equivalent primitives in action-major layout [A, S]:
:func:`successor_values` (= ``v[next_state].T``, a gather) and :func:`inflow`
(= ``zeros(S).at[next_state.T].add(flow)``, a scatter-add), written as clamped
shifts of the N x N image, which XLA fuses into one loop: 1.6x faster than the
gather and scatter on the 2-core development CPU (tests check they agree).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from acganirl.errors import UserError

ACTIONS = ("up", "down", "left", "right")
"""Action names, in index order."""

MOVES = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])
"""(row, col) displacement of each action."""

OFF_GRID_PENALTY = -1.0
"""Reward of a move that would leave the grid (the agent stays where it is)."""

PAPER_SIZE = 30
PAPER_DISCOUNT = 0.9


@struct.dataclass
class GridMDP:
    """Known dynamics of a ``size x size`` grid; a pytree, so it can be passed to jitted functions."""

    next_state: jax.Array
    """[S, A] int32: the cell reached from s by action a (s itself for an off-grid move)."""
    move_penalty: jax.Array
    """[S, A] float32: -1 where a would leave the grid, else 0."""
    size: int = struct.field(pytree_node=False)
    """Side length N; S = N * N states."""
    discount: float = struct.field(pytree_node=False, default=PAPER_DISCOUNT)
    """gamma of every value function on this grid (the paper's 0.9)."""

    @property
    def n_states(self) -> int:
        return self.size * self.size

    @property
    def n_actions(self) -> int:
        return len(ACTIONS)


def make_grid_mdp(size: int = PAPER_SIZE, discount: float = PAPER_DISCOUNT) -> GridMDP:
    """The ``size x size`` grid's ``next_state`` and ``move_penalty`` tables."""
    if size < 2:
        raise UserError(f"grid size must be at least 2, got {size}")
    rows, cols = np.divmod(np.arange(size * size), size)
    target_rows = rows[:, None] + MOVES[None, :, 0]
    target_cols = cols[:, None] + MOVES[None, :, 1]
    off_grid = (target_rows < 0) | (target_rows >= size) | (target_cols < 0) | (target_cols >= size)
    next_state = np.where(off_grid, np.arange(size * size)[:, None], target_rows * size + target_cols)
    return GridMDP(next_state=jnp.asarray(next_state, jnp.int32),
                   move_penalty=jnp.asarray(np.where(off_grid, OFF_GRID_PENALTY, 0.0), jnp.float32),
                   size=size, discount=discount)


def transition_rewards(mdp: GridMDP, cell_reward):
    """r(s, a) = cell_reward[s] + move_penalty[s, a]: the current cell pays, plus the border penalty. [S] -> [S, A]."""
    return cell_reward[:, None] + mdp.move_penalty.astype(cell_reward.dtype)


def cell_index(mdp: GridMDP, row, col):
    """Row-major state index of cell (row, col)."""
    return row * mdp.size + col


def cell_coordinates(mdp: GridMDP, state):
    """(row, col) of a state index."""
    return state // mdp.size, state % mdp.size


def successor_values(mdp: GridMDP, values):
    """values[next_state[s, a]] in action-major layout: [S] -> [A, S], as clamped shifts of the grid image."""
    grid = values.reshape(mdp.size, mdp.size)
    up = jnp.concatenate([grid[:1], grid[:-1]], axis=0)  # the cell above; row 0 bumps and keeps its own
    down = jnp.concatenate([grid[1:], grid[-1:]], axis=0)
    left = jnp.concatenate([grid[:, :1], grid[:, :-1]], axis=1)
    right = jnp.concatenate([grid[:, 1:], grid[:, -1:]], axis=1)
    return jnp.stack([up, down, left, right]).reshape(len(ACTIONS), mdp.n_states)


def inflow(mdp: GridMDP, flow):
    """Mass arriving in each cell, sum_{s, a: next_state[s, a] = s'} flow[a, s]: [A, S] -> [S] (shifts, no scatter)."""
    n = mdp.size
    f = flow.reshape(len(ACTIONS), n, n)
    no_row, no_col = jnp.zeros((1, n), flow.dtype), jnp.zeros((n, 1), flow.dtype)
    # moving up, row r lands on row r - 1; row 0 bumps and stays, so row 0 receives rows 0 and 1
    up = jnp.concatenate([f[0, :1] + f[0, 1:2], f[0, 2:], no_row], axis=0)
    down = jnp.concatenate([no_row, f[1, :-2], f[1, -2:-1] + f[1, -1:]], axis=0)
    left = jnp.concatenate([f[2, :, :1] + f[2, :, 1:2], f[2, :, 2:], no_col], axis=1)
    right = jnp.concatenate([no_col, f[3, :, :-2], f[3, :, -2:-1] + f[3, :, -1:]], axis=1)
    return (up + down + left + right).reshape(mdp.n_states)
