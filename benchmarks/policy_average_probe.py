"""Does an average of the actor's parameters hold what the actor reaches?

One generator run of a pipeline preset (default: few-demo, Hopper-v5-strong, one episode) in which
several exponential moving averages of the actor's parameters are kept beside it, one per rate,
and every evaluation scores each of them (and the TD3 target actor) on the same episode seeds as
the online actor. The averages are read, never trained on, so one run compares them all.

    python benchmarks/policy_average_probe.py --out /tmp/probe --rates 1e-3 2e-4 1e-4

Writes ``probe.csv`` (interactions, policy, return mean and std) and ``probe.png`` in ``--out`` beside
the run; ``--plot-only`` redraws the figure from an existing ``probe.csv``.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import jax
import numpy as np

from acganirl.envs import EVAL_SEED_OFFSET, evaluate
from acganirl.pipeline import Pipeline
from acganirl.presets import preset_config
from acganirl.rl.learner import Learner, blend_average
from acganirl.rl.policy import HostActor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--demo-set", default="Hopper-v5-strong")
    parser.add_argument("--preset", default="few-demo")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=150_000, help="generator interactions")
    parser.add_argument("--rates", type=float, nargs="+", default=[1e-3, 2e-4, 1e-4],
                        help="Polyak rates per actor gradient step")
    parser.add_argument("--plot-only", action="store_true")
    args = parser.parse_args()
    if args.plot_only:
        plot(args.out / "probe.csv", args.out / "probe.png")
        return

    averages: dict[float, object] = {}
    rows: list[dict] = []
    original_train, original_evaluate = Learner.train, Learner.evaluate_and_log

    def train(self, n_critic_steps):
        metrics = original_train(self, n_critic_steps)
        actor_steps = n_critic_steps // self.config.agent.actor_every
        for rate in args.rates:
            if rate not in averages:
                averages[rate] = jax.tree.map(np.array, self.state.actor_params)
            beta = 1.0 - (1.0 - rate) ** actor_steps  # the per-step average applied once per call
            averages[rate] = blend_average(self.state.actor_params, averages[rate], beta)
        return metrics

    def evaluate_and_log(self):
        row = original_evaluate(self)
        stats = self.normalizer.stats()
        policies = {"online": self.online_policy(), "target": HostActor(jax.device_get(self.state.actor_target),
                                                                         self.agent.low, self.agent.high, stats)}
        for rate, params in averages.items():
            policies[f"ema{rate:g}"] = HostActor(jax.device_get(params), self.agent.low, self.agent.high, stats)
        for name, policy in policies.items():  # the online actor too: a preset's own policy_average is what row holds
            result = evaluate(policy, self.eval_env, self.config.eval_episodes, self.config.seed + EVAL_SEED_OFFSET)
            rows.append({"interactions": row["interactions"], "policy": name, "return_mean": result.mean,
                         "return_std": result.std})
        line = "  ".join(f"{r['policy']} {r['return_mean']:.0f}" for r in rows[-len(policies):])
        print(f"{row['interactions']:>7}  {line}", flush=True)
        write(args.out / "probe.csv", rows)
        return row

    Learner.train, Learner.evaluate_and_log = train, evaluate_and_log
    config = preset_config(args.preset, algo="ac-gan-irl", env_id=args.env, seed=args.seed, demo_set=args.demo_set,
                           n_demos=1, expert_level="set", total_steps=2 * args.steps)
    config = config.replace(generator_steps=args.steps)
    pipeline = Pipeline(config, args.out / "run", overwrite=True)
    pipeline.run_generator()
    plot(args.out / "probe.csv", args.out / "probe.png")


def plot(csv_path: Path, png_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with csv_path.open() as f:
        rows = list(csv.DictReader(f))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name in dict.fromkeys(row["policy"] for row in rows):
        mine = [row for row in rows if row["policy"] == name]
        x = [int(row["interactions"]) for row in mine]
        y = [float(row["return_mean"]) for row in mine]
        style = dict(color="black", lw=1.0, alpha=0.6) if name == "online" else dict(lw=1.4)
        ax.plot(x, y, label=name, **style)
    ax.set_xlabel("generator interactions")
    ax.set_ylabel("evaluation return (5 episodes)")
    ax.set_title("the online actor and averages of its parameters, one run")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)
    plt.close(fig)


def write(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


if __name__ == "__main__":
    main()
