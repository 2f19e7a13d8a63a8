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

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax import struct

from acganirl.config import DiscriminatorConfig, RewardForm
from acganirl.optim import apply_gradients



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
    key: jax.Array


def gradient_penalty(logit_fn, expert, generated, key):
    """E[(|grad l(x_hat)| - 1)^2], x_hat = e * expert + (1 - e) * generated, e ~ U(0, 1) per pair."""
    eps = jax.random.uniform(key, expert["obs"].shape[:-1] + (1,))
    mix = jax.tree.map(lambda e, g: eps * e + (1 - eps) * g, expert, generated)
    grad_fn = jax.vmap(jax.grad(lambda o, a: logit_fn(o[None], a[None])[0], argnums=(0, 1)))
    g_obs, g_act = grad_fn(mix["obs"], mix["actions"])
    norm = jnp.sqrt(jnp.sum(g_obs**2, -1) + jnp.sum(g_act**2, -1) + 1e-12)
    return jnp.mean((norm - 1.0) ** 2)


class DiscriminatorTrainer:
    """Jitted, many-steps-per-call training of D on expert vs generated (s, a) batches.

    Batches are dicts with ``obs`` and ``actions`` of leading shape (n_steps, batch_size),
    already normalised by the caller (observations by fixed statistics, actions onto
    [-1, 1]): the trainer serves both the AC generator's pairs and the noise GAN's,
    which lives in normalised space.
    """

    def __init__(self, config: DiscriminatorConfig, obs_dim: int, action_dim: int):
        self.config = config
        self.net = Discriminator(config.hidden)
        self.tx = optax.adam(config.lr, b1=config.beta1)
        self.obs_dim, self.action_dim = obs_dim, action_dim
        self.update = jax.jit(self._update)
        self.logits = jax.jit(self.net.apply)

    def init(self, key) -> DiscriminatorState:
        init_key, key = jax.random.split(key)
        params = self.net.init(init_key, jnp.zeros((1, self.obs_dim)), jnp.zeros((1, self.action_dim)))
        return DiscriminatorState(params=params, opt_state=self.tx.init(params), key=key)

    def loss(self, params, expert, generated, key):
        """L_D plus the gradient penalty, and the diagnostics of :func:`discriminator_loss`."""
        loss, metrics = discriminator_loss(self.net.apply(params, expert["obs"], expert["actions"]),
                                           self.net.apply(params, generated["obs"], generated["actions"]))
        if self.config.grad_penalty > 0:
            penalty = gradient_penalty(lambda o, a: self.net.apply(params, o, a), expert, generated, key)
            loss = loss + self.config.grad_penalty * penalty
            metrics = dict(metrics, disc_grad_penalty=penalty)
        return loss, metrics

    def step(self, state: DiscriminatorState, expert, generated):
        """One Adam step on one pair of batches (the GAN interleaves it with its generator's)."""
        key, sub = jax.random.split(state.key)
        grads, metrics = jax.grad(self.loss, has_aux=True)(state.params, expert, generated, sub)
        return DiscriminatorState(*apply_gradients(self.tx, state.params, state.opt_state, grads), key), metrics

    def _update(self, state: DiscriminatorState, expert, generated):
        state, metrics = jax.lax.scan(lambda st, b: self.step(st, *b), state, (expert, generated))
        return state, jax.tree.map(jnp.mean, metrics)
