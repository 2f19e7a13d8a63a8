"""The learned reward r_phi(s, a) and its MaxEnt IRL training (paper Alg. 2, second loop; eqs. 21-24).

Before every policy update call of the sampling policy's
:class:`~acganirl.rl.learner.Learner`, r_phi takes ``steps_per_update`` Adam steps
ascending the eq. 24 surrogate (:func:`~acganirl.irl.maxent.maxent_surrogate`) on

* an expert batch from the mixed set D = D_exp + D_vir: ``batch_size`` pairs of which a
  fraction ``mix_ratio / (1 + mix_ratio)`` are virtual (``mix_ratio`` virtual pairs per
  real one; all real when there is no D_vir), and
* a sample batch replayed from the ``sample_window`` most recent transitions of the
  sampling policy's buffer (a mixture of recent policies), each pair with the
  log-density log pi(a|s) of the policy that took it, stored when it was taken.

The importance-weighting unit is the **transition**. Over 1000-step trajectories,
trajectory weights exp(sum_t r_t - sum_t log pi_t) differ by hundreds of nats and
collapse onto one trajectory (effective sample size 1); transition weights
softmax_j(r_j - log pi_j) over a batch keep more (logged as ``reward_ess``; it can still
fall to a few pairs on high-dimensional tasks, BENCHMARKS.md). The price: the state distribution of the
samples is treated as the one the reward's partition function integrates over,
so r_phi learns log pi_E(a|s) plus a state term log d_E(s) / d_pi(s), the
density-ratio view that also underlies adversarial IRL.

Reward output: ``softplus`` by default, so r_phi >= 0 and ending an episode (which
bootstraps zero) is never better than staying alive, the same survival bias as
the generator's reward (see :mod:`acganirl.adversarial.generator_reward`); MaxEnt
with transition weights fixes r_phi only up to a constant, and without this the
constant, and with it the sign of the survival bonus, would drift. ``linear`` lifts it.
A penalty ``l2 * mean(r^2)`` on both batches keeps the scale bounded; a gradient penalty
on interpolated pairs (as the discriminator's) is an option.

Objective: ``importance`` ascends eq. 24 with the softmax weights above (the paper's
estimator). ``discriminator`` minimises the binary cross-entropy of
D = sigmoid(r_phi - log q) (:func:`~acganirl.irl.maxent.maxent_discriminator_loss`),
the same MaxEnt gradient under the mixture proposal (p_phi + q) / 2, whose weights
are bounded. Here log q of a sampled pair is the stored log-density of the policy
that took it, and log q of a demonstration pair is the current pi_k's density of
the expert action (the buffer's mixture of recent policies cannot be evaluated at
pairs it did not produce; the current policy is its newest member). ``logistic`` is the
same cross-entropy without log q: the adversarial-imitation reward, not a MaxEnt estimator.
"""

from __future__ import annotations

from typing import Literal, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from acganirl.adversarial.discriminator import gradient_penalty
from acganirl.config import MaxEntConfig
from acganirl.irl.maxent import (effective_sample_size, importance_weights, maxent_discriminator_loss,
                                 maxent_surrogate)
from acganirl.nets import MLP
from acganirl.optim import apply_gradients, load_trainer_state, trainer_state_dict
from acganirl.pairs import PairScaler, sample_rows
from acganirl.rl.buffer import ReplayBuffer
from acganirl.rl.noise import LogProbFn


class RewardNet(nn.Module):
    """r_phi(s, a): fully connected ReLU layers on the scaled [s, a] (or s alone), one output."""

    hidden: Sequence[int] = (256, 256)
    output: Literal["softplus", "linear"] = "softplus"
    state_only: bool = False

    @nn.compact
    def __call__(self, obs, action):
        x = obs if self.state_only else jnp.concatenate([obs, action], axis=-1)
        r = MLP(self.hidden, 1)(x)[..., 0]
        return jax.nn.softplus(r) if self.output == "softplus" else r


def reward_heads(net: RewardNet, params, obs, action, heads: int = 1):
    """r_phi of each network: shape [heads, N] for an ensemble (``params`` stacked on a leading axis of ``heads``),
    [N] for one network (``heads == 1``, its parameters unstacked)."""
    if heads == 1:
        return net.apply(params, obs, action)
    return jax.vmap(net.apply, in_axes=(0, None, None))(params, obs, action)


def read_reward(net: RewardNet, params, obs, action, heads: int = 1):
    """The reward a policy reads: the networks' mean (:attr:`MaxEntConfig.ensemble`)."""
    r = reward_heads(net, params, obs, action, heads)
    return r if heads == 1 else r.mean(axis=0)


