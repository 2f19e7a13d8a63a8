"""Do several seeds of one setting train faster in one process (vmapped updates) than in one process each?

The bench's local runner gives every run its own process (``--workers N``). The
alternative is one process that steps N environments and runs one jitted update
``jax.vmap``-ed over N stacked learner states, so XLA sees N-times-wider work
and the per-call overhead is paid once. This script measures both on the same
DDPG hot path as :class:`acganirl.rl.learner.Learner`: environment steps,
acting with the numpy host actor plus Gaussian noise, a replay array, and one
update call of ``--train-every`` gradient steps (batch 256, 256x256 networks)
per ``--train-every`` environment steps of every seed.

Each layout ``PxK`` in ``--layouts`` starts P worker processes together, each
training K seeds with a vmapped update (K = 1 is the runner's own layout: one
run per process). Reported: seed-steps per second summed over all seeds (a
seed-step is one env step and one gradient step), over the slowest worker's
steady-state time (after its first, compiling update call). With ``--pin`` every layout of several
processes is measured four times, unpinned, pinned, pinned, unpinned, pinned meaning each process on its own
CPUs as ``acganirl bench --workers P`` pins its workers (:func:`acganirl.bench.runner.cpu_slots`).

    python benchmarks/vmapped_seeds.py --env Hopper-v5 --layouts 1x1 2x1 1x2 4x1 2x2 1x4 \
        --out benchmarks/results/vmapped-seeds.json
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

import numpy as np

from acganirl.bench.runner import blas_threads, cpu_slots


def worker(env_id: str, n_seeds: int, steps: int, train_every: int, warmup: int) -> dict:
    """One process: ``n_seeds`` learners with a vmapped update; returns its timing."""
    import gymnasium as gym
    import jax

    from acganirl.config import AgentConfig
    from acganirl.rl.ddpg import DDPG
    from acganirl.rl.policy import HostActor

    envs = [gym.make(env_id) for _ in range(n_seeds)]
    obs_dim, act_dim = envs[0].observation_space.shape[0], envs[0].action_space.shape[0]
    low, high = envs[0].action_space.low, envs[0].action_space.high
    agent = DDPG(AgentConfig(td3=False, batch_size=256, hidden=(256, 256)), obs_dim, low, high)
    keys = jax.random.split(jax.random.key(0), n_seeds)
    if n_seeds == 1:  # the runner's layout: the learner's own update, no vmap
        state = agent.init(keys[0])
        def update(state, batch, stats):
            return agent.update(state, jax.tree.map(lambda x: x[0], batch), stats)
        def seed_params(params, i):
            return params
    else:
        state = jax.vmap(agent.init)(keys)
        update = jax.jit(jax.vmap(agent._update, in_axes=(0, 0, None)), donate_argnums=0)
        def seed_params(params, i):
            return jax.tree.map(lambda x: x[i], params)
    stats = (np.zeros(obs_dim, np.float32), np.ones(obs_dim, np.float32))

    total = warmup + steps
    buf = {"obs": np.zeros((n_seeds, total, obs_dim), np.float32), "actions": np.zeros((n_seeds, total, act_dim), np.float32),
           "rewards": np.zeros((n_seeds, total), np.float32), "next_obs": np.zeros((n_seeds, total, obs_dim), np.float32),
           "terminated": np.zeros((n_seeds, total), np.float32)}
    rng = np.random.default_rng(0)
    obs = [env.reset(seed=i)[0] for i, env in enumerate(envs)]
    scale = 0.1 * (high - low) / 2

    def actors():
        params = jax.device_get(state.actor_params)
        return [HostActor(seed_params(params, i), low, high) for i in range(n_seeds)]

    host = actors()
    t = 0
    start = None
    while t < total:
        if t == warmup + train_every:  # the first update call (compilation) is behind us
            start = time.perf_counter()
        for i, env in enumerate(envs):
            action = np.clip(host[i](obs[i]) + scale * rng.normal(size=act_dim), low, high)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            for name, value in (("obs", obs[i]), ("actions", action), ("rewards", reward),
                                ("next_obs", next_obs), ("terminated", float(terminated))):
                buf[name][i, t] = value
            obs[i] = env.reset()[0] if terminated or truncated else next_obs
        t += 1
        if t >= warmup and t % train_every == 0:
            shape = (n_seeds,) + agent.batch_shape(train_every)
            idx = rng.integers(0, t, size=shape)
            seed_axis = np.arange(n_seeds).reshape((n_seeds,) + (1,) * (len(shape) - 1))
            batch = {name: array[seed_axis, idx] for name, array in buf.items()}
            state, metrics = update(state, batch, stats)
            jax.block_until_ready(metrics)
            host = actors()
    elapsed = time.perf_counter() - start
    measured = total - warmup - train_every
    return {"seeds": n_seeds, "steps_per_seed": measured, "elapsed_s": elapsed}


def launch(args, n_seeds: int, cpus: tuple[int, ...] | None = None) -> subprocess.Popen:
    """A worker process; pinned to ``cpus`` as the bench pins its workers (affinity, and BLAS threads to match)."""
    cmd = [sys.executable, __file__, "--worker", str(n_seeds), "--env", args.env, "--steps", str(args.steps),
           "--train-every", str(args.train_every), "--warmup", str(args.warmup)]
    if cpus is not None:
        cmd += ["--cpus", ",".join(map(str, cpus))]
    with blas_threads(cpus):
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)


def gather(procs) -> list[dict]:
    out = []
    for proc in procs:
        stdout, _ = proc.communicate()
        if proc.returncode != 0:
            raise SystemExit(f"a worker failed with exit code {proc.returncode}")
        out.append(json.loads(stdout.strip().splitlines()[-1]))
    return out


def seed_steps_per_s(workers: list[dict]) -> float:
    """Seed-steps of all workers over the slowest worker's time (the workers ran together)."""
    return sum(w["seeds"] * w["steps_per_seed"] for w in workers) / max(w["elapsed_s"] for w in workers)


