"""MaxEnt IRL on the grid with known dynamics: the whole training run is one jitted ``lax.scan``.

Each iteration (see :mod:`acganirl.grid.soft_planning` for the formulas):

1. r = reward_model(params)                                   (tabular or conv, :mod:`.reward_models`)
2. soft value iteration over the demonstrations' length L -> pi_t(a | s)
3. expected visitation d_t from the demonstrations' start distribution D_0
4. ascent direction in r: g = sum_t w_t (D_t - d_t); in the parameters: the
   vector-Jacobian product of the model with g (the identity for the table)
5. one Adam step on -g (the paper's learning rate 0.01; 1000 iterations, Sec. IV.B)

Demonstrations are an int array [n, L] of states, so virtual trajectories can be
concatenated to real ones, with optional per-trajectory weights (e.g. to set a mix
ratio of virtual to real); weights are normalised to sum to one, so D_t is a
weighted empirical distribution at every step and D sums to L, as d does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import jax
import jax.numpy as jnp
import optax
from flax import struct

from acganirl.errors import UserError
from acganirl.grid.mdp import GridMDP
from acganirl.grid.reward_models import make_reward_model
from acganirl.grid.soft_planning import (VisitationWeighting, demo_counts, demo_visitation, expected_counts,
                                         soft_value_iteration, trajectory_log_likelihood)
from acganirl.optim import apply_gradients


@dataclass(frozen=True)
class MaxEntGridConfig:
    """MaxEnt IRL on the grid (paper Sec. IV.B settings by default)."""

    reward_model: Literal["tabular", "conv"] = "tabular"
    """One weight per cell, or deep MaxEnt's conv net over cell features."""
    learning_rate: float = 0.01
    """Adam learning rate (the paper's 0.01)."""
    iterations: int = 1000
    """Reward updates (the paper's 1000); each runs soft value iteration and visitation once."""
    weighting: VisitationWeighting = "uniform"
    """Time weights of the visitation gap: ``"uniform"`` (counts over all L cells) or ``"discounted"`` (gamma^t)."""
    conv_widths: tuple[int, ...] = (16, 16)
    """Channels of the conv model's ReLU layers."""
    conv_kernel: int = 3
    """Side of the conv model's square kernels."""
    seed: int = 0
    """Seeds the conv model's initialisation."""
    unroll: int = 1
    """Unroll of the time scans inside one iteration (a speed knob only)."""


@struct.dataclass
class MaxEntResult:
    """What a training run returns; per-iteration metrics are measured before that iteration's step."""

    params: Any
    """Final reward-model parameters."""
    cell_reward: jax.Array
    """[S] final recovered cell reward."""
    log_likelihood: jax.Array
    """[iterations] weighted mean demonstration log-likelihood under the current soft policy."""
    visitation_gap: jax.Array
    """[iterations] sum_s |sum_t w_t (D_t - d_t)(s)|: zero at a fixed point."""


@struct.dataclass
class _TrainState:
    params: Any
    opt_state: optax.OptState


def make_maxent_trainer(mdp: GridMDP, config: MaxEntGridConfig = MaxEntGridConfig(), features=None):
    """A jitted ``train(trajectories [n, L], weights [n] | None) -> MaxEntResult``.

    ``features`` [N, N, F] (:func:`acganirl.grid.features.cell_features`) are needed by the conv model only.
    Compiles once per demonstration shape.
    """
    model = make_reward_model(config.reward_model, mdp.n_states, features, config.conv_widths, config.conv_kernel)
    optimizer = optax.adam(config.learning_rate)

    def train(trajectories, weights=None) -> MaxEntResult:
        length = trajectories.shape[1]
        start = demo_visitation(trajectories[:, :1], mdp.n_states, weights)[0]
        demo = demo_counts(mdp, trajectories, weights, config.weighting)

        def iteration(state: _TrainState, _):
            reward, pullback = jax.vjp(model.apply, state.params)
            soft = soft_value_iteration(mdp, reward, length, config.unroll)
            ascent = demo - expected_counts(mdp, soft.policy, start, config.weighting, config.unroll)
            (grads,) = pullback(-ascent)  # optax minimises: descend the negative log-likelihood
            metrics = (trajectory_log_likelihood(mdp, reward, soft.values, trajectories, weights, config.weighting),
                       jnp.abs(ascent).sum())
            return _TrainState(*apply_gradients(optimizer, state.params, state.opt_state, grads)), metrics

        params = model.init(jax.random.PRNGKey(config.seed))
        state = _TrainState(params, optimizer.init(params))
        state, (log_likelihood, gap) = jax.lax.scan(iteration, state, None, length=config.iterations)
        return MaxEntResult(state.params, model.apply(state.params), log_likelihood, gap)

    return jax.jit(train)


def train_maxent(mdp: GridMDP, trajectories, config: MaxEntGridConfig = MaxEntGridConfig(), features=None,
                 weights=None) -> MaxEntResult:
    """Recover a cell reward from demonstrations ``trajectories`` [n, L] of states (optionally weighted)."""
    trajectories = jnp.asarray(trajectories)
    if trajectories.ndim != 2 or trajectories.shape[1] < 2 or trajectories.shape[0] == 0:
        raise UserError(f"demonstrations must be an [n, L] array of states with L >= 2, got shape {trajectories.shape}")
    if not jnp.issubdtype(trajectories.dtype, jnp.integer):
        raise UserError(f"demonstration states must be integers, got {trajectories.dtype}")
    if int(trajectories.min()) < 0 or int(trajectories.max()) >= mdp.n_states:
        raise UserError(f"demonstration states must lie in [0, {mdp.n_states}) on a {mdp.size} x {mdp.size} grid")
    if weights is not None:
        weights = jnp.asarray(weights, jnp.float32)
        if weights.shape != (trajectories.shape[0],) or bool((weights < 0).any()) or float(weights.sum()) <= 0:
            raise UserError(f"trajectory weights must be {trajectories.shape[0]} non-negative numbers, not all zero")
    return make_maxent_trainer(mdp, config, features)(trajectories.astype(jnp.int32), weights)
