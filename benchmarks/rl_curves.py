"""RL-on-true-reward learning curves beside a published one: a PNG and a Markdown table.

    .venv/bin/python benchmarks/rl_curves.py --published-env Walker2d-v1 \\
        --run "acganirl TD3, 2 steps per call, lr 1e-3=runs/expert-Walker2d-v5-s0/metrics.csv" \\
        --run "SB3 TD3, lr 1e-3=benchmarks/results/walker2d-sb3-td3.csv" \\
        --out benchmarks/results/walker2d-td3-curves

Each ``--run`` is ``LABEL=CSV`` with columns ``interactions`` and ``eval_return_mean`` (a learner's
``metrics.csv``, or ``peer_curve.py``'s output). The published curve, drawn when ``--published-env`` is
given, is the mean and std over seeds of ``--published`` (default: TD3's original curves, Fujimoto et al.
2018, ``results/published/``). The table gives each curve at ``--at`` interactions (the evaluation at or
just before).
"""

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PUBLISHED = Path(__file__).parent / "results" / "published" / "td3-fujimoto2018.csv"


def read_curve(path: str) -> tuple[np.ndarray, np.ndarray]:
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("eval_return_mean", "") not in ("", "nan")]
    return (np.array([float(r["interactions"]) for r in rows]), np.array([float(r["eval_return_mean"]) for r in rows]))


def read_published(path: Path, env: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["env"] == env]
    if not rows:
        raise SystemExit(f"{path} has no curve of {env}")
    x, mean, std = (np.array([float(r[k]) for r in rows]) for k in ("interactions", "mean", "std"))
    return x, mean, std, int(rows[0]["seeds"])


def value_at(x: np.ndarray, y: np.ndarray, at: float) -> float | None:
    before = np.flatnonzero(x <= at)
    return float(y[before[-1]]) if before.size and x[before[-1]] > at - 10_000 else None


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--run", action="append", required=True, help="LABEL=CSV")
    p.add_argument("--published", type=Path, default=PUBLISHED)
    p.add_argument("--published-env", default=None, help="draw this env's published curve too")
    p.add_argument("--at", type=int, nargs="+", default=[50_000, 100_000, 150_000, 200_000, 300_000, 500_000, 1_000_000])
    p.add_argument("--title", default=None)
    p.add_argument("--out", type=Path, required=True, help="path without suffix: writes OUT.png and OUT.md")
    args = p.parse_args()
    runs = [(label, *read_curve(path)) for label, path in (r.split("=", 1) for r in args.run)]
    last = max(x[-1] for _, x, _ in runs)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    if args.published_env is not None:
        px, pmean, pstd, seeds = read_published(args.published, args.published_env)
        keep = px <= last + 1
        ax.plot(px[keep], pmean[keep], color="black", lw=1.5,
                label=f"published TD3 ({args.published_env}, mean of {seeds})")
        ax.fill_between(px[keep], (pmean - pstd)[keep], (pmean + pstd)[keep], color="black", alpha=0.12, lw=0,
                        label="+- std")
    for label, x, y in runs:
        ax.plot(x, y, lw=1.2, label=label)
    ax.set_xlabel("environment interactions")
    ax.set_ylabel("evaluation return (deterministic)")
    default_title = ("learning curves" if args.published_env is None
                     else f"TD3 on the true reward beside published TD3 ({args.published_env})")
    ax.set_title(args.title or default_title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(args.out.with_suffix(".png"), dpi=130)
    at = [a for a in args.at if a <= last]
    lines = ["| curve | " + " | ".join(f"{a:,}" for a in at) + " |", "|---|" + "---|" * len(at)]
    if args.published_env is not None:
        lines.append(f"| published TD3, {args.published_env} (mean +- std of {seeds}) | "
                     + " | ".join(f"{value_at(px, pmean, a):.0f} +- {value_at(px, pstd, a):.0f}" for a in at) + " |")
    for label, x, y in runs:
        cells = [value_at(x, y, a) for a in at]
        lines.append(f"| {label} | " + " | ".join("-" if c is None else f"{c:.0f}" for c in cells) + " |")
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
