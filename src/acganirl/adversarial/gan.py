"""The GAN-IRL baseline's generator: random noise z -> one (s, a) pair (paper eqs. 7 and 10; after Chen et al.).

The generator G maps z ~ N(0, I) to a pair in the scaled space the discriminator
reads (observations standardised by the demonstrations' statistics, actions on
[-1, 1] through tanh), and plays eq. 10's game against the same discriminator
architecture, gradient penalty included, that trains the AC generator. It never
touches the environment: its cost is compute, not interactions.

Pairs, not trajectory segments: the MaxEnt phase weights transitions
(:mod:`acganirl.irl.reward`) and its reward reads (s, a), so a pair is the unit
the IRL phase consumes; a segment generator would have to learn the dynamics
too, which the noise generator has no access to.

Generator loss: eq. 7 minimises E[log(1 - D(G(z)))], which saturates while D
wins easily (the usual case early on); the default is the non-saturating form
-E[log D(G(z))] with the same fixed point (Goodfellow et al. 2014). ``saturating``
selects eq. 7 as written.
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from acganirl.adversarial.discriminator import DiscriminatorState, DiscriminatorTrainer
from acganirl.config import GANConfig
from acganirl.nets import MLP
from acganirl.optim import apply_gradients
from acganirl.pairs import PairScaler, sample_rows


class NoiseGenerator(nn.Module):
    """z -> (scaled s, scaled a): ReLU layers, a linear observation head and a tanh action head."""

    hidden: tuple[int, ...]
    obs_dim: int
    action_dim: int

    @nn.compact
    def __call__(self, z):
        out = MLP(self.hidden, self.obs_dim + self.action_dim)(z)
        return out[..., : self.obs_dim], jnp.tanh(out[..., self.obs_dim :])


@struct.dataclass
class GANState:
    generator: dict
    generator_opt: optax.OptState
    discriminator: DiscriminatorState
    key: jax.Array


class NoiseGAN:
    """Train on demonstration pairs, then ``sample(n)`` virtual pairs in the environment's units."""

    def __init__(self, config: GANConfig, scaler: PairScaler, obs_dim: int, action_dim: int):
        self.config = config
        self.scaler = scaler
        self.generator = NoiseGenerator(config.hidden, obs_dim, action_dim)
        self.generator_tx = optax.adam(config.generator_lr, b1=0.5)
        self.discriminator = DiscriminatorTrainer(config.discriminator, obs_dim, action_dim)
        self._train_chunk = jax.jit(self._chunk)
        self._sample = jax.jit(self._generate, static_argnums=1)

    def init(self, key) -> GANState:
        g_key, d_key, key = jax.random.split(key, 3)
        params = self.generator.init(g_key, jnp.zeros((1, self.config.noise_dim)))
        return GANState(params, self.generator_tx.init(params), self.discriminator.init(d_key), key)

    def _generate(self, params, n: int, key):
        return self.generator.apply(params, jax.random.normal(key, (n, self.config.noise_dim)))

    def generator_loss(self, params, disc_params, key, batch_size: int):
        obs, actions = self._generate(params, batch_size, key)
        logits = self.discriminator.net.apply(disc_params, obs, actions)
        if self.config.saturating:
            return -jax.nn.softplus(logits).mean()  # E[log(1 - D)] = -E[softplus(l)], minimised (eq. 7)
        return jax.nn.softplus(-logits).mean()  # -E[log D]

    def _step(self, state: GANState, expert):
        b = expert["obs"].shape[0]
        key, fake_key, g_key = jax.random.split(state.key, 3)
        obs, actions = self._generate(state.generator, b, fake_key)
        fake = {"obs": jax.lax.stop_gradient(obs), "actions": jax.lax.stop_gradient(actions)}
        disc, d_metrics = self.discriminator.step(state.discriminator, expert, fake)
        g_loss, grads = jax.value_and_grad(self.generator_loss)(state.generator, disc.params, g_key, b)
        new = GANState(*apply_gradients(self.generator_tx, state.generator, state.generator_opt, grads), disc, key)
        return new, dict(d_metrics, gan_generator_loss=g_loss)

    def _chunk(self, state: GANState, expert):
        state, metrics = jax.lax.scan(self._step, state, expert)
        return state, jax.tree.map(jnp.mean, metrics)

    def train(self, state: GANState, expert: dict[str, np.ndarray], rng: np.random.Generator,
              chunk: int = 500, log=None) -> tuple[GANState, list[dict]]:
        """``config.steps`` steps on expert pairs (environment units), ``chunk`` per jitted call."""
        scaled = self.scaler.pairs(expert)
        history, done = [], 0
        while done < self.config.steps:
            n = min(chunk, self.config.steps - done)
            batch = sample_rows(rng, scaled, (n, self.config.discriminator.batch_size))
            state, metrics = self._train_chunk(state, batch)
            done += n
            row = {"gan_step": done, **{k: float(v) for k, v in jax.device_get(metrics).items()}}
            if not all(np.isfinite(v) for v in row.values()):
                from acganirl.errors import NonFiniteLoss

                raise NonFiniteLoss(f"non-finite GAN loss at step {done}: {row}")
            history.append(row)
            if log is not None:
                log(row)
        return state, history

    def sample(self, state: GANState, n: int, seed: int) -> dict[str, np.ndarray]:
        """n virtual pairs in the environment's units (observations clipped to the scaler's range)."""
        obs, actions = jax.device_get(self._sample(state.generator, n, jax.random.key(seed)))
        return {"obs": np.asarray(self.scaler.raw_obs(obs), np.float32),
                "actions": np.asarray(self.scaler.raw_actions(actions), np.float32)}
