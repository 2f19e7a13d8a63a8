"""Behaviour cloning: the actor regressed onto the training demonstrations' actions (no interactions).

The policy has the actor's architecture (:class:`acganirl.nets.Actor`, tanh onto
the action box) on observations standardised by the demonstrations' statistics,
trained by Adam on the mean squared error to the expert's actions.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax

from acganirl.config import BCConfig
from acganirl.nets import Actor
from acganirl.optim import apply_gradients
from acganirl.pairs import PairScaler, sample_rows
from acganirl.rl.policy import HostActor


def train_bc(config: BCConfig, demos: dict[str, np.ndarray], scaler: PairScaler, low, high, seed: int,
             chunk: int = 1000, log=None) -> tuple[HostActor, list[dict]]:
    """Fit the actor; return it as a numpy policy (on raw observations) and the loss history."""
    actor = Actor(config.hidden, tuple(map(float, low)), tuple(map(float, high)))
    tx = optax.adamw(config.lr, weight_decay=config.weight_decay)
    obs = np.asarray(scaler.obs(demos["obs"]), np.float32)
    data = {"obs": obs, "actions": np.asarray(demos["actions"], np.float32)}
    params = actor.init(jax.random.key(seed), jnp.zeros((1, obs.shape[1])))
    opt_state = tx.init(params)
    scale = jnp.asarray(scaler.action_half)

    def loss_fn(params, batch):
        return jnp.mean(((actor.apply(params, batch["obs"]) - batch["actions"]) / scale) ** 2)

    @jax.jit
    def run_chunk(params, opt_state, batches):
        def step(carry, batch):
            params, opt_state = carry
            loss, grads = jax.value_and_grad(loss_fn)(params, batch)
            return apply_gradients(tx, params, opt_state, grads), loss

        (params, opt_state), losses = jax.lax.scan(step, (params, opt_state), batches)
        return params, opt_state, losses.mean()

    rng = np.random.default_rng([seed, 3])
    history, done = [], 0
    while done < config.steps:
        n = min(chunk, config.steps - done)
        params, opt_state, loss = run_chunk(params, opt_state, sample_rows(rng, data, (n, config.batch_size)))
        done += n
        history.append({"bc_step": done, "bc_loss": float(loss)})
        if log is not None:
            log(history[-1])
    policy = HostActor(jax.device_get(params), low, high, (scaler.obs_mean, scaler.obs_std))
    return policy, history
