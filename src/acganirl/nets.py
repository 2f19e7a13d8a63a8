"""Small Flax modules shared by every algorithm."""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax.numpy as jnp


class MLP(nn.Module):
    """Fully connected layers with ReLU, then a linear output of width ``out``."""

    hidden: Sequence[int]
    out: int

    @nn.compact
    def __call__(self, x):
        for width in self.hidden:
            x = nn.relu(nn.Dense(width)(x))
        return nn.Dense(self.out)(x)


class Actor(nn.Module):
    """Deterministic policy mu_theta(s) (eq. 8).

    Two fully connected ReLU layers and a linear output, squashed by tanh onto
    the box [low, high]: a = center + half_range * tanh(linear(s)). Every action
    the project stores or returns is in the environment's own units.
    """

    hidden: Sequence[int]
    low: Sequence[float]
    high: Sequence[float]

    @nn.compact
    def __call__(self, obs):
        low, high = jnp.asarray(self.low), jnp.asarray(self.high)
        raw = MLP(self.hidden, len(self.low))(obs)
        return (high + low) / 2 + (high - low) / 2 * jnp.tanh(raw)


class Critic(nn.Module):
    """Action value Q_phi(s, a): fully connected ReLU layers on [s, a], scalar output."""

    hidden: Sequence[int]

    @nn.compact
    def __call__(self, obs, action):
        return MLP(self.hidden, 1)(jnp.concatenate([obs, action], axis=-1))[..., 0]


class CriticEnsemble(nn.Module):
    """``n`` independent critics with stacked parameters; returns shape (n, ...).

    With ``n == 1`` (DDPG) it is one plain :class:`Critic`: a vmapped batch of one
    becomes batched matmuls, which XLA's CPU backend runs slower than plain ones.
    """

    hidden: Sequence[int]
    n: int

    @nn.compact
    def __call__(self, obs, action):
        if self.n == 1:
            return Critic(self.hidden)(obs, action)[None]
        ensemble = nn.vmap(
            Critic,
            variable_axes={"params": 0},
            split_rngs={"params": True},
            in_axes=None,
            out_axes=0,
            axis_size=self.n,
        )
        return ensemble(self.hidden)(obs, action)
