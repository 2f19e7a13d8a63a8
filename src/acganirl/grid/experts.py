"""Expert demonstrations on the grid: rollouts of the policy that is optimal under the true reward.

The expert acts optimally on Q* of the true reward map (:mod:`acganirl.grid.planning`).
Where several actions are optimal (within ``tie_tolerance`` of max_a Q*) it picks
one of them uniformly at random at every step (``ties="random"``, the default), or
always the lowest-numbered one (``ties="first"``); both are optimal policies, but
fixed tie-breaking makes every expert take the same corridor and hover over the
same two goal cells, which MaxEnt IRL then reads as reward (BENCHMARKS.md,
"Measurements behind the defaults").
A trajectory of L cells is the state sequence s_0 .. s_{L-1} and the L - 1 actions
between them, ``states[i, t + 1] = next_state[states[i, t], actions[i, t]]``. The
paper's setting is 10 trajectories of 50 cells (Sec. IV.B).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from acganirl.errors import UserError
from acganirl.grid.mdp import GridMDP
from acganirl.grid.planning import optimal_q_values


@dataclass(frozen=True)
class ExpertConfig:
    """Which demonstrations the expert gives."""

    n_trajectories: int = 10
    """Number of trajectories when the starts are random (the paper's 10)."""
    length: int = 50
    """Cells per trajectory, L (the paper's 50); L - 1 moves."""
    starts: tuple[tuple[int, int], ...] | None = None
    """Explicit (row, col) start cells, one trajectory each; None: ``n_trajectories`` seeded uniform random cells."""
    seed: int = 0
    """Seeds the random start cells and the random tie-breaking."""
    ties: Literal["random", "first"] = "random"
    """Among equally good actions: a uniformly random one at each step, or the lowest index."""
    tie_tolerance: float = 1e-5
    """Actions within this of max_a Q*(s, a) count as optimal."""


@struct.dataclass
class Trajectories:
    """State and action sequences of equal-length trajectories."""

    states: jax.Array
    """[n, L] int32 cells visited, in order."""
    actions: jax.Array
    """[n, L - 1] int32 action taken in ``states[:, t]``."""


def start_cells(mdp: GridMDP, config: ExpertConfig) -> np.ndarray:
    """[n] start states: the explicit ``starts`` checked against the grid, or seeded uniform random cells."""
    if config.starts is None:
        return np.random.default_rng(config.seed).integers(0, mdp.n_states, size=config.n_trajectories)
    starts = np.asarray(config.starts, dtype=np.int64).reshape(-1, 2)
    if starts.size == 0 or ((starts < 0) | (starts >= mdp.size)).any():
        raise UserError(f"expert start cells must be (row, col) pairs inside the {mdp.size} x {mdp.size} grid")
    return starts[:, 0] * mdp.size + starts[:, 1]


def optimal_action_log_policy(q_values, ties: str = "random", tolerance: float = 1e-5):
    """log pi(a | s) [S, A] of an optimal policy: uniform over the actions within ``tolerance`` of the best,
    or all mass on the lowest-numbered best action (``ties="first"``)."""
    if ties == "first":
        best = jax.nn.one_hot(jnp.argmax(q_values, axis=1), q_values.shape[1], dtype=bool)
    elif ties == "random":
        best = q_values >= q_values.max(axis=1, keepdims=True) - tolerance
    else:
        raise UserError(f"unknown tie-breaking {ties!r}: use 'random' or 'first'")
    return jnp.where(best, 0.0, -jnp.inf) - jnp.log(best.sum(axis=1, keepdims=True))


def rollout(mdp: GridMDP, log_policy, starts, length: int, key) -> Trajectories:
    """Sample the stationary policy ``log_policy`` [S, A] from each of ``starts`` [n] for ``length`` cells."""
    if length < 2:
        raise UserError(f"a trajectory needs at least 2 cells, got length {length}")

    def step(states, step_key):
        actions = jax.random.categorical(step_key, log_policy[states])
        return mdp.next_state[states, actions], (states, actions)

    keys = jax.random.split(key, length - 1)
    last, (states, actions) = jax.lax.scan(step, jnp.asarray(starts, jnp.int32), keys)
    return Trajectories(states=jnp.concatenate([states, last[None]]).T, actions=actions.T.astype(jnp.int32))


def expert_trajectories(mdp: GridMDP, cell_reward, config: ExpertConfig = ExpertConfig()) -> Trajectories:
    """Demonstrations of an optimal policy for ``cell_reward`` [S] (the true reward map), ties as configured."""
    q_values = optimal_q_values(mdp, jnp.asarray(cell_reward, jnp.float32))
    log_policy = optimal_action_log_policy(q_values, config.ties, config.tie_tolerance)
    key = jax.random.PRNGKey(config.seed)
    return rollout(mdp, log_policy, start_cells(mdp, config), config.length, key)
