"""Where one jitted update call spends its time, op by op: the matmuls against everything else.

Traces one call of TD3's update (``--steps`` gradient steps under ``lax.scan``, ``--env``'s sizes, batch 256,
256 x 256, policy delay 2) with ``jax.profiler``, reads the time of every op that XLA's CPU runtime ran, and
counts each op's FLOPs from the compiled HLO (a ``dot``, or a library fusion that holds one). Ops are
grouped as matmuls (by their contracted size: the wide 256 x 256 layers against the narrow input and
output layers) and the rest (element-wise fusions, copies, the loop's own control). The matmul rate at
the update's own shape (256 x 256 x 256, many per call) is measured in the same run for comparison.

With ``--compare-flags``, the update's rate is also measured in a fresh process under each of XLA's CPU
backend switches in :data:`FLAG_VARIANTS` (alternating, two rounds), with the first call's losses, which
show whether a switch changed the compiled code at all.

    python benchmarks/update_ops.py --env Walker2d-v5 --compare-flags --out benchmarks/results/update-ops-walker.json
"""

from __future__ import annotations

import argparse
import collections
import glob
import gzip
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

from acganirl.config import AgentConfig
from acganirl.rl.ddpg import DDPG
from critic_layer_norm import SIZES  # noqa: E402  (benchmarks/, run as a script)
from throughput import random_batch, report, small_matmul_rate  # noqa: E402

FLAG_VARIANTS = {
    "default": "",
    "YNNPACK fusions off": "--xla_cpu_experimental_ynn_fusion_type=",
    "XNNPACK on": "--xla_cpu_use_xnnpack=true",
    "oneDNN on": "--xla_cpu_use_onednn=true",
}
"""XLA CPU backend switches tried on the update (``XLA_FLAGS``); jaxlib 0.10.2 accepts all four."""

INSTRUCTION = re.compile(r"%([\w.\-]+) = (\w+)\[([\d,]*)\]")
DOT = re.compile(r"%([\w.\-]+) = \w+\[([\d,]*)\]\S* dot\(%([\w.\-]+), %[\w.\-]+\), lhs_contracting_dims=\{([\d,]*)\}")
CALLS = re.compile(r"%([\w.\-]+) = .* fusion\(.*calls=%([\w.\-]+)")
COMPUTATION = re.compile(r"^%([\w.\-]+) \(.*\{$")


def shape_of(dims: str) -> tuple[int, ...]:
    return tuple(int(d) for d in dims.split(",") if d)


def matmul_ops(hlo: str) -> dict[str, tuple[float, int]]:
    """Each top-level op of the compiled module that is, or holds, a dot: (its FLOPs, its contracted size)."""
    shapes = {name: shape_of(dims) for name, _, dims in INSTRUCTION.findall(hlo)}
    dots_in, computation = collections.defaultdict(list), None
    dots = {}
    for line in hlo.splitlines():
        if m := COMPUTATION.match(line):
            computation = m.group(1)
        if m := DOT.search(line):
            out, lhs, contracting = shape_of(m.group(2)), shapes[m.group(3)], shape_of(m.group(4))
            k = int(np.prod([lhs[d] for d in contracting]))
            dots[m.group(1)] = (2.0 * float(np.prod(out)) * k, k)
            dots_in[computation].append(m.group(1))
    ops = dict(dots)
    for name, called in CALLS.findall(hlo):
        inner = [dots[d] for d in dots_in.get(called, [])]
        if inner:
            ops[name] = (sum(f for f, _ in inner), max(k for _, k in inner))
    return ops


def op_times(trace_dir: str) -> dict[str, tuple[float, int]]:
    """Seconds and count of every op event XLA's CPU runtime recorded in the trace, by op name."""
    trace = json.load(gzip.open(glob.glob(f"{trace_dir}/plugins/profile/*/*.trace.json.gz")[0]))
    totals = collections.defaultdict(lambda: [0.0, 0])
    for e in trace["traceEvents"]:
        if e.get("ph") != "X" or "hlo_op" not in e.get("args", {}) or e["name"].startswith("end:"):
            continue
        totals[e["name"]][0] += e["dur"] / 1e6
        totals[e["name"]][1] += 1
    return {name: (s, n) for name, (s, n) in totals.items()}


def kind_of(name: str, matmul: tuple[float, int] | None) -> str:
    if matmul is not None:
        return "matmul, contracted size >= 64" if matmul[1] >= 64 else "matmul, contracted size < 64"
    if name.startswith(("copy", "bitcast", "wrapped_pad", "slice")):
        return "copies, slices, pads"
    if name.startswith(("while", "conditional", "call")):
        return "loop control"
    return "element-wise fusions and the rest"


