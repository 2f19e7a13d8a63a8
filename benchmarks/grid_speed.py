"""Wall time of grid MaxEnt IRL (paper Sec. IV.B setting) in JAX, beside a dense-transition NumPy version.

Setting: 30 x 30 grid, horizon L = 50 cells, discount 0.9, the paper's 10 expert
trajectories, Adam at 0.01, tabular reward. One iteration = soft value iteration over
L - 1 steps + expected visitation over L - 1 steps + the gradient D - d + one Adam step.

Measured in one run:
  1. JAX: compile time of the 1000-iteration ``lax.scan`` (``lower().compile()``), then the
     median of ``--repeats`` runs of the compiled 1000 iterations; the same for the conv model;
  2. NumPy, written for this comparison the usual way of well-known IRL libraries: a
     dense transition array P[S, A, S], Q = R + gamma * P @ V and d' = einsum(d, pi, P)
     (the einsum ran 2x faster than ``tensordot`` or a flattened matrix-vector product
     here), float64, a Python loop over time steps; ``--numpy-iterations`` iterations are timed
     and extrapolated linearly to 1000;
  3. both gradients at one random reward agree (asserted).

    python benchmarks/grid_speed.py --out benchmarks/results/grid-speed.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from acganirl.grid import (ExpertConfig, MaxEntGridConfig, RewardMapConfig, cell_features, expert_trajectories,
                           generate_reward_map, make_grid_mdp, make_maxent_trainer, maxent_gradient)
from acganirl.rundir import cpu_model


def dense_transitions(next_state: np.ndarray) -> np.ndarray:
    """P[s, a, s'] = 1 where next_state[s, a] = s'."""
    n_states, n_actions = next_state.shape
    p = np.zeros((n_states, n_actions, n_states))
    p[np.arange(n_states)[:, None], np.arange(n_actions)[None, :], next_state] = 1.0
    return p


def numpy_gradient(p, move_penalty, reward, gamma, demo_counts, start, horizon):
    """sum_t (D_t - d_t) with soft value iteration and visitation on the dense P (uniform time weights)."""
    rewards = reward[:, None] + move_penalty
    v = reward.copy()
    policies = []
    for _ in range(horizon - 1):
        q = rewards + gamma * (p @ v)
        top = q.max(axis=1)
        v = top + np.log(np.exp(q - top[:, None]).sum(axis=1))
        policies.insert(0, np.exp(q - v[:, None]))
    d, expected = start, start.copy()
    for pi in policies:
        d = np.einsum("s,sa,sak->k", d, pi, p)
        expected += d
    return demo_counts - expected


def numpy_train(p, move_penalty, gamma, demo_counts, start, horizon, iterations, lr=0.01):
    """The same loop with a NumPy Adam (b1 0.9, b2 0.999, eps 1e-8, as optax's)."""
    reward = np.zeros(p.shape[0])
    m, v = np.zeros_like(reward), np.zeros_like(reward)
    for k in range(1, iterations + 1):
        g = -numpy_gradient(p, move_penalty, reward, gamma, demo_counts, start, horizon)
        m = 0.9 * m + 0.1 * g
        v = 0.999 * v + 0.001 * g * g
        reward -= lr * (m / (1 - 0.9**k)) / (np.sqrt(v / (1 - 0.999**k)) + 1e-8)
    return reward


def time_jax(trainer, states, repeats: int) -> dict:
    start = time.perf_counter()
    compiled = trainer.lower(states).compile()
    compile_s = time.perf_counter() - start
    jax.block_until_ready(compiled(states))  # warm
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(compiled(states))
        runs.append(time.perf_counter() - start)
    return {"compile_s": compile_s, "run_s_median": statistics.median(runs), "run_s_all": runs}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--size", type=int, default=30)
    p.add_argument("--iterations", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--numpy-iterations", type=int, default=20, help="timed, then extrapolated to --iterations")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()

    mdp = make_grid_mdp(args.size)
    reward_map = generate_reward_map(RewardMapConfig(size=args.size, seed=0))
    expert = ExpertConfig()
    states = expert_trajectories(mdp, reward_map.flat, expert).states
    horizon = states.shape[1]
    results = {"load_average_1min_at_start": os.getloadavg()[0], "size": args.size, "horizon": horizon,
               "n_trajectories": int(states.shape[0]), "iterations": args.iterations, "discount": mdp.discount}

    for model in ("tabular", "conv"):
        config = MaxEntGridConfig(reward_model=model, iterations=args.iterations)
        trainer = make_maxent_trainer(mdp, config, cell_features(reward_map))
        results[f"jax_{model}"] = time_jax(trainer, states, args.repeats)
        print(f"jax {model}: compile {results[f'jax_{model}']['compile_s']:.2f} s, "
              f"{args.iterations} iterations {results[f'jax_{model}']['run_s_median']:.3f} s (median)")

    transitions = dense_transitions(np.asarray(mdp.next_state))
    penalty = np.asarray(mdp.move_penalty, np.float64)
    counts = np.zeros((horizon, mdp.n_states))
    np.add.at(counts, (np.broadcast_to(np.arange(horizon), states.shape), np.asarray(states)), 1.0 / states.shape[0])
    start_distribution, demo_counts = counts[0], counts.sum(axis=0)

    probe = np.random.default_rng(0).normal(size=mdp.n_states)
    grad_numpy = numpy_gradient(transitions, penalty, probe, mdp.discount, demo_counts, start_distribution, horizon)
    grad_jax = np.asarray(maxent_gradient(mdp, jnp.asarray(probe, jnp.float32), states))
    np.testing.assert_allclose(grad_jax, grad_numpy, rtol=1e-4, atol=1e-4)
    results["gradient_max_abs_difference"] = float(np.abs(grad_jax - grad_numpy).max())

    start = time.perf_counter()
    numpy_train(transitions, penalty, mdp.discount, demo_counts, start_distribution, horizon, args.numpy_iterations)
    numpy_s = time.perf_counter() - start
    results["numpy_dense"] = {
        "iterations_timed": args.numpy_iterations, "timed_s": numpy_s,
        "per_iteration_ms": 1e3 * numpy_s / args.numpy_iterations,
        "extrapolated_s": numpy_s / args.numpy_iterations * args.iterations,
        "transitions_mib": transitions.nbytes / 2**20,
    }
    results["speedup_tabular_vs_numpy"] = (results["numpy_dense"]["extrapolated_s"]
                                           / results["jax_tabular"]["run_s_median"])
    print(f"numpy dense: {results['numpy_dense']['per_iteration_ms']:.1f} ms per iteration, "
          f"{results['numpy_dense']['extrapolated_s']:.1f} s per {args.iterations} (extrapolated from "
          f"{args.numpy_iterations}); JAX tabular {results['speedup_tabular_vs_numpy']:.0f}x faster; "
          f"gradients agree to {results['gradient_max_abs_difference']:.1e}")

    results["machine"] = {"cpu": cpu_model(), "cpu_count": os.cpu_count(), "platform": platform.platform(),
                          "python": platform.python_version(), "jax": jax.__version__, "numpy": np.__version__,
                          "devices": str(jax.devices())}
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
