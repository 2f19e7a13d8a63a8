"""Training throughput of the DDPG learner on Hopper-v5, beside the machine's matmul rate and SB3's DDPG.

Setting (the issue's): one update per environment step (one critic step and
one actor step, no policy delay), batch 256, two hidden layers of 256, plain
DDPG. ``--train-every`` environment steps are collected between jitted update
calls, and each call runs that many gradient steps under ``lax.scan``.

Measured in one run, in this order:
  1. a large float32 matmul (``--matmul-size``) under jit: the machine's dense rate;
  2. float32 matmuls at the update's own shape (256 x 256 x 256), many per jit call;
  3. the update alone: ``train_every`` gradient steps per call on a pre-sampled batch,
     its FLOPs from XLA's cost analysis of one step;
  4. the full learner (env steps + acting + buffer + updates), steady state after
     the first compiled call, evaluation off;
  5. with ``--peers-python`` (a venv of ``requirements-sb3.txt``): the learner with TD3, then the
     peers at the same setting for the same number of steps (``peer_rate.py``): Stable-Baselines3
     DDPG and TD3 and sbx DDPG and TD3 at one update per env step (train_freq 1, gradient_steps 1),
     and sbx at the learner's own layout (``--train-every`` env steps, then as many gradient steps).

    python benchmarks/throughput.py --peers-python .venv-sb3/bin/python --out benchmarks/results/throughput.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from acganirl.config import AgentConfig, TrainConfig
from acganirl.rl.ddpg import DDPG
from acganirl.rl.learner import Learner

HERE = Path(__file__).resolve().parent


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def matmul_rate(n: int, repeats: int = 5) -> float:
    a = jnp.asarray(np.random.default_rng(0).normal(size=(n, n)), jnp.float32)
    f = jax.jit(lambda x: x @ x)
    f(a).block_until_ready()
    return 2 * n**3 / best_of(lambda: f(a).block_until_ready(), repeats) / 1e9


def small_matmul_rate(size: int = 256, count: int = 2000) -> float:
    """Matmuls of the update's shape, chained under one jit call (as the update runs them)."""
    w = jnp.asarray(np.random.default_rng(0).normal(size=(size, size)) / size, jnp.float32)
    x = jnp.asarray(np.random.default_rng(1).normal(size=(size, size)), jnp.float32)
    f = jax.jit(lambda x: jax.lax.fori_loop(0, count, lambda i, h: jnp.tanh(h @ w), x))
    f(x).block_until_ready()
    return 2 * size**3 * count / best_of(lambda: f(x).block_until_ready(), 3) / 1e9


def report(results: dict, out: Path | None) -> None:
    """Print ``results`` as JSON and, with ``out``, write them there (its folder made if needed)."""
    print(json.dumps(results, indent=1))
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(results, indent=1) + "\n")


def random_batch(agent: DDPG, steps: int, obs_dim: int, act_dim: int, rng: np.random.Generator) -> dict:
    """A pre-sampled batch of random transitions for ``steps`` gradient steps of ``agent``'s update."""
    shape = agent.batch_shape(steps)
    return {"obs": rng.normal(size=shape + (obs_dim,)).astype(np.float32),
            "actions": rng.uniform(-1, 1, shape + (act_dim,)).astype(np.float32),
            "rewards": rng.normal(size=shape).astype(np.float32),
            "next_obs": rng.normal(size=shape + (obs_dim,)).astype(np.float32),
            "terminated": np.zeros(shape, np.float32)}


def update_rate(agent: DDPG, obs_dim: int, act_dim: int, steps_per_call: int, calls: int) -> tuple[float, float]:
    """(gradient steps per second, GFLOP/s) of the jitted update alone."""
    rng = np.random.default_rng(0)
    batch_for = lambda n: random_batch(agent, n, obs_dim, act_dim, rng)  # noqa: E731
    stats = (np.zeros(obs_dim, np.float32), np.ones(obs_dim, np.float32))
    state = agent.init(jax.random.key(0))
    cost = jax.jit(agent._update).lower(state, batch_for(1), stats).compile().cost_analysis()
    flops_per_step = (cost[0] if isinstance(cost, list) else cost)["flops"]
    batch = batch_for(steps_per_call)
    state, m = agent.update(state, batch, stats)
    jax.block_until_ready(m)
    start = time.perf_counter()
    for _ in range(calls):
        state, m = agent.update(state, batch, stats)
        jax.block_until_ready(m)
    elapsed = time.perf_counter() - start
    steps_per_s = steps_per_call * calls / elapsed
    return steps_per_s, steps_per_s * flops_per_step / 1e9, flops_per_step


