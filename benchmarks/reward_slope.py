"""How much does each learned reward pay a fresh policy's progress, from its plateau up to the expert?

A retrain climbs r_phi only as far as r_phi keeps rising toward the demonstration. This reads
retrain folders (the replay in ``checkpoint.pkl``: every transition of the retrain, in order, with its
true reward) and reward run folders (``reward.msgpack`` and the run's training demonstrations), cuts
each retrain's history into windows of ``--window`` transitions, and reports what every reward pays
each window per step as a fraction of what it pays its own run's demonstration per step, beside the
window's true reward per step:

* per reward and retrain: the rank correlation over windows, and the fraction on the last five;
* per reward, over the windows of every retrain pooled: the fraction in ``--bins`` bins of equal
  counts by true reward per step (the reward's slope, drawn in the figure).

A reward that pays a 76% gait 95% of the demonstration leaves a retrain stuck there little to gain.

    python benchmarks/reward_slope.py --rewards "LN s0=RUN" ... --retrains "s0=RUN/retrain-expert-demos0.5-s1" ... \\
        --out benchmarks/results/few-demo/retrain-expert/walker-reward-slope    # .md, .csv, .png
"""

from __future__ import annotations

import argparse
import csv
import pickle
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from acganirl.pipeline_config import demo_split, read_pipeline_config
from acganirl.reward_export import load_reward
from acganirl.rundir import RunDir


def named(text: str) -> tuple[str, Path]:
    name, _, path = text.partition("=")
    if not path:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=PATH")
    return name, Path(path)


def windows(retrain: Path, window: int) -> tuple[dict, np.ndarray]:
    """The retrain's replay (obs, actions, in order) and the true reward per step of each whole window."""
    buffer = pickle.loads((retrain / "checkpoint.pkl").read_bytes())["buffer"]
    if buffer["size"] == buffer["capacity"] and buffer["cursor"] != 0:
        raise SystemExit(f"{retrain}: its replay wrapped around, so it no longer holds the history in order")
    n = buffer["size"] // window * window
    replay = {k: buffer[k][:n] for k in ("obs", "actions", "rewards")}
    return replay, replay["rewards"].reshape(-1, window).mean(1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rewards", type=named, nargs="+", required=True, help="NAME=RUN_DIR of each reward")
    parser.add_argument("--retrains", type=named, nargs="+", required=True, help="NAME=RETRAIN_DIR with checkpoint.pkl")
    parser.add_argument("--window", type=int, default=10_000)
    parser.add_argument("--bins", type=int, default=8)
    parser.add_argument("--out", type=Path, required=True, help="path prefix of the .md, .csv and .png")
    args = parser.parse_args()

    history = {name: windows(path, args.window) for name, path in args.retrains}
    rows, lines, pooled = [], [], {}
    for reward_name, run in args.rewards:
        reward = load_reward(run / "reward.msgpack")
        demos, _, _ = demo_split(read_pipeline_config(RunDir.open_existing(run)))
        on_demo = float(np.mean(reward(demos.obs, demos.actions)))
        true_all, paid_all = [], []
        for retrain_name, (replay, true) in history.items():
            paid = np.asarray(reward(replay["obs"], replay["actions"])).reshape(len(true), -1).mean(1) / on_demo
            rows += [{"reward": reward_name, "retrain": retrain_name, "window": i, "true_per_step": float(t),
                      "demo_true_per_step": float(np.mean(demos.rewards)), "r_phi_fraction_of_demo": float(p)}
                     for i, (t, p) in enumerate(zip(true, paid))]
            lines.append(f"| {reward_name} | {retrain_name} | {spearmanr(true, paid)[0]:+.2f} | "
                         f"{', '.join(f'{p:.2f}' for p in paid[-5:])} | {np.mean(true[-5:]):.2f} |")
            true_all.append(true)
            paid_all.append(paid)
        true_all, paid_all = np.concatenate(true_all), np.concatenate(paid_all)
        bins = np.array_split(np.argsort(true_all), args.bins)
        pooled[reward_name] = ([float(true_all[b].mean()) for b in bins], [float(paid_all[b].mean()) for b in bins],
                               float(np.mean(demos.rewards)), float(spearmanr(true_all, paid_all)[0]))

    with open(args.out.with_suffix(".csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    bin_header = " | ".join(f"bin {i + 1}" for i in range(args.bins))
    text = [f"Windows of {args.window:,} transitions of each retrain's history. r_phi per step as a fraction of what "
            "the same reward pays its own run's demonstration per step.", "",
            "| reward | retrain | rank correlation with the true reward, over windows | last 5 windows | "
            "their true reward per step |", "|---|---|---|---|---|", *lines, "",
            f"Pooled windows, {args.bins} bins of equal counts by true reward per step: true reward per step -> r_phi "
            "fraction.", "", f"| reward | rank correlation | {bin_header} |", "|---|---|" + "---|" * args.bins]
    for name, (true, paid, _, rho) in pooled.items():
        text.append(f"| {name} | {rho:+.2f} | " + " | ".join(f"{t:.2f} -> {p:.2f}" for t, p in zip(true, paid)) + " |")
    args.out.with_suffix(".md").write_text("\n".join(text) + "\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    for name, (true, paid, demo_true, _) in pooled.items():
        ax.plot(true + [demo_true], paid + [1.0], marker="o", markersize=3, label=name)
    ax.axhline(1.0, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("true reward per step of a window of the retrains (last point: the demonstration)", fontsize=9)
    ax.set_ylabel("r_phi per step / r_phi on the demonstration")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out.with_suffix(".png"))
    print("\n".join(text))


if __name__ == "__main__":
    main()
