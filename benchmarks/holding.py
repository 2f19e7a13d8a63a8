"""Does the policy a run saves hold what it reaches? Pipeline runs of several settings, seed by seed.

    .venv/bin/python benchmarks/holding.py --env Hopper-v5 \\
        --set "share-ln=benchmarks/results/wall-clock/share-ln/store" \\
        --set "share-ln, bc_weight 0.4=benchmarks/results/bc-filter/paper-hopper/store" \\
        --out benchmarks/results/bc-filter/paper-hopper/holding

Each ``--set`` is ``LABEL=STORE``: a folder of finished pipeline runs (``acganirl bench``'s store), of which the
runs of ``--env`` are read. Per run, from its ``summary.json`` and ``metrics.csv`` (read as ``side_by_side.py`` reads
it): the generator's actor and pi_k first at the expert's return (the run's ``expert_return``), in interactions and in
wall seconds from the start of the run; pi_k's final (the mean of its last 5 evaluations), its
lowest evaluation after it first reached the expert, and how many of its evaluations are below ``--below`` of the
expert (in normalised units with ``--random R``, which normalises returns as the few-demo suite does,
(R_run - R) / (expert - R)).
Writes ``OUT.csv``, ``OUT.md`` and ``OUT.png`` (pi_k's evaluations against interactions, one panel per seed).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from side_by_side import acganirl_curve  # noqa: E402

from acganirl.tables import markdown_table  # noqa: E402


def first_at(curve, target: float):
    """(interactions, wall seconds from the run's start) of the curve's first evaluation at or above ``target``."""
    return next(((int(i), round(s)) for i, r, s in curve if r >= target), (None, None))


def run_row(label: str, run: Path, random: float | None, below: float) -> tuple[dict, list, float]:
    summary = json.loads((run / "summary.json").read_text())
    expert = summary["expert_return"]
    scale = (lambda r: (r - random) / (expert - random)) if random is not None else (lambda r: r)
    shown = (lambda r: round(scale(r), 2)) if random is not None else round
    generator, policy = acganirl_curve(run, "generator-only"), acganirl_curve(run, "ac-gan-irl")
    gen_at, gen_s = first_at(generator, expert)
    pi_at, pi_s = first_at(policy, expert)
    after = [r for i, r, _ in policy if pi_at is not None and i >= pi_at]
    last = [r for _, r, _ in policy[-5:]]
    row = {"setting": label, "seed": summary["seed"],
           "generator_first_at_expert": gen_at, "generator_wall_s": gen_s,
           "pi_k_first_at_expert": pi_at, "pi_k_wall_s": pi_s,
           "pi_k_final_last5": shown(sum(last) / len(last)),
           "pi_k_lowest_after_reaching": shown(min(after)) if after else None,
           f"pi_k_evaluations_below_{below:g}": sum(scale(r) < below * scale(expert) for _, r, _ in policy),
           "pi_k_evaluations": len(policy), "whole_run_s": round(summary["wall_time_s"])}
    return row, [(i, scale(r)) for i, r, _ in policy], scale(expert)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", required=True)
    p.add_argument("--set", action="append", required=True, metavar="LABEL=STORE")
    p.add_argument("--random", type=float, help="the random policy's return, to normalise by")
    p.add_argument("--below", type=float, default=0.5,
                   help="count pi_k's evaluations below this fraction of the expert")
    p.add_argument("--out", type=Path, required=True, help="path prefix of the .csv, .md and .png")
    args = p.parse_args()
    rows, curves, expert = [], {}, {}
    for spec in args.set:
        label, _, store = spec.partition("=")
        if not label or not store:
            raise SystemExit(f"--set takes LABEL=STORE, got {spec!r}")
        runs = sorted(r.parent for r in Path(store).glob(f"*-{args.env}-s*-*/summary.json"))
        if not runs:
            raise SystemExit(f"{store} has no finished {args.env} runs")
        for run in runs:
            row, curve, expert[row["seed"]] = run_row(label, run, args.random, args.below)
            rows.append(row)
            curves[(label, row["seed"])] = curve
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out.with_suffix(".csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    args.out.with_suffix(".md").write_text(markdown_table([list(r.values()) for r in rows], list(rows[0])) + "\n")
    seeds = sorted({seed for _, seed in curves})
    labels = list(dict.fromkeys(label for label, _ in curves))
    fig, axes = plt.subplots(1, len(seeds), figsize=(4.5 * len(seeds), 3.4), sharey=True, squeeze=False)
    for ax, seed in zip(axes[0], seeds):
        for label in labels:
            if (label, seed) in curves:
                x, y = zip(*curves[(label, seed)])
                ax.plot(x, y, label=label)
        ax.axhline(expert[seed], color="k", lw=0.8, ls="--")
        ax.set(title=f"{args.env}, seed {seed}: pi_k", xlabel="interactions")
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
    axes[0][0].set_ylabel("normalised return" if args.random is not None else "evaluation return")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out.with_suffix(".png"), dpi=120)
    print(args.out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()
