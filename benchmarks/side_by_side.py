"""Interactions and wall seconds to the expert, side by side: acganirl's bench rows and a peer's learning curves.

acganirl's rows come from a bench output folder's ``runs.csv`` (``interactions_to_expert``,
``wall_s_to_expert``: the run's clock, every phase and evaluation before it included, at the
evaluation that gave metric 1; ``final_return``). A peer's runs are CSVs with the columns
``interactions, eval_return_mean, wall_time_s`` (what ``gail_peer.py`` and ``peer_curve.py`` write:
seconds since the start of training, evaluations included), named ``PEER-ENV-sSEED.csv`` in a folder;
a peer's run reaches the expert at its first evaluation at or above the expert return of the same task
in ``runs.csv`` (the set's training mean, acganirl's metric 1 target), and its final return is its last
evaluation's. The wall clocks are only comparable when the runs were made one at a time on the same
machine with nothing else running: say so beside the table.

    python benchmarks/side_by_side.py --bench-out runs/wall-clock --peers runs/peers --out results/wall-clock

Writes ``side_by_side.csv`` (one row per run) and ``side_by_side.md`` (one row per method and task: runs
that reached the expert, the median and mean +- std of interactions and of wall seconds to it over those,
and the final return).
"""

from __future__ import annotations

import argparse
import csv
import re
from pathlib import Path

import numpy as np

PEER_FILE = re.compile(r"^(?P<peer>[A-Za-z0-9_]+)-(?P<env>.+)-s(?P<seed>\d+)\.csv$")


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def acganirl_runs(bench_out: Path, rows: set[str] | None) -> list[dict]:
    out = []
    for r in read_csv(bench_out / "runs.csv"):
        if r["status"] != "finished" or (rows and r["row"] not in rows):
            continue
        reached = r["interactions_to_expert"] != ""
        out.append({"method": f"acganirl {r['row']}", "env": r["env"], "setting": r["setting"],
                    "seed": int(r["seed"]), "expert_return": float(r["expert_return"]),
                    "interactions_to_expert": int(float(r["interactions_to_expert"])) if reached else None,
                    "wall_s_to_expert": float(r["wall_s_to_expert"]) if reached and r["wall_s_to_expert"] else None,
                    "final_return": float(r["final_return"])})
    return out


def peer_runs(folder: Path, expert: dict[str, float]) -> list[dict]:
    out = []
    for path in sorted(folder.glob("*.csv")):
        match = PEER_FILE.match(path.name)
        if match is None:
            continue
        env = match["env"]
        target = expert.get(env, expert.get(env.replace("-v4", "-v5")))
        if target is None:
            raise SystemExit(f"{path}: no acganirl run of {env} (or its -v5) gives the expert return")
        curve = read_csv(path)
        first = next((c for c in curve if float(c["eval_return_mean"]) >= target), None)
        out.append({"method": match["peer"], "env": env, "setting": "", "seed": int(match["seed"]),
                    "expert_return": target,
                    "interactions_to_expert": int(float(first["interactions"])) if first else None,
                    "wall_s_to_expert": float(first["wall_time_s"]) if first else None,
                    "final_return": float(curve[-1]["eval_return_mean"])})
    return out


def spread(values) -> str:
    if not values:
        return "-"
    return f"{np.median(values):,.0f} (mean {np.mean(values):,.0f} +- {np.std(values):,.0f})"


def summary_rows(runs: list[dict]) -> list[list[str]]:
    table = []
    for key in dict.fromkeys((r["env"].replace("-v4", "-v5"), r["method"]) for r in runs):
        group = [r for r in runs if (r["env"].replace("-v4", "-v5"), r["method"]) == key]
        reached = [r for r in group if r["interactions_to_expert"] is not None]
        walls = [r["wall_s_to_expert"] for r in reached if r["wall_s_to_expert"] is not None]
        finals = [r["final_return"] for r in group]
        table.append([key[0], key[1], f"{len(reached)}/{len(group)}",
                      spread([r["interactions_to_expert"] for r in reached]), spread(walls),
                      f"{np.mean(finals):.0f} +- {np.std(finals):.0f}"])
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench-out", type=Path, required=True, help="an acganirl bench output folder")
    parser.add_argument("--rows", nargs="*", help="acganirl rows to keep (default: all)")
    parser.add_argument("--peers", type=Path, help="a folder of PEER-ENV-sSEED.csv learning curves")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    ours = acganirl_runs(args.bench_out, set(args.rows or []))
    expert = {r["env"]: r["expert_return"] for r in ours}
    runs = ours + (peer_runs(args.peers, expert) if args.peers else [])
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "side_by_side.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, list(runs[0]))
        writer.writeheader()
        writer.writerows(runs)
    header = ["task", "method", "reached", "interactions to expert: median (mean +- std, reached runs)",
              "wall s to expert: median (mean +- std)", "final return"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in summary_rows(runs)]
    (args.out / "side_by_side.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