def breakdown(agent: DDPG, batch: dict, obs_dim: int, steps: int) -> dict:
    stats = (np.zeros(obs_dim, np.float32), np.ones(obs_dim, np.float32))
    state = agent.init(jax.random.key(0))
    hlo = agent.update.lower(state, batch, stats).compile().as_text()
    for _ in range(2):  # compile, then one warm call
        state, metrics = agent.update(state, batch, stats)
        jax.block_until_ready(metrics)
    with tempfile.TemporaryDirectory() as trace_dir:
        jax.profiler.start_trace(trace_dir)
        start = time.perf_counter()
        state, metrics = agent.update(state, batch, stats)
        jax.block_until_ready(metrics)
        call_s = time.perf_counter() - start
        jax.profiler.stop_trace()
        times = op_times(trace_dir)
    matmuls = matmul_ops(hlo)
    kinds = collections.defaultdict(lambda: {"seconds": 0.0, "ops": 0, "gflop": 0.0})
    for name, (seconds, count) in times.items():
        kind = kinds[kind_of(name, matmuls.get(name))]
        kind["seconds"] += seconds
        kind["ops"] += count
        kind["gflop"] += matmuls.get(name, (0.0, 0))[0] * count / 1e9
    ops_s = sum(k["seconds"] for k in kinds.values())
    for kind in kinds.values():
        kind["share_of_op_time"] = kind["seconds"] / ops_s
        kind["gflop_per_s"] = kind["gflop"] / kind["seconds"] if kind["gflop"] else None
    return {"call_seconds": call_s, "op_seconds": ops_s, "ms_per_gradient_step": 1e3 * call_s / steps,
            "ops_per_gradient_step": sum(k["ops"] for k in kinds.values()) / steps,
            "kinds": dict(sorted(kinds.items(), key=lambda kv: -kv[1]["seconds"]))}


def rate_in_process(env: str, layer_norm: bool, steps: int, flags: str) -> dict:
    """The update's best rate over 4 calls, in a fresh process under ``XLA_FLAGS=flags``."""
    cmd = [sys.executable, __file__, "--env", env, "--steps", str(steps), "--rate-only"] + (
        ["--layer-norm"] if layer_norm else [])
    out = subprocess.run(cmd, env=dict(os.environ, XLA_FLAGS=flags), capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def update_rate(agent: DDPG, batch: dict, obs_dim: int, steps: int, calls: int = 4) -> dict:
    stats = (np.zeros(obs_dim, np.float32), np.ones(obs_dim, np.float32))
    state, first = agent.update(agent.init(jax.random.key(0)), batch, stats)
    seconds = []
    for _ in range(calls):
        start = time.perf_counter()
        state, metrics = agent.update(state, batch, stats)
        jax.block_until_ready(metrics)
        seconds.append(time.perf_counter() - start)
    return {"best_steps_per_s": steps / min(seconds),
            "first_call_losses": {k: float(v) for k, v in jax.device_get(first).items()}}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Walker2d-v5", choices=sorted(SIZES))
    p.add_argument("--steps", type=int, default=200, help="gradient steps in the traced call")
    p.add_argument("--layer-norm", action="store_true", help="LayerNorm in the critic")
    p.add_argument("--compare-flags", action="store_true")
    p.add_argument("--rate-only", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    obs_dim, act_dim = SIZES[args.env]
    agent = DDPG(AgentConfig(td3=True, critic_layer_norm=args.layer_norm), obs_dim=obs_dim,
                 low=-np.ones(act_dim), high=np.ones(act_dim))
    batch = random_batch(agent, args.steps, obs_dim, act_dim, np.random.default_rng(0))
    if args.rate_only:
        print(json.dumps(update_rate(agent, batch, obs_dim, args.steps)))
        return
    results = {"setting": {"env": args.env, "td3": True, "batch": 256, "hidden": [256, 256],
                           "critic_layer_norm": args.layer_norm, "steps_in_call": args.steps},
               "load_average_at_start": os.getloadavg()[0],
               "matmul_256_gflop_per_s": small_matmul_rate(),
               "update": breakdown(agent, batch, obs_dim, args.steps)}
    if args.compare_flags:
        rates = collections.defaultdict(list)
        for _ in range(2):
            for name, flags in FLAG_VARIANTS.items():
                rates[name].append(rate_in_process(args.env, args.layer_norm, 1000, flags))
        results["xla_flags"] = {name: {"flags": FLAG_VARIANTS[name],
                                       "best_steps_per_s": [r["best_steps_per_s"] for r in runs],
                                       "first_call_losses": runs[0]["first_call_losses"]}
                                for name, runs in rates.items()}
    report(results, args.out)


if __name__ == "__main__":
    main()