def parse_layout(text: str) -> tuple[int, int]:
    try:
        processes, seeds = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise SystemExit(f"layout {text!r} is not PxK (processes x seeds per process), e.g. 2x2") from None
    if processes < 1 or seeds < 1:
        raise SystemExit(f"layout {text!r}: P and K must be at least 1")
    return processes, seeds


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--layouts", nargs="+", default=["1x1", "2x1", "1x2", "4x1", "2x2", "1x4"],
                   help="PxK: P processes of K vmapped seeds each")
    p.add_argument("--steps", type=int, default=5_000, help="env steps per seed (after warm-up and the first call)")
    p.add_argument("--train-every", type=int, default=1_000, help="env steps (= gradient steps) per update call")
    p.add_argument("--warmup", type=int, default=1_000, help="env steps before the first update")
    p.add_argument("--pin", action="store_true", help="also measure each layout of several processes pinned")
    p.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--cpus", default=None, help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    if args.worker is not None:
        if args.cpus:  # before the worker imports jax, as the bench's workers do
            os.sched_setaffinity(0, {int(c) for c in args.cpus.split(",")})
        print(json.dumps(worker(args.env, args.worker, args.steps + args.train_every, args.train_every, args.warmup)))
        return

    import jax

    results = {"env": args.env, "batch_size": 256, "hidden": [256, 256], "train_every": args.train_every,
               "steps_per_seed": args.steps, "warmup": args.warmup, "jax": jax.__version__,
               "machine": f"{platform.machine()}, {os.cpu_count()} cores", "rows": []}
    for layout in args.layouts:
        processes, seeds = parse_layout(layout)
        slots = cpu_slots(processes)
        # unpinned, pinned, pinned, unpinned: neither setting always goes first
        for pinned in (False, True, True, False) if args.pin and slots[0] is not None else (False,):
            rate = seed_steps_per_s(gather([launch(args, seeds, slot if pinned else None) for slot in slots]))
            results["rows"].append({"layout": layout, "processes": processes, "seeds_per_process": seeds,
                                    "pinned": pinned, "seed_steps_per_s": rate})
            print(f"{processes} process(es) x {seeds} vmapped seed(s){', pinned' if pinned else ''}: "
                  f"{rate:.0f} seed-steps/s", flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
