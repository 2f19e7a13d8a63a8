"""Continuous encodings of cells and moves, for the networks of the grid's generators and discriminators.

The adversarial building blocks (:mod:`acganirl.rl`, :mod:`acganirl.adversarial`)
act on continuous vectors; the grid has cells and four moves. One encoding each,
used by the Gymnasium env, the expert pairs, the AC generator's discriminator and
the noise GAN alike:

* **cell** (row, col) -> ``(row / (N - 1), col / (N - 1))`` in [0, 1]^2, row 0 at
  the top; back by :func:`snap_cells`: ``round(x * (N - 1))`` per axis, clipped
  into the grid, so any pair of reals names the nearest cell;
* **observation** of a cell by an acting generator: a row of an [S, D] table, either
  the cell's position encoding (``"position"``, D = 2), or the cell features of
  :mod:`acganirl.grid.features` of the cell and of the four cells its moves reach
  (``"features"``, D = 5 F = 20; a move off the grid "reaches" the cell itself), so a
  policy can see in which direction the features change (:func:`observation_table`);
* **move** a -> its *move code* c in {-1, +1}^4: +1 at index a, -1 elsewhere
  (the action order of :data:`~acganirl.grid.mdp.ACTIONS`: up, down, left, right);
  any vector x in R^4 decodes to the move ``argmax_a x_a`` (ties to the lowest
  index, as ``np.argmax``). A code decodes to its own move, and so does every
  point of the action box [-1, 1]^4 whose largest entry is at that move.

:class:`MovePairScaler` is the :class:`~acganirl.pairs.PairScaler` that the grid's
discriminators read through: it replaces the action by the code of the move it
decodes to. D then judges *which move* was taken in a state, not how saturated
the actor's tanh output is; without it, D separates the experts' exact +-1 codes
from any noisy continuous action and its reward says nothing about the moves.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from acganirl.errors import UserError
from acganirl.grid.mdp import ACTIONS, GridMDP
from acganirl.pairs import PairScaler

N_MOVES = len(ACTIONS)
CELL_DIM = 2
"""Size of a cell's encoding: (row, col)."""


def encode_cells(mdp: GridMDP, states) -> np.ndarray:
    """[...] state indices -> [..., 2] float32 (row, col) / (N - 1), in [0, 1]."""
    rows, cols = np.divmod(np.asarray(states, np.int64), mdp.size)
    return (np.stack([rows, cols], axis=-1) / (mdp.size - 1)).astype(np.float32)


def observation_table(mdp: GridMDP, kind: str = "position", features=None) -> np.ndarray:
    """[S, D] float32 observation of every cell: ``"position"`` or ``"features"`` (module docstring)."""
    if kind == "position":
        return encode_cells(mdp, np.arange(mdp.n_states))
    if kind == "features":
        if features is None:
            raise UserError("feature observations need cell features (a generated reward map)")
        per_cell = np.asarray(features, np.float32).reshape(mdp.n_states, -1)
        neighbours = per_cell[np.asarray(mdp.next_state)].reshape(mdp.n_states, -1)  # [S, A * F]
        return np.concatenate([per_cell, neighbours], axis=1)
    raise UserError(f"unknown observation {kind!r}: use 'position' or 'features'")


def snap_cells(mdp: GridMDP, coordinates) -> np.ndarray:
    """[..., 2] reals -> [...] int64 state of the nearest cell: round(x * (N - 1)), clipped into the grid."""
    rows_cols = np.clip(np.rint(np.asarray(coordinates, np.float64) * (mdp.size - 1)), 0, mdp.size - 1).astype(np.int64)
    return rows_cols[..., 0] * mdp.size + rows_cols[..., 1]


def move_code(actions, n_actions: int = N_MOVES):
    """[...] move indices -> [..., n_actions] float32 codes: +1 at the move, -1 elsewhere."""
    return (2.0 * np.eye(n_actions, dtype=np.float32)[np.asarray(actions, np.int64)] - 1.0).astype(np.float32)


def decode_moves(vectors) -> np.ndarray:
    """[..., 4] reals -> [...] int64 move argmax over the last axis (ties to the lowest index)."""
    return np.argmax(np.asarray(vectors), axis=-1)


def canonical_move_code(vectors):
    """[..., A] reals -> the code of the move they decode to; jnp, so it also runs inside ``jit``."""
    return 2.0 * jax.nn.one_hot(jnp.argmax(vectors, axis=-1), vectors.shape[-1], dtype=jnp.float32) - 1.0


@struct.dataclass
class MovePairScaler(PairScaler):
    """Observations standardised as :class:`PairScaler` does; actions replaced by their move's code."""

    def actions(self, actions):
        return canonical_move_code(actions)

    def raw_actions(self, scaled):
        return scaled