def init_reward_params(net: RewardNet, key, obs_dim: int, act_dim: int, heads: int = 1):
    """One network's parameters, or ``heads`` networks' from split keys, stacked on a leading axis."""
    init = lambda k: net.init(k, jnp.zeros((1, obs_dim)), jnp.zeros((1, act_dim)))  # noqa: E731
    return init(key) if heads == 1 else jax.vmap(init)(jax.random.split(key, heads))


@struct.dataclass
class RewardState:
    params: dict
    opt_state: optax.OptState
    key: jax.Array


def with_input_noise(std: float, key, expert, samples):
    """``expert`` and ``samples`` with N(0, std^2) added to their ``obs`` and ``actions`` (the other keys kept)."""
    keys = iter(jax.random.split(key, 4))
    noisy = lambda d: {**d, **{k: d[k] + std * jax.random.normal(next(keys), d[k].shape) for k in ("obs", "actions")}}  # noqa: E731
    return noisy(expert), noisy(samples)


def maxent_loss(net: RewardNet, config: "MaxEntConfig", params, expert, samples, key):
    """The objective's loss + l2 * mean(r^2) + the gradient penalty, with the diagnostics of the step, on
    the pairs with ``config.input_noise`` added (:func:`with_input_noise`, its own split of ``key``).

    ``reward_loss`` is -(eq. 24 surrogate) for ``importance`` and the cross-entropy for the other two.
    """
    l2, grad_weight = config.l2, config.grad_penalty
    if config.input_noise > 0:
        key, noise_key = jax.random.split(key)
        expert, samples = with_input_noise(config.input_noise, noise_key, expert, samples)
    r_expert = net.apply(params, expert["obs"], expert["actions"])
    r_samples = net.apply(params, samples["obs"], samples["actions"])
    if config.objective == "discriminator":
        objective = maxent_discriminator_loss(r_expert, expert["log_probs"], r_samples, samples["log_probs"])
    elif config.objective == "logistic":
        objective = maxent_discriminator_loss(r_expert, 0.0, r_samples, 0.0)
    else:
        objective = -maxent_surrogate(r_expert, r_samples, samples["log_probs"])
    penalty = l2 * (jnp.mean(r_expert**2) + jnp.mean(r_samples**2))
    weights = importance_weights(r_samples, samples["log_probs"])
    if grad_weight > 0:
        n = min(len(expert["obs"]), len(samples["obs"]))
        take = lambda d: {k: d[k][:n] for k in ("obs", "actions")}  # noqa: E731
        penalty = penalty + grad_weight * gradient_penalty(lambda o, a: net.apply(params, o, a), take(expert), take(samples), key)
    return objective + penalty, {
        "reward_loss": objective,
        "reward_expert_mean": r_expert.mean(),
        "reward_sample_mean": r_samples.mean(),
        "reward_ess": effective_sample_size(weights),
    }


