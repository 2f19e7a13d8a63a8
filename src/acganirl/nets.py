"""Small Flax modules shared by every algorithm."""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp


class MLP(nn.Module):
    """Fully connected layers with ReLU, then a linear output of width ``out``; with ``layer_norm``, each
    hidden layer is Dense, LayerNorm, ReLU."""

    hidden: Sequence[int]
    out: int
    layer_norm: bool = False

    @nn.compact
    def __call__(self, x):
        for width in self.hidden:
            x = nn.Dense(width)(x)
            if self.layer_norm:
                x = nn.LayerNorm()(x)
            x = nn.relu(x)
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
    """Action value Q_phi(s, a): fully connected ReLU layers on [s, a], scalar output (LayerNorm in each
    hidden layer with ``layer_norm``)."""

    hidden: Sequence[int]
    layer_norm: bool = False

    @nn.compact
    def __call__(self, obs, action):
        return MLP(self.hidden, 1, self.layer_norm)(jnp.concatenate([obs, action], axis=-1))[..., 0]


class CriticEnsemble(nn.Module):
    """``n`` independent critics with stacked parameters; returns shape (n, ...).

    With ``n == 1`` (DDPG) it is one plain :class:`Critic`: a vmapped batch of one
    becomes batched matmuls, which XLA's CPU backend runs slower than plain ones.
    """

    hidden: Sequence[int]
    n: int
    layer_norm: bool = False

    @nn.compact
    def __call__(self, obs, action):
        if self.n == 1:
            return Critic(self.hidden, self.layer_norm)(obs, action)[None]
        ensemble = nn.vmap(
            Critic,
            variable_axes={"params": 0},
            split_rngs={"params": True},
            in_axes=None,
            out_axes=0,
            axis_size=self.n,
        )
        return ensemble(self.hidden, self.layer_norm)(obs, action)


def critic_members(critic: CriticEnsemble, params, obs, action, n: int | None = None):
    """Q of the first ``n`` members of ``critic`` (all by default), shape (n, ...), each applied as one plain
    :class:`Critic` to its slice of the stacked parameters. Equal to ``critic.apply(params, obs, action)[:n]``,
    and faster on XLA's CPU backend, which runs a vmapped pair of matmuls slower than two plain ones; the
    actor's loss reads one member without computing the others."""
    n = critic.n if n is None else n
    if critic.n == 1:
        return critic.apply(params, obs, action)
    stacked = params["params"]["VmapCritic_0"]
    plain = Critic(critic.hidden, critic.layer_norm)
    return jnp.stack([plain.apply({"params": jax.tree.map(lambda p, i=i: p[i], stacked)}, obs, action)
                      for i in range(n)])
