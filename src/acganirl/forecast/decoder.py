"""From a grid plan to a continuous trajectory: a small learned decoder conditioned on the plan and the history.

A plan (cells s_0 .. s_n, then END) is a path without timing, at cell resolution.
:func:`plan_polyline` turns it into ``PLAN_POINTS`` points evenly spaced by arc length
along its cell centres (the first replaced by the target's exact position (0, 0)).
The decoder, an MLP, reads that polyline, the target's past positions, its motion
features (:func:`~.features.motion_features`) and the constant-velocity extrapolation,
and outputs the F future positions as a correction to the constant-velocity
extrapolation, so it learns only what the history does not already say: where the
plan turns off the straight line, and how the speed changes along it.

It is trained on the expert plans (the grid paths of the true futures) with the mean
squared error of the positions; at prediction time it decodes plans sampled from the
learned policy (:mod:`.predict`).
"""

from __future__ import annotations

from dataclasses import dataclass

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax

from acganirl.forecast.features import MOTION_SCALES, constant_velocity, motion_features
from acganirl.nets import MLP
from acganirl.optim import apply_gradients

PLAN_POINTS = 12
POSITION_SCALE = 50.0
"""Metres per unit of the decoder's inputs and outputs."""


def plan_polyline(centres, cells, length, n_points: int = PLAN_POINTS):
    """[n_points, 2] points evenly spaced by arc length along a plan's cell centres (jnp; vmap over plans).

    ``centres`` [S, 2] cell centres, ``cells`` [T + 1] the plan (its end cell repeated), ``length`` its moves."""
    points = centres[cells].at[0].set(0.0)
    steps = jnp.arange(cells.shape[0])
    segment = jnp.where(steps[1:] <= length, jnp.linalg.norm(points[1:] - points[:-1], axis=-1), 0.0)
    arc = jnp.concatenate([jnp.zeros(1), jnp.cumsum(segment)])
    targets = jnp.linspace(0.0, 1.0, n_points) * arc[-1]
    # the plan's points are at arc lengths arc[0..length]; after the end they repeat the end cell
    x = jnp.interp(targets, arc, points[:, 0])
    y = jnp.interp(targets, arc, points[:, 1])
    return jnp.stack([x, y], -1)


class TrajectoryDecoder(nn.Module):
    """(plan polyline, history features, constant-velocity extrapolation) -> future [F, 2]."""

    n_future: int
    hidden: tuple[int, ...] = (256, 256)

    @nn.compact
    def __call__(self, polyline, history, cv):
        x = jnp.concatenate([polyline.reshape(*polyline.shape[:-2], -1) / POSITION_SCALE, history,
                             cv.reshape(*cv.shape[:-2], -1) / POSITION_SCALE], -1)
        correction = MLP(self.hidden, self.n_future * 2)(x).reshape(*x.shape[:-1], self.n_future, 2)
        return cv + POSITION_SCALE * correction


def history_features(past, dt: float) -> np.ndarray:
    """[N, 2 (H + 1) + 3] the decoder's history input: past positions and scaled motion features."""
    past = np.asarray(past, np.float32)
    return np.concatenate([past.reshape(len(past), -1) / POSITION_SCALE,
                           motion_features(past, dt) / MOTION_SCALES], -1).astype(np.float32)


@dataclass(frozen=True)
class DecoderConfig:
    """The decoder's training: Adam at 1e-3, batches of 128 expert plans. 200 epochs take 12 s on the 2-core CPU
    for the 3,969 highway-env training scenes (train MSE 1.3 m^2)."""

    epochs: int = 200
    learning_rate: float = 1e-3
    batch_size: int = 128
    hidden: tuple[int, ...] = (256, 256)
    seed: int = 0


def train_decoder(scenes, centres, cells, lengths, config: DecoderConfig, log=print):
    """Fit the decoder on the expert plans of ``scenes``; returns (params, final train MSE in m^2)."""
    n_future = scenes.n_future
    net = TrajectoryDecoder(n_future, config.hidden)
    polylines = np.asarray(jax.vmap(plan_polyline, in_axes=(None, 0, 0))(jnp.asarray(centres), cells, lengths))
    history = history_features(scenes.past, scenes.dt)
    cv = constant_velocity(scenes.past, scenes.dt, n_future).astype(np.float32)
    target = scenes.future.astype(np.float32)
    params = net.init(jax.random.PRNGKey(config.seed), polylines[:1], history[:1], cv[:1])
    optimiser = optax.adam(config.learning_rate)
    opt_state = optimiser.init(params)

    def loss_fn(params, batch):
        poly, hist, c, y = batch
        return jnp.mean(jnp.sum((net.apply(params, poly, hist, c) - y) ** 2, -1))

    @jax.jit
    def update(params, opt_state, batch):
        value, grads = jax.value_and_grad(loss_fn)(params, batch)
        return *apply_gradients(optimiser, params, opt_state, grads), value

    rng = np.random.default_rng(config.seed)
    n = len(target)
    batch = min(config.batch_size, n)
    for epoch in range(config.epochs):
        order = rng.permutation(n)
        losses = []
        for i in range(0, n - batch + 1, batch):
            idx = order[i:i + batch]
            params, opt_state, value = update(params, opt_state, (polylines[idx], history[idx], cv[idx], target[idx]))
            losses.append(float(value))
        if epoch % 10 == 9 or epoch == config.epochs - 1:
            log(f"decoder epoch {epoch + 1}  mse {np.mean(losses):.3f} m^2")
    return params, float(np.mean(losses))
