"""The one optimiser step every trainer in the project takes, and a trainer state's checkpoint round trip."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax


def apply_gradients(tx: optax.GradientTransformation, params, opt_state, grads):
    """One step of ``tx``: ``(params + tx.update(grads, opt_state, params), new opt_state)``.

    ``grads`` are of the loss to minimise (optax descends); jit-compatible, a pure function of its inputs.
    """
    updates, opt_state = tx.update(grads, opt_state, params)
    return optax.apply_updates(params, updates), opt_state


def trainer_state_dict(state, rng: np.random.Generator) -> dict:
    """A trainer's ``state`` (a struct with ``params``, ``opt_state`` and a PRNG ``key``) and its host
    ``rng`` as plain host values, for a checkpoint."""
    return {"params": jax.device_get(state.params), "opt_state": jax.device_get(state.opt_state),
            "key": np.asarray(jax.random.key_data(state.key)), "rng": rng.bit_generator.state}


def load_trainer_state(state, saved: dict, rng: np.random.Generator):
    """The inverse of :func:`trainer_state_dict`: ``state`` with the saved values; ``rng`` is restored in place."""
    to_jax = lambda tree: jax.tree.map(jnp.asarray, tree)  # noqa: E731
    rng.bit_generator.state = saved["rng"]
    return state.replace(params=to_jax(saved["params"]), opt_state=to_jax(saved["opt_state"]),
                         key=jax.random.wrap_key_data(jnp.asarray(saved["key"])))
