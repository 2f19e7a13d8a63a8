"""The discriminator D(s, a) of the adversarial phase (paper Alg. 2, eqs. 10 and 16-17).

Sign convention, used everywhere in the project: the network outputs a logit
``l(s, a)`` with **high logits for expert pairs**; D(s, a) = sigmoid(l) is the
probability that (s, a) comes from the expert.

Loss (Alg. 2, L_D): D ascends E_exp[log D] + E_gen[log(1 - D)] (eq. 10), i.e. it
minimises the binary cross-entropy

    L_D = E_exp[softplus(-l)] + E_gen[softplus(l)],

since -log sigmoid(l) = softplus(-l) and -log(1 - sigmoid(l)) = softplus(l).

Rewards for a generator that acts in the environment (:func:`reward_from_logits`):

=========  ==========================  =========================================
form       r(s, a)                     note
=========  ==========================  =========================================
``gail``   -log(1 - D) = softplus(l)   always > 0: a survival bonus on terminating tasks
``airl``   log D - log(1 - D) = l      zero-centred: no bias for or against ending episodes
``gan``    log D = -softplus(-l)       always < 0: a bias towards ending episodes early
=========  ==========================  =========================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax import struct

from acganirl.rl.normalizer import normalize

RewardForm = Literal["gail", "airl", "gan"]


class Discriminator(nn.Module):
    """Fully connected LeakyReLU layers on [s, a], one logit (high = expert)."""

    hidden: Sequence[int] = (256, 256)
    negative_slope: float = 0.2

    @nn.compact
    def __call__(self, obs, action):
        x = jnp.concatenate([obs, action], axis=-1)
        for width in self.hidden:
            x = nn.leaky_relu(nn.Dense(width)(x), self.negative_slope)
        return nn.Dense(1)(x)[..., 0]


def discriminator_loss(expert_logits, generated_logits):
    """L_D = mean softplus(-l_exp) + mean softplus(l_gen), and its diagnostics.

    ``accuracy_expert`` is the fraction of expert pairs with l > 0 and
    ``accuracy_generated`` the fraction of generated pairs with l < 0, kept apart
    because their average hides a discriminator that calls everything expert.
    ``entropy`` is the mean binary entropy of D over both sets (log 2 at chance).
    """
    loss = jax.nn.softplus(-expert_logits).mean() + jax.nn.softplus(generated_logits).mean()
    logits = jnp.concatenate([expert_logits, generated_logits])
    p = jax.nn.sigmoid(logits)
    # H(p) = -p log p - (1 - p) log(1 - p), written with softplus for finite values at large |l|
    entropy = (p * jax.nn.softplus(-logits) + (1 - p) * jax.nn.softplus(logits)).mean()
    return loss, {
        "disc_loss": loss,
        "disc_accuracy_expert": (expert_logits > 0).mean(),
        "disc_accuracy_generated": (generated_logits < 0).mean(),
        "disc_entropy": entropy,
    }


def reward_from_logits(logits, form: RewardForm = "airl"):
    """The generator's reward from D's logits (see the module's table)."""
    if form == "gail":
        return jax.nn.softplus(logits)
    if form == "airl":
        return logits
    if form == "gan":
        return -jax.nn.softplus(-logits)
    raise ValueError(f"unknown discriminator reward form {form!r}: use 'gail', 'airl' or 'gan'")


@struct.dataclass
class DiscriminatorState:
    params: dict
    opt_state: optax.OptState


@dataclass(frozen=True)
class DiscriminatorConfig:
    """The discriminator and its optimiser."""

    hidden: tuple[int, ...] = (256, 256)
    """Widths of the LeakyReLU layers (the paper uses two)."""
    lr: float = 3e-4
    """Adam learning rate."""
    batch_size: int = 256
    """Expert pairs and generated pairs per step (each)."""


class DiscriminatorTrainer:
    """Jitted, many-steps-per-call training of D on expert vs generated (s, a) batches.

    Batches are dicts with ``obs`` and ``actions`` of leading shape (n_steps, batch_size);
    observations are normalised with the caller's (mean, std) statistics.
    """

    def __init__(self, config: DiscriminatorConfig, obs_dim: int, action_dim: int):
        self.config = config
        self.net = Discriminator(config.hidden)
        self.tx = optax.adam(config.lr)
        self.obs_dim, self.action_dim = obs_dim, action_dim
        self.update = jax.jit(self._update)
        self.logits = jax.jit(self._logits)

    def init(self, key) -> DiscriminatorState:
        params = self.net.init(key, jnp.zeros((1, self.obs_dim)), jnp.zeros((1, self.action_dim)))
        return DiscriminatorState(params=params, opt_state=self.tx.init(params))

    def _logits(self, params, obs, actions, obs_stats):
        return self.net.apply(params, normalize(obs, obs_stats), actions)

    def _loss(self, params, expert, generated, obs_stats):
        return discriminator_loss(self._logits(params, expert["obs"], expert["actions"], obs_stats),
                                  self._logits(params, generated["obs"], generated["actions"], obs_stats))

    def _update(self, state: DiscriminatorState, expert, generated, obs_stats):
        def step(state, batches):
            grads, metrics = jax.grad(self._loss, has_aux=True)(state.params, *batches, obs_stats)
            updates, opt_state = self.tx.update(grads, state.opt_state, state.params)
            return DiscriminatorState(optax.apply_updates(state.params, updates), opt_state), metrics

        state, metrics = jax.lax.scan(step, state, (expert, generated))
        return state, jax.tree.map(jnp.mean, metrics)
