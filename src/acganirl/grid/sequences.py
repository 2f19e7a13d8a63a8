"""Cell sequences from moves, their validity, and the real/virtual mix that grid MaxEnt IRL is given.

A valid trajectory of L cells follows the grid's dynamics at every step:
``states[t + 1] = next_state[states[t], a]`` for some move a, i.e. it moves to one of
the four neighbouring cells, or stays put where a move would leave the grid.
:func:`chain_moves` builds such sequences from any start cells and moves, which is
how both generators' outputs become trajectories.

Mix (the paper's D = D_exp + D_vir, Sec. III): the trainer weights each trajectory;
with a *virtual share* rho, each of the n_real demonstrations weighs (1 - rho) / n_real
and each of the n_vir virtual trajectories rho / n_vir, so every per-step empirical
distribution D_t of :func:`~acganirl.grid.soft_planning.demo_visitation` puts exactly
the mass rho on virtual trajectories, whatever n_vir is.
"""

from __future__ import annotations

import numpy as np

from acganirl.errors import UserError
from acganirl.grid.experts import Trajectories
from acganirl.grid.mdp import GridMDP


def chain_moves(mdp: GridMDP, starts, moves) -> Trajectories:
    """Roll moves [n, L - 1] from start cells [n] through the dynamics: an [n, L] valid trajectory each."""
    next_state = np.asarray(mdp.next_state)
    moves = np.asarray(moves, np.int64)
    states = np.empty((moves.shape[0], moves.shape[1] + 1), np.int64)
    states[:, 0] = np.asarray(starts, np.int64)
    for t in range(moves.shape[1]):
        states[:, t + 1] = next_state[states[:, t], moves[:, t]]
    return Trajectories(states=states.astype(np.int32), actions=moves.astype(np.int32))


def valid_steps(mdp: GridMDP, states) -> np.ndarray:
    """[n, L - 1] bool: step t of each trajectory is reachable by some move (a neighbour, or staying at the border)."""
    states = np.asarray(states, np.int64)
    reachable = np.asarray(mdp.next_state)[states[:, :-1]]  # [n, L - 1, A]
    return (reachable == states[:, 1:, None]).any(axis=-1)


def mix_weights(n_real: int, n_virtual: int, virtual_share: float) -> np.ndarray:
    """[n_real + n_virtual] per-trajectory weights summing to one, ``virtual_share`` of it on the virtual ones."""
    if not 0.0 <= virtual_share <= 1.0:
        raise UserError(f"the virtual share must lie in [0, 1], got {virtual_share}")
    if n_virtual == 0:
        return np.full(n_real, 1.0 / n_real)
    return np.concatenate([np.full(n_real, (1.0 - virtual_share) / n_real),
                           np.full(n_virtual, virtual_share / n_virtual)])


def mix(real, virtual, virtual_share: float) -> tuple[np.ndarray, np.ndarray]:
    """Demonstrations [n_real, L] and virtual trajectories [n_vir, L] (or None) -> (states [n, L], weights [n])."""
    real = np.asarray(real, np.int32)
    virtual = np.zeros((0, real.shape[1]), np.int32) if virtual is None else np.asarray(virtual, np.int32)
    if virtual.shape[1] != real.shape[1]:
        raise UserError(f"virtual trajectories have {virtual.shape[1]} cells, the demonstrations {real.shape[1]}")
    return np.concatenate([real, virtual]), mix_weights(len(real), len(virtual), virtual_share)
