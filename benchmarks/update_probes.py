"""Three ways to make the update cheaper without changing what it learns, each timed against the code as it is.

1. **bfloat16 compute.** A 2048-wide matmul and 256-wide chained ones in float32 and bfloat16, and a
   256 x 256 MLP's jitted regression update (Adam, batch 256, 100 steps per call) with its Dense layers in
   either dtype (parameters stay float32).
2. **One flattened Adam** (``optax.flatten``: one vector of every parameter instead of one per leaf) for
   the actor and the critic of DDPG and of TD3 with LayerNorm critics (the few-demo preset's), at Hopper-v5's
   sizes, the two versions alternating in one process.
3. **D's gradient penalty** (``adversarial/discriminator.py``) written as the gradient of the summed logits,
   one backward pass over the batch, against the per-pair vmapped gradient it uses; the two are equal
   because every pair's logit depends on that pair's input only.

    python benchmarks/update_probes.py --out benchmarks/results/update-probes.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax

sys.path.insert(0, str(Path(__file__).parent))
from throughput import alternating_rates, best_of, random_batch, report  # noqa: E402

from acganirl.adversarial.discriminator import Discriminator, gradient_penalty  # noqa: E402
from acganirl.config import AgentConfig  # noqa: E402
from acganirl.rl.ddpg import DDPG  # noqa: E402


def seconds_per_call(fn, *args, calls: int) -> float:
    """The best of ``calls`` timed calls of the jitted ``fn`` after one that compiles it."""
    jax.block_until_ready(fn(*args))
    return best_of(lambda: jax.block_until_ready(fn(*args)), calls)


def compute_dtype(steps: int = 100) -> dict:
    results = {}
    for dtype in (jnp.float32, jnp.bfloat16):
        name = jnp.dtype(dtype).name
        big = jnp.ones((2048, 2048), dtype)
        small = jnp.ones((256, 256), dtype)
        chain = jax.jit(lambda a: jax.lax.fori_loop(0, 100, lambda i, h: jnp.tanh(h @ a), a))
        square = jax.jit(lambda a: a @ a)
        results[f"matmul_2048_gflops_{name}"] = 2 * 2048**3 / seconds_per_call(square, big, calls=10) / 1e9
        results[f"matmul_256_chained_gflops_{name}"] = 200 * 256**3 / seconds_per_call(chain, small, calls=20) / 1e9

        class MLP(nn.Module):
            @nn.compact
            def __call__(self, x):
                for width in (256, 256):
                    x = nn.relu(nn.Dense(width, dtype=dtype)(x))
                return nn.Dense(1, dtype=dtype)(x)[..., 0]

        net, tx = MLP(), optax.adam(1e-3)
        params = net.init(jax.random.key(0), jnp.zeros((1, 20)))
        inputs = jax.random.normal(jax.random.key(1), (steps, 256, 20))
        targets = jnp.zeros((steps, 256))

        def step(carry, batch):
            params, opt = carry
            grads = jax.grad(lambda p: jnp.mean((net.apply(p, batch[0]).astype(jnp.float32) - batch[1]) ** 2))(params)
            updates, opt = tx.update(grads, opt, params)
            return (optax.apply_updates(params, updates), opt), None

        update = jax.jit(lambda p, o: jax.lax.scan(step, (p, o), (inputs, targets))[0])
        seconds = seconds_per_call(update, params, tx.init(params), calls=10)
        results[f"mlp_update_ms_per_step_{name}"] = 1e3 * seconds / steps
    return results


def flattened_adam(rounds: int, steps: int = 1000) -> dict:
    obs_dim, act_dim = 11, 3
    low, high = -np.ones(act_dim, np.float32), np.ones(act_dim, np.float32)
    results = {}
    configs = {"ddpg": AgentConfig(td3=False), "td3_layer_norm": AgentConfig(td3=True, critic_layer_norm=True)}
    for label, cfg in configs.items():
        plain, flat = DDPG(cfg, obs_dim, low, high), DDPG(cfg, obs_dim, low, high)
        flat.actor_tx = optax.flatten(optax.adam(cfg.actor_lr))
        flat.critic_tx = optax.flatten(optax.adam(cfg.critic_lr))
        batch = random_batch(plain, steps, obs_dim, act_dim, np.random.default_rng(0))
        first, rates = alternating_rates({"per_leaf": plain, "flattened": flat}, batch, steps, obs_dim, rounds)
        results[label] = {"rates": rates, "first_call_metrics": first}
    return results


def penalty_forms(steps: int = 100, batch: int = 256) -> dict:
    net, obs_dim, act_dim = Discriminator((256, 256)), 11, 3
    params = net.init(jax.random.key(0), jnp.zeros((1, obs_dim)), jnp.zeros((1, act_dim)))
    keys = jax.random.split(jax.random.key(2), 4)
    pairs = lambda k_obs, k_act: {"obs": jax.random.normal(k_obs, (batch, obs_dim)),  # noqa: E731
                                  "actions": jax.random.normal(k_act, (batch, act_dim))}
    expert, generated = pairs(keys[0], keys[1]), pairs(keys[2], keys[3])

    def summed_form(logit_fn, expert, generated, key):
        eps = jax.random.uniform(key, expert["obs"].shape[:-1] + (1,))
        mix = jax.tree.map(lambda e, g: eps * e + (1 - eps) * g, expert, generated)
        g_obs, g_act = jax.grad(lambda o, a: logit_fn(o, a).sum(), argnums=(0, 1))(mix["obs"], mix["actions"])
        norm = jnp.sqrt(jnp.sum(g_obs**2, -1) + jnp.sum(g_act**2, -1) + 1e-12)
        return jnp.mean((norm - 1.0) ** 2)

    results = {}
    for name, penalty in (("vmapped", gradient_penalty), ("summed", summed_form)):
        def loss(p, key, penalty=penalty):
            return penalty(lambda o, a: net.apply(p, o, a), expert, generated, key)

        def descend(p, loss=loss):
            def step(p, key):
                return jax.tree.map(lambda w, g: w - 1e-4 * g, p, jax.grad(loss)(p, key)), None
            return jax.lax.scan(step, p, jax.random.split(jax.random.key(3), steps))[0]

        results[name] = {"ms_per_step": 1e3 * seconds_per_call(jax.jit(descend), params, calls=10) / steps,
                         "penalty": float(loss(params, jax.random.key(5)))}
    return results


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=6, help="alternating calls per version of the flattened-Adam probe")
    p.add_argument("--out", type=Path)
    args = p.parse_args()
    results = {"compute_dtype": compute_dtype(), "flattened_adam": flattened_adam(args.rounds),
               "gradient_penalty": penalty_forms()}
    report(results, args.out)


if __name__ == "__main__":
    main()
