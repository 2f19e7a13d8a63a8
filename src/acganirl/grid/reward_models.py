"""The two learned cell rewards of grid MaxEnt IRL: a table, and a small conv net over cell features.

A reward model is a pair of pure functions, ``init(key) -> params`` and
``apply(params) -> cell_reward [S]``; the trainer only sees these, so a new model
is a new pair, not a new trainer.

* ``"tabular"``: one weight per cell, initialised to zero (Ziebart et al. 2008).
* ``"conv"``: deep MaxEnt IRL (Wulfmeier et al. 2015): ReLU convolutions over the
  [N, N, F] features of :mod:`acganirl.grid.features` (k x k kernels, zero 'SAME'
  padding), then a 1 x 1 convolution to one reward per cell. Each convolution is
  written as a Dense layer on the k x k patches around every cell (im2col): XLA's
  CPU convolution ran 10x slower at this size (30 x 30 cells, 32 channels).
"""

from __future__ import annotations

from typing import Callable, NamedTuple, Sequence

import flax.linen as nn
import jax.numpy as jnp

from acganirl.errors import UserError


class ConvReward(nn.Module):
    """Cell reward from per-cell features: [N, N, F] -> [N * N]."""

    widths: Sequence[int] = (16, 16)
    kernel: int = 3

    @nn.compact
    def __call__(self, features):
        x = features
        for width in self.widths:
            x = nn.relu(nn.Dense(width)(patches(x, self.kernel)))
        return nn.Dense(1)(x).reshape(-1)


def patches(image, kernel: int):
    """[N, N, C] -> [N, N, kernel * kernel * C]: each cell's k x k neighbourhood, zero-padded at the border."""
    if kernel == 1:
        return image
    pad, n = kernel // 2, image.shape[0]
    padded = jnp.pad(image, ((pad, kernel - 1 - pad), (pad, kernel - 1 - pad), (0, 0)))
    return jnp.concatenate([padded[i:i + n, j:j + n] for i in range(kernel) for j in range(kernel)], axis=-1)


class RewardModel(NamedTuple):
    init: Callable
    """key -> params."""
    apply: Callable
    """params -> cell reward [S]."""


def make_reward_model(kind: str, n_states: int, features=None, widths: Sequence[int] = (16, 16),
                      kernel: int = 3) -> RewardModel:
    """The ``"tabular"`` or ``"conv"`` model (module docstring); ``"conv"`` needs ``features`` [N, N, F]."""
    if kind == "tabular":
        return RewardModel(init=lambda key: jnp.zeros(n_states, jnp.float32), apply=lambda params: params)
    if kind == "conv":
        if features is None:
            raise UserError("the conv reward model needs cell features (a generated reward map)")
        features = jnp.asarray(features, jnp.float32)
        if features.ndim != 3 or features.shape[0] * features.shape[1] != n_states:
            raise UserError(f"cell features of shape {features.shape} do not fit a grid of {n_states} cells")
        net = ConvReward(tuple(widths), kernel)
        return RewardModel(init=lambda key: net.init(key, features), apply=lambda params: net.apply(params, features))
    raise UserError(f"unknown reward model {kind!r}: use 'tabular' or 'conv'")