class MaxEntReward:
    """A :class:`~acganirl.rl.learner.RewardLearner`: r_phi trained by MaxEnt IRL on D_exp + D_vir."""

    metric_names = ("reward_loss", "reward_expert_mean", "reward_sample_mean", "reward_ess")

    def __init__(self, config: MaxEntConfig, real: dict[str, np.ndarray], scaler: PairScaler, seed: int,
                 virtual: dict[str, np.ndarray] | None = None):
        self.config = config
        self.scaler = scaler
        scale = lambda d: {**scaler.pairs(d), "raw_obs": np.asarray(d["obs"], np.float32),  # noqa: E731
                           "raw_actions": np.asarray(d["actions"], np.float32)}
        self.real = scale(real)
        self.virtual = scale(virtual) if virtual is not None and len(virtual["obs"]) and config.mix_ratio > 0 else None
        n_virtual = round(config.batch_size * config.mix_ratio / (1 + config.mix_ratio)) if self.virtual else 0
        self.n_real, self.n_virtual = config.batch_size - n_virtual, n_virtual
        self.net = RewardNet(config.hidden, config.output, config.state_only)
        self.tx = optax.adam(config.lr)
        obs_dim, act_dim = self.real["obs"].shape[1], self.real["actions"].shape[1]
        init_key, key = jax.random.split(jax.random.key(seed))
        params = init_reward_params(self.net, init_key, obs_dim, act_dim, config.ensemble)
        self.state = RewardState(params, self.tx.init(params), key)
        self.average_params = jax.tree.map(jnp.copy, params) if config.average > 0 else None
        self.rng = np.random.default_rng([seed, 2])
        self._update = jax.jit(self._scan_update)
        self._polyak = jax.jit(lambda online, average: optax.incremental_update(online, average, config.average))

    @property
    def params(self):
        """The reward the policy reads: r_phi, or its Polyak average (``MaxEntConfig.average``)."""
        return self.state.params if self.average_params is None else self.average_params

    def restart_average(self) -> None:
        """phi_bar <- phi (after a warm-up, so that the average starts from the trained reward)."""
        if self.average_params is not None:
            self.average_params = jax.tree.map(jnp.copy, self.state.params)

    def reward_fn(self, params, obs, action, next_obs):
        return read_reward(self.net, params, self.scaler.obs(obs), self.scaler.actions(action), self.config.ensemble)

    def loss(self, params, expert, samples, key):
        """:func:`maxent_loss`; for an ensemble, the sum of each network's own loss (each with its own split of
        ``key``), so that each network's gradient is its own, with the diagnostics averaged over the networks."""
        if self.config.ensemble == 1:
            return maxent_loss(self.net, self.config, params, expert, samples, key)
        keys = jax.random.split(key, self.config.ensemble)
        losses, metrics = jax.vmap(lambda p, k: maxent_loss(self.net, self.config, p, expert, samples, k))(params, keys)
        return losses.sum(), jax.tree.map(jnp.mean, metrics)

    def _scan_update(self, state: RewardState, expert, samples):
        def step(state, batches):
            key, sub = jax.random.split(state.key)
            loss = lambda p: self.loss(p, *batches, sub)  # noqa: E731
            grads, metrics = jax.grad(loss, has_aux=True)(state.params)
            return RewardState(*apply_gradients(self.tx, state.params, state.opt_state, grads), key), metrics

        state, metrics = jax.lax.scan(step, state, (expert, samples))
        return state, jax.tree.map(jnp.mean, metrics)

    def expert_batch(self, n_steps: int) -> dict[str, np.ndarray]:
        batch = sample_rows(self.rng, self.real, (n_steps, self.n_real))
        if self.n_virtual:
            virtual = sample_rows(self.rng, self.virtual, (n_steps, self.n_virtual))
            batch = {k: np.concatenate([batch[k], virtual[k]], axis=1) for k in batch}
        return batch

    def expert_log_probs(self, log_prob: LogProbFn, batch: dict[str, np.ndarray]) -> np.ndarray:
        """log pi_k(a_E | s_E) of the current behaviour policy ``log_prob`` at demonstration pairs (raw units)."""
        if log_prob is None:
            raise ValueError("the discriminator objective needs the behaviour policy's log-density: pass log_prob")
        return log_prob(batch["raw_obs"], batch["raw_actions"])

    def update(self, buffer: ReplayBuffer, log_prob: LogProbFn | None = None, extra: ReplayBuffer | None = None,
               extra_share: float = 0.0) -> dict[str, float]:
        """``steps_per_update`` steps on expert batches against the recent ``buffer``; ``log_prob`` is the
        behaviour policy's density, read by the ``discriminator`` objective only. With ``extra`` (a probe's
        replay, :mod:`acganirl.irl.probe`), ``extra_share`` of each sampled batch is drawn from it instead."""
        n, size = self.config.steps_per_update, self.config.batch_size
        n_extra = round(size * extra_share) if extra is not None else 0
        replay = self._recent(buffer, (n, size - n_extra))
        if n_extra:
            more = self._recent(extra, (n, n_extra))
            replay = {k: np.concatenate([replay[k], more[k]], axis=1) for k in ("obs", "actions", "log_probs")}
        samples = {**self.scaler.pairs(replay), "log_probs": replay["log_probs"]}
        expert = self.expert_batch(n)
        expert["log_probs"] = (self.expert_log_probs(log_prob, expert) if self.config.objective == "discriminator"
                               else np.zeros(expert["actions"].shape[:-1], np.float32))
        expert = {k: expert[k] for k in ("obs", "actions", "log_probs")}
        self.state, metrics = self._update(self.state, expert, samples)
        if self.average_params is not None:
            self.average_params = self._polyak(self.state.params, self.average_params)
        return {k: float(v) for k, v in jax.device_get(metrics).items()}

    def _recent(self, buffer: ReplayBuffer, shape) -> dict[str, np.ndarray]:
        window = self.config.sample_window or buffer.size
        return buffer.gather(buffer.sample_recent_indices(self.rng, shape, window))

    def state_dict(self) -> dict:
        state = trainer_state_dict(self.state, self.rng)
        if self.average_params is not None:
            state["average_params"] = jax.device_get(self.average_params)
        return state

    def load_state_dict(self, state: dict) -> None:
        self.state = load_trainer_state(self.state, state, self.rng)
        if self.average_params is not None:
            self.average_params = jax.tree.map(jnp.asarray, state["average_params"])