def alternating_rates(agents: dict[str, DDPG], batch: dict, steps: int, obs_dim: int,
                      rounds: int) -> tuple[dict, dict]:
    """Each agent's update on the same pre-sampled ``batch`` of ``steps`` gradient steps, one call per agent per
    round, alternating, so all see the same machine: (the first call's metrics, which also compiles, and the best
    and median gradient steps per second over ``rounds`` calls), by agent name."""
    stats = (np.zeros(obs_dim, np.float32), np.ones(obs_dim, np.float32))
    states, first_call, seconds = {}, {}, {name: [] for name in agents}
    for name, agent in agents.items():
        states[name], metrics = agent.update(agent.init(jax.random.key(0)), batch, stats)
        first_call[name] = {k: float(v) for k, v in metrics.items()}
    for _ in range(rounds):
        for name, agent in agents.items():
            start = time.perf_counter()
            states[name], metrics = agent.update(states[name], batch, stats)
            jax.block_until_ready(metrics)
            seconds[name].append(time.perf_counter() - start)
    rates = {name: {"best_steps_per_s": steps / min(s), "median_steps_per_s": steps / float(np.median(s))}
             for name, s in seconds.items()}
    return first_call, rates


def batch_scaling(obs_dim: int, act_dim: int, low, high, batches=(64, 256, 1024), steps: int = 500) -> dict:
    """Milliseconds per gradient step at several batch sizes, and the per-step cost that does not
    grow with the batch (the intercept of a line through the two largest): optimiser and target
    updates over every parameter, and per-operation overhead."""
    ms = {}
    for b in batches:
        agent = DDPG(AgentConfig(td3=False, batch_size=b), obs_dim, low, high)
        ups, _, _ = update_rate(agent, obs_dim, act_dim, steps, 3)
        ms[b] = 1e3 / ups
    (b1, t1), (b2, t2) = sorted(ms.items())[-2:]
    slope = (t2 - t1) / (b2 - b1)
    return {"ms_per_step": ms, "fixed_ms_per_step": t1 - slope * b1, "ms_per_sample": slope}


def acting_cost(agent: DDPG, obs_dim: int, calls: int = 3000) -> tuple[float, float]:
    """Microseconds per single-observation action: the numpy host actor and a jitted call."""
    from acganirl.rl.policy import HostActor

    state = agent.init(jax.random.key(0))
    obs = np.zeros(obs_dim, np.float32)
    stats = (np.zeros(obs_dim, np.float32), np.ones(obs_dim, np.float32))
    host = HostActor(jax.device_get(state.actor_params), agent.low, agent.high)
    np.asarray(agent.act(state, obs, stats))
    numpy_us = best_of(lambda: [host(obs) for _ in range(calls)], 3) / calls * 1e6
    jit_us = best_of(lambda: [np.asarray(agent.act(state, obs, stats)) for _ in range(calls)], 3) / calls * 1e6
    return numpy_us, jit_us


def learner_rate(env_id: str, total: int, train_every: int, learning_starts: int, td3: bool = False) -> dict:
    cfg = TrainConfig(env_id=env_id, total_steps=total, learning_starts=learning_starts, train_every=train_every,
                      eval_every=10**9, progress=False, agent=AgentConfig(td3=td3, batch_size=256, hidden=(256, 256)))
    learner = Learner(cfg)
    while learner.t < learning_starts + train_every:  # random phase and the first (compiling) update call
        learner.step()
    t0, n0 = time.perf_counter(), learner.t
    update_time = 0.0
    train = learner.train

    def timed_train(n):
        nonlocal update_time
        s = time.perf_counter()
        out = train(n)
        update_time += time.perf_counter() - s
        return out

    learner.train = timed_train
    while learner.t < total:
        learner.step()
    elapsed = time.perf_counter() - t0
    steps = learner.t - n0
    return {"steps_per_s": steps / elapsed, "steps": steps, "update_share": update_time / elapsed,
            "host_us_per_step": (elapsed - update_time) / steps * 1e6}


PEERS = (("sb3", "ddpg", 1, 1), ("sb3", "td3", 1, 1), ("sbx", "ddpg", 1, 1), ("sbx", "td3", 1, 1))
"""(library, algorithm, train_freq, gradient_steps) of the peer rows; sbx also runs at the learner's layout."""


