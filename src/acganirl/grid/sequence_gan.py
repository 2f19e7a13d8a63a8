"""GAN-IRL's virtual experts on the grid: the MuJoCo baseline's noise GAN, emitting whole cell sequences.

The generator is :class:`~acganirl.adversarial.gan.NoiseGAN` (z -> one "pair"),
reused as it is; only what a pair means changes. Here a pair is a whole
demonstration of L cells in a fixed-size encoding:

* "observation": the start cell's encoding (row, col) / (N - 1)  [2];
* "action": the L - 1 moves' codes, concatenated                  [4 (L - 1)] in [-1, 1].

A generated sample becomes a trajectory by snapping: the start to the nearest cell
(:func:`~acganirl.grid.encoding.snap_cells`), each 4-block of the action to the move
of its argmax (:func:`~acganirl.grid.encoding.decode_moves`), and the moves chained
through the dynamics from the start (:func:`~acganirl.grid.sequences.chain_moves`),
so a move off the grid stays put, as the MDP says. Every output is a valid sequence.

Why whole sequences rather than (s, a) pairs chained: the noise generator is
unconditional, it cannot be asked for "the next move from s"; pairs drawn
independently do not chain into trajectories, and MaxEnt IRL on the grid reads
trajectories (their per-step state distributions). Encoding moves rather than
cells keeps every sample on the grid's dynamics without the generator having to
learn them. The GAN never touches the environment: its cost is compute, not interactions.
"""

from __future__ import annotations

import time

import jax
import numpy as np

from acganirl.adversarial.discriminator import DiscriminatorConfig
from acganirl.adversarial.gan import GANConfig, NoiseGAN
from acganirl.grid.encoding import CELL_DIM, N_MOVES, decode_moves, encode_cells, move_code, snap_cells
from acganirl.grid.experts import Trajectories
from acganirl.grid.mdp import GridMDP
from acganirl.grid.sequences import chain_moves
from acganirl.pairs import PairScaler

GRID_GAN = GANConfig(hidden=(128, 128), steps=3_000,
                     discriminator=DiscriminatorConfig(hidden=(128, 128), lr=2e-4, beta1=0.5, batch_size=64,
                                                       grad_penalty=0.0))
"""The grid's noise GAN: the MuJoCo baseline's settings with smaller networks, batches and budget
(10 demonstrations, each one sample)."""


def sequence_samples(mdp: GridMDP, demos: Trajectories) -> dict[str, np.ndarray]:
    """Each demonstration as one sample: start-cell encoding [n, 2] and concatenated move codes [n, 4 (L - 1)]."""
    states, actions = np.asarray(demos.states), np.asarray(demos.actions)
    return {"obs": encode_cells(mdp, states[:, 0]), "actions": move_code(actions).reshape(len(actions), -1)}


def decode_sequences(mdp: GridMDP, samples: dict[str, np.ndarray]) -> Trajectories:
    """Generated samples -> valid trajectories: snap the start, argmax each move block, chain (module docstring)."""
    n = len(samples["obs"])
    moves = decode_moves(np.asarray(samples["actions"]).reshape(n, -1, N_MOVES))
    return chain_moves(mdp, snap_cells(mdp, samples["obs"]), moves)


def gan_virtual_experts(mdp: GridMDP, demos: Trajectories, n_virtual: int, config: GANConfig = GRID_GAN,
                        seed: int = 0) -> tuple[Trajectories, dict]:
    """Train the noise GAN on the demonstrations as sequences; return D_vir [n_virtual, L] and its training record."""
    start = time.perf_counter()
    samples = sequence_samples(mdp, demos)
    code_dim = samples["actions"].shape[1]
    scaler = PairScaler.from_data(samples["obs"], -np.ones(code_dim), np.ones(code_dim))
    gan = NoiseGAN(config, scaler, CELL_DIM, code_dim)
    state, history = gan.train(gan.init(jax.random.key(seed)), samples, np.random.default_rng([seed, 4]))
    virtual = decode_sequences(mdp, gan.sample(state, n_virtual, seed))
    info = {"interactions": 0, "gan_steps": config.steps, "wall_time_s": time.perf_counter() - start,
            **{k: v for k, v in history[-1].items() if k != "gan_step"}}
    return virtual, info
