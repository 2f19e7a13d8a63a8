"""DDPG actor-critic (paper Alg. 1, eqs. 8, 11-15), with TD3 as a flag.

The functional core: one state pytree (:class:`ActorCriticState`) and pure,
jitted functions over it. ``update`` runs many gradient steps in one call with
``lax.scan`` over a batch pre-sampled on the host, shaped
``(n_actor_steps, actor_every, batch_size, ...)``: each scan step takes
``actor_every`` critic steps (eq. 12) then one actor step (eq. 13) and one soft
update of both targets (eqs. 14-15). DDPG has ``actor_every = 1``; TD3 sets it
to ``policy_delay`` and adds twin critics and target policy smoothing. With
``AgentConfig.bc_weight`` the actor's loss adds a Q-filtered cloning term on the
batch's first ``demo_rows`` rows, the demonstrations of ``TrainConfig.demo_share``.

The reward in eq. 11 is either the stored environment reward or, when the
agent is built with a ``reward_fn``, a learned reward evaluated on the batch at
update time (so a reward that changes during IRL relabels the whole buffer).
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from acganirl.config import AgentConfig
from acganirl.nets import Actor, CriticEnsemble, critic_members
from acganirl.optim import apply_gradients
from acganirl.rl.normalizer import normalize

RewardFn = Callable[[Any, jax.Array, jax.Array, jax.Array], jax.Array]
"""r = reward_fn(reward_params, obs, action, next_obs), batched, raw observation units."""


@struct.dataclass
class ActorCriticState:
    """Everything the jitted update reads and writes."""

    actor_params: Any
    critic_params: Any
    actor_target: Any
    critic_target: Any
    actor_opt: Any
    critic_opt: Any
    key: jax.Array


def td_target(reward, terminated, next_q, gamma):
    """Eq. 11: y = r + gamma * (1 - terminated) * Q'(s', mu'(s')).

    ``terminated`` is 1 only at true terminal states; a time-limit truncation
    bootstraps like any other step.
    """
    return reward + gamma * (1.0 - terminated) * next_q


def soft_update(online, target, tau):
    """Eqs. 14-15: target <- tau * online + (1 - tau) * target."""
    return optax.incremental_update(online, target, tau)


class DDPG:
    """A DDPG (or TD3) learner for one observation size and action box.

    >>> agent = DDPG(AgentConfig(), obs_dim=11, low=-np.ones(3), high=np.ones(3))
    >>> state = agent.init(jax.random.key(0))
    >>> action = agent.act(state, obs, obs_stats)        # deterministic mu_theta(s)
    >>> state, metrics = agent.update(state, batch, obs_stats)
    """

    def __init__(self, config: AgentConfig, obs_dim: int, low, high, reward_fn: RewardFn | None = None,
                 demo_rows: int = 0):
        self.config = config
        self.demo_rows = demo_rows  # the first rows of every batch are demonstrations (``bc_weight``'s term)
        self.obs_dim = obs_dim
        self.low = np.asarray(low, np.float32)
        self.high = np.asarray(high, np.float32)
        self.half_range = (self.high - self.low) / 2
        self.reward_fn = reward_fn
        self.actor = Actor(config.hidden, tuple(map(float, self.low)), tuple(map(float, self.high)))
        self.critic = CriticEnsemble(config.hidden, config.n_critics, config.critic_layer_norm)
        self.actor_tx = optax.adam(config.actor_lr)
        self.critic_tx = optax.adam(config.critic_lr)
        self.act = jax.jit(self._act)
        self.update = jax.jit(self._update, donate_argnums=0)
        self.update_critic = jax.jit(self._update_critic, donate_argnums=0)

    # --- construction -----------------------------------------------------------
    def init(self, key: jax.Array) -> ActorCriticState:
        actor_key, critic_key, key = jax.random.split(key, 3)
        obs = jnp.zeros((1, self.obs_dim))
        action = jnp.zeros((1, self.low.shape[0]))
        actor_params = self.actor.init(actor_key, obs)
        critic_params = self.critic.init(critic_key, obs, action)
        return ActorCriticState(
            actor_params=actor_params,
            critic_params=critic_params,
            actor_target=jax.tree.map(jnp.copy, actor_params),  # separate buffers: the update donates its state
            critic_target=jax.tree.map(jnp.copy, critic_params),
            actor_opt=self.actor_tx.init(actor_params),
            critic_opt=self.critic_tx.init(critic_params),
            key=key,
        )

    # --- acting -------------------------------------------------------------------
    def _act(self, state: ActorCriticState, obs, obs_stats):
        return self.actor.apply(state.actor_params, normalize(obs, obs_stats))

    # --- losses ---------------------------------------------------------------------
    def critic_loss(self, critic_params, state, batch, key, obs_stats):
        """Eq. 12 for each critic, summed over critics: sum_k mean_i (y_i - Q_k(s_i, a_i))^2."""
        cfg = self.config
        obs, next_obs = normalize(batch["obs"], obs_stats), normalize(batch["next_obs"], obs_stats)
        next_action = self.actor.apply(state.actor_target, next_obs)
        if cfg.td3:  # target policy smoothing
            half = jnp.asarray(self.half_range)
            noise = jax.random.normal(key, next_action.shape) * cfg.target_noise * half
            noise = jnp.clip(noise, -cfg.target_noise_clip * half, cfg.target_noise_clip * half)
            next_action = jnp.clip(next_action + noise, self.low, self.high)
        next_q = critic_members(self.critic, state.critic_target, next_obs, next_action).min(axis=0)
        y = jax.lax.stop_gradient(td_target(batch["rewards"], batch["terminated"], next_q, cfg.gamma))
        q = critic_members(self.critic, critic_params, obs, batch["actions"])
        per_critic = ((y[None] - q) ** 2).mean(axis=1)
        return per_critic.sum(), {"critic_loss": per_critic.mean(), "q_mean": q.mean()}

    def actor_loss(self, actor_params, critic_params, batch, obs_stats):
        """Eq. 13 as a loss: -mean_i Q_1(s_i, mu_theta(s_i)) (the first critic, as in TD3), plus
        ``AgentConfig.bc_weight``'s Q-filtered cloning term on the batch's first ``demo_rows`` rows."""
        obs = normalize(batch["obs"], obs_stats)
        action = self.actor.apply(actor_params, obs)
        q = critic_members(self.critic, critic_params, obs, action, n=1)[0]
        loss = -q.mean()
        if self.config.bc_weight and self.demo_rows:
            k, demo_action = self.demo_rows, batch["actions"][: self.demo_rows]
            demo_q = critic_members(self.critic, critic_params, obs[:k], demo_action, n=1)[0]
            better = jax.lax.stop_gradient((demo_q > q[:k]).astype(q.dtype))
            error = (((action[:k] - demo_action) / self.half_range) ** 2).mean(axis=-1)
            scale = jax.lax.stop_gradient(jnp.abs(q).mean())
            loss = loss + self.config.bc_weight * scale * (better * error).mean()
        return loss

    # --- one scan step and the many-step update ---------------------------------------
    def _critic_step(self, state: ActorCriticState, batch, obs_stats):
        key, sub = jax.random.split(state.key)
        grads, metrics = jax.grad(self.critic_loss, has_aux=True)(state.critic_params, state, batch, sub, obs_stats)
        critic_params, critic_opt = apply_gradients(self.critic_tx, state.critic_params, state.critic_opt, grads)
        return state.replace(critic_params=critic_params, critic_opt=critic_opt, key=key), metrics

    def _actor_step(self, state: ActorCriticState, batch, obs_stats):
        loss, grads = jax.value_and_grad(self.actor_loss)(state.actor_params, state.critic_params, batch, obs_stats)
        actor_params, actor_opt = apply_gradients(self.actor_tx, state.actor_params, state.actor_opt, grads)
        tau = self.config.tau
        return (
            state.replace(
                actor_params=actor_params,
                actor_opt=actor_opt,
                actor_target=soft_update(actor_params, state.actor_target, tau),
                critic_target=soft_update(state.critic_params, state.critic_target, tau),
            ),
            loss,
        )

    def _relabelled(self, batch, reward_params):
        """The batch with the learned reward in place of the stored one, when the agent has a ``reward_fn``."""
        if self.reward_fn is None:
            return batch
        return dict(batch, rewards=self.reward_fn(reward_params, batch["obs"], batch["actions"], batch["next_obs"]))

    def _update(self, state: ActorCriticState, batch, obs_stats, reward_params=None):
        """Run ``n`` scan steps over ``batch`` with leading dims (n, actor_every, batch_size).

        Returns the new state and the mean losses over the call.
        """
        batch = self._relabelled(batch, reward_params)

        def scan_step(state, group):
            metrics = None
            for d in range(self.config.actor_every):  # static, unrolled
                minibatch = jax.tree.map(lambda x: x[d], group)
                state, metrics = self._critic_step(state, minibatch, obs_stats)
            state, actor_loss = self._actor_step(state, minibatch, obs_stats)
            return state, dict(metrics, actor_loss=actor_loss)

        state, metrics = jax.lax.scan(scan_step, state, batch, unroll=self.config.scan_unroll)
        return state, jax.tree.map(jnp.mean, metrics)

    def _update_critic(self, state: ActorCriticState, batch, obs_stats, reward_params=None):
        """Critic steps only (eq. 12), each followed by a soft update of the critic's target (eq. 15), over
        ``batch`` with leading dims (n, batch_size); the actor and its target are left as they are. Fits a
        copied critic to a new reward before the actor follows it (``PipelineConfig.critic_warmup_steps``)."""
        batch = self._relabelled(batch, reward_params)

        def scan_step(state, minibatch):
            state, metrics = self._critic_step(state, minibatch, obs_stats)
            target = soft_update(state.critic_params, state.critic_target, self.config.tau)
            return state.replace(critic_target=target), metrics

        state, metrics = jax.lax.scan(scan_step, state, batch, unroll=self.config.scan_unroll)
        return state, jax.tree.map(jnp.mean, metrics)

    def batch_shape(self, n_critic_steps: int) -> tuple[int, int, int]:
        """Leading dims of the pre-sampled batch for ``n_critic_steps`` critic steps."""
        every = self.config.actor_every
        if n_critic_steps % every:
            raise ValueError(f"{n_critic_steps} critic steps is not a multiple of policy_delay={every}")
        return (n_critic_steps // every, every, self.config.batch_size)