def peer_rate(python: str, library: str, algo: str, env_id: str, total: int, learning_starts: int,
              train_freq: int, gradient_steps: int) -> dict:
    """One peer row, in a subprocess of the benchmark-only venv (``peer_rate.py``)."""
    out = subprocess.run([python, str(HERE / "peer_rate.py"), "--library", library, "--algo", algo, "--env", env_id,
                          "--total", str(total), "--learning-starts", str(learning_starts), "--train-freq",
                          str(train_freq), "--gradient-steps", str(gradient_steps)],
                         capture_output=True, text=True, timeout=3600)
    if out.returncode != 0:
        raise SystemExit(f"{library} {algo} benchmark failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--steps", type=int, default=10_000, help="measured environment steps (after warm-up)")
    p.add_argument("--train-every", type=int, default=1_000, help="env steps (= gradient steps) per jit call")
    p.add_argument("--learning-starts", type=int, default=1_000)
    p.add_argument("--matmul-size", type=int, default=4096)
    p.add_argument("--scan-unroll", type=int, default=AgentConfig().scan_unroll)
    p.add_argument("--batch-scaling", action="store_true", help="also time the update at batch 64, 256 and 1024")
    p.add_argument("--skip-learner", action="store_true", help="measure the matmuls and the update only")
    p.add_argument("--sb3-python", "--peers-python", dest="peers_python", default=None,
                   help="python of the benchmark-only venv (benchmarks/requirements-sb3.txt: SB3, torch, sbx)")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()

    results = {"env": args.env, "scan_unroll": args.scan_unroll, "batch_size": 256, "hidden": [256, 256], "updates_per_env_step": 1,
               "env_steps_per_jit_call": args.train_every, "jax": jax.__version__, "devices": str(jax.devices()),
               "machine": f"{platform.machine()}, {os.cpu_count()} cores"}
    results["matmul_gflops_large"] = matmul_rate(args.matmul_size)
    print(f"float32 matmul {args.matmul_size}^3: {results['matmul_gflops_large']:.0f} GFLOP/s", flush=True)
    results["matmul_gflops_256"] = small_matmul_rate()
    print(f"float32 matmul 256^3 (chained): {results['matmul_gflops_256']:.0f} GFLOP/s", flush=True)

    env = __import__("gymnasium").make(args.env)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    agent = DDPG(AgentConfig(td3=False, scan_unroll=args.scan_unroll), obs_dim, env.action_space.low, env.action_space.high)
    ups, gflops, flops = update_rate(agent, obs_dim, act_dim, args.train_every, max(3, args.steps // args.train_every))
    results.update(update_steps_per_s=ups, update_gflops=gflops, update_mflop_per_step=flops / 1e6)
    print(f"update alone: {ups:.0f} gradient steps/s, {flops / 1e6:.0f} MFLOP each, {gflops:.0f} GFLOP/s", flush=True)

    if args.batch_scaling:
        scaling = batch_scaling(obs_dim, act_dim, env.action_space.low, env.action_space.high)
        results["batch_scaling"] = scaling
        at256 = scaling["ms_per_step"][256]
        print("update ms/step by batch size: " + ", ".join(f"{b}: {t:.2f}" for b, t in scaling["ms_per_step"].items())
              + f"; batch-independent part {scaling['fixed_ms_per_step']:.2f} ms ({scaling['fixed_ms_per_step'] / at256:.0%}"
              " of a batch-256 step)", flush=True)
    numpy_us, jit_us = acting_cost(agent, obs_dim)
    results.update(act_us_numpy=numpy_us, act_us_jit=jit_us)
    print(f"acting on one observation: numpy host actor {numpy_us:.1f} us, jitted call {jit_us:.1f} us", flush=True)
    if args.skip_learner:
        write(results, args.out)
        return
    lr = learner_rate(args.env, args.learning_starts + args.train_every + args.steps, args.train_every, args.learning_starts)
    results["acganirl"] = lr
    print(f"acganirl learner: {lr['steps_per_s']:.0f} env steps/s (update {lr['update_share']:.0%} of the time, "
          f"host {lr['host_us_per_step']:.0f} us/step)", flush=True)

    if args.peers_python:
        td3 = learner_rate(args.env, args.learning_starts + args.train_every + args.steps, args.train_every,
                           args.learning_starts, td3=True)
        results["acganirl_td3"] = td3
        print(f"acganirl learner, TD3: {td3['steps_per_s']:.0f} env steps/s", flush=True)
        ours = {"ddpg": lr["steps_per_s"], "td3": td3["steps_per_s"]}
        layouts = [*PEERS, *((lib, algo, args.train_every, args.train_every) for lib, algo, *_ in PEERS if lib == "sbx")]
        results["peers"] = []
        for library, algo, freq, grads in layouts:
            row = peer_rate(args.peers_python, library, algo, args.env, args.learning_starts + args.steps,
                            args.learning_starts, freq, grads)
            row["acganirl_speedup"] = ours[algo] / row["steps_per_s"]
            results["peers"].append(row)
            print(f"{library} {algo.upper()} (train_freq {freq}, gradient_steps {grads}): {row['steps_per_s']:.0f} env "
                  f"steps/s ({row['versions']}); acganirl {algo.upper()} is {row['acganirl_speedup']:.2f}x", flush=True)
    write(results, args.out)


def write(results: dict, out: Path | None) -> None:
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results))


if __name__ == "__main__":
    sys.exit(main())
