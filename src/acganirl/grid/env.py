"""The grid world as a Gymnasium env with a continuous action, so the MuJoCo pipeline's DDPG generator can act in it.

* observation: the current cell's row of an [S, D] table, by default its position
  (row, col) / (N - 1) in [0, 1]^2 (:func:`~acganirl.grid.encoding.observation_table`);
* action: any vector in the box [-1, 1]^4; it moves by its argmax (up, down, left,
  right; ties to the lowest index; :func:`~acganirl.grid.encoding.decode_moves`).
  A move off the grid leaves the cell unchanged and pays -1 (:mod:`acganirl.grid.mdp`);
* episode: L - 1 moves, so it visits L cells like a demonstration of length L; it is
  truncated (not terminated) after the last move. It starts in a cell drawn
  uniformly from ``start_cells`` by the env's seeded generator, or in
  ``reset(options={"start_cell": s})``;
* reward: the true r(s, a) = cell_reward[s] + move_penalty[s, a] (the cell left
  pays, as everywhere in :mod:`acganirl.grid`). The adversarial generator never
  learns from it (its buffer is relabelled by the discriminator); it is there to
  report how well the generator's actor does on the true task;
* ``info``: ``cell`` (the state index after the step) and ``move`` (the decoded move).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from acganirl.errors import UserError
from acganirl.grid.encoding import N_MOVES, decode_moves, observation_table
from acganirl.grid.mdp import GridMDP


class GridWorldEnv(gym.Env):
    """One agent on the ``size x size`` grid of ``mdp``; see the module docstring for the spaces."""

    metadata = {"render_modes": []}

    def __init__(self, mdp: GridMDP, cell_reward, length: int, start_cells=None, observations=None):
        if length < 2:
            raise UserError(f"an episode needs at least 2 cells, got length {length}")
        self.mdp = mdp
        self.length = length
        self.next_state = np.asarray(mdp.next_state)
        self.move_penalty = np.asarray(mdp.move_penalty, np.float64)
        self.cell_reward = np.asarray(cell_reward, np.float64).reshape(-1)
        self.start_cells = np.arange(mdp.n_states) if start_cells is None else np.asarray(start_cells, np.int64)
        if self.cell_reward.shape != (mdp.n_states,) or self.start_cells.size == 0:
            raise UserError(f"the env needs {mdp.n_states} cell rewards and at least one start cell")
        self.observations = observation_table(mdp) if observations is None else np.asarray(observations, np.float32)
        if self.observations.ndim != 2 or len(self.observations) != mdp.n_states:
            raise UserError(f"the observation table must have one row per cell ({mdp.n_states})")
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, self.observations.shape[1:], np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (N_MOVES,), np.float32)
        self.cell = int(self.start_cells[0])
        self.moves_made = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if options is not None and "start_cell" in options:
            self.cell = int(options["start_cell"])
        else:
            self.cell = int(self.np_random.choice(self.start_cells))
        self.moves_made = 0
        return self.observations[self.cell], {"cell": self.cell}

    def step(self, action):
        move = int(decode_moves(action))
        reward = self.cell_reward[self.cell] + self.move_penalty[self.cell, move]
        self.cell = int(self.next_state[self.cell, move])
        self.moves_made += 1
        truncated = self.moves_made >= self.length - 1
        return self.observations[self.cell], float(reward), False, truncated, {"cell": self.cell, "move": move}
