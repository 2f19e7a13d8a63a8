"""Retrains side by side: each retrain folder's normalised evaluation return against its interactions.

A retrain folder is what ``acganirl retrain RUN`` writes (``RUN/retrain-sSEED``, or a copy of one). Scores
are normalised, (R - R_random) / (R_expert - R_random), with R_expert from the run's ``summary.json`` (the
folder's parent, or ``--expert``) and R_random the manifest's. Writes a PNG and a Markdown table of each
retrain's final (the mean of its last 5 evaluations) and best, at its end and at ``--at`` interactions.

    python benchmarks/retrain_curves.py "preset=RUN_A/retrain-s1" "state only=RUN_B/retrain-s1" \
        --env Walker2d-v5 --expert 4068.9 --at 300000 --out results/walker-s0-retrains.png
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from acganirl.normalise import normalised_return, random_return  # noqa: E402
from acganirl.tables import markdown_table  # noqa: E402

LAST = 5


def curve(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    with open(folder / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return (np.array([float(r["interactions"]) for r in rows]), np.array([float(r["eval_return_mean"]) for r in rows]))


def expert_of(folder: Path) -> float | None:
    summary = folder.parent / "summary.json"
    return json.loads(summary.read_text())["expert_return"] if summary.is_file() else None


def scores(x: np.ndarray, y: np.ndarray, upto: float | None = None) -> tuple[float, float] | None:
    keep = x <= upto if upto is not None else np.ones_like(x, bool)
    if not keep.any() or (upto is not None and x[keep][-1] < upto):
        return None
    return float(y[keep][-LAST:].mean()), float(y[keep].max())


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("retrains", nargs="+", help="LABEL=FOLDER, one per retrain")
    parser.add_argument("--env", required=True)
    parser.add_argument("--expert", type=float, help="R_expert (default: each run's summary.json)")
    parser.add_argument("--at", type=int, action="append", default=[], help="also score at these interactions")
    parser.add_argument("--title", default=None)
    parser.add_argument("--out", type=Path, required=True, help="the PNG; the table goes beside it as .md")
    args = parser.parse_args(argv)
    r_random = random_return(args.env)
    fig, ax = plt.subplots(figsize=(7, 4))
    rows = []
    for item in args.retrains:
        label, _, folder = item.partition("=")
        folder = Path(folder)
        expert = args.expert if args.expert is not None else expert_of(folder)
        if expert is None:
            parser.error(f"{folder}: no summary.json beside it; give --expert")
        x, raw = curve(folder)
        y = normalised_return(raw, r_random, expert)
        ax.plot(x, y, label=label, lw=1.2)
        cells = [label, f"{int(x[-1]):,}"]
        for upto in [*args.at, None]:
            s = scores(x, y, upto)
            cells.append("-" if s is None else f"{s[0]:.2f} ({s[1]:.2f})")
        rows.append(cells)
    ax.axhline(1.0, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("interactions of the retrain")
    ax.set_ylabel("normalised return")
    ax.set_title(args.title or f"{args.env}: learned rewards retrained from scratch", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    header = ["retrain", "interactions", *[f"final (best) at {a:,}" for a in args.at], "final (best) at its end"]
    table = markdown_table(rows, header)
    args.out.with_suffix(".md").write_text(
        f"Normalised (R - R_random) / (R_expert - R_random), R_random {r_random:.1f}; final: the mean of the last "
        f"{LAST} evaluations up to that point.\n\n{table}\n")
    print(table)


if __name__ == "__main__":
    main()
