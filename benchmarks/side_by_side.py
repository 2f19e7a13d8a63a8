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

Writes ``side_by_side.csv`` (one row per run, with its whole wall time and the share of it spent evaluating:
``profile.json`` for acganirl, the ``eval_s`` column for a peer), ``side_by_side.md`` (one row per method and
task: runs that reached the expert, the median and mean +- std of interactions and of wall seconds to it over
those, the final return, and a peer's return at acganirl's budget: its evaluation at or just before the
largest ``interactions_total`` of acganirl's runs of the task) and ``side_by_side.png`` (per task, every run's
evaluations against interactions and against wall seconds; acganirl's from its row's phase of ``metrics.csv``).
"""

from __future__ import annotations

import argparse
import csv
import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from acganirl.bench.records import phase_of  # noqa: E402

PEER_FILE = re.compile(r"^(?P<peer>[A-Za-z0-9_]+)-(?P<env>.+)-s(?P<seed>\d+)\.csv$")


def task(env: str) -> str:
    """The -v5 task a peer's -v4 run stands for (the peers' gymnasium has no -v5 MuJoCo tasks)."""
    return env.replace("-v4", "-v5")


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def acganirl_runs(bench_out: Path, rows: set[str] | None) -> list[dict]:
    out = []
    for r in read_csv(bench_out / "runs.csv"):
        if r["status"] != "finished" or (rows and r["row"] not in rows):
            continue
        reached = r["interactions_to_expert"] != ""
        run_dir = Path(r["run_dir"])
        wall = float(r["wall_time_s"])
        setting = "" if r["setting"] == "default" else f" ({r['setting']})"
        out.append({"method": f"acganirl {r['row']}{setting}", "env": r["env"], "setting": r["setting"],
                    "seed": int(r["seed"]), "expert_return": float(r["expert_return"]),
                    "interactions_to_expert": int(float(r["interactions_to_expert"])) if reached else None,
                    "wall_s_to_expert": float(r["wall_s_to_expert"]) if reached and r["wall_s_to_expert"] else None,
                    "final_return": float(r["final_return"]), "interactions_total": int(float(r["interactions_total"])),
                    "return_at_acganirl_budget": float(r["final_return"]), "wall_s_total": wall,
                    "eval_share": evaluation_seconds(run_dir) / wall if wall else None,
                    "curve": acganirl_curve(run_dir, r["row"])})
    return out


def evaluation_seconds(run_dir: Path) -> float:
    """Seconds an acganirl run spent in evaluation, every phase (its ``profile.json``; 0 where it has none)."""
    path = run_dir / "profile.json"
    if not path.exists():
        return 0.0
    profile = json.loads(path.read_text())
    return sum(phase.get("seconds", {}).get("evaluation", 0.0) for phase in profile.values())


def acganirl_curve(run_dir: Path, row: str) -> list[tuple[float, float, float]]:
    """(interactions, evaluation return, wall seconds) of the row's own policy; empty for BC (no interactions)."""
    path = run_dir / "metrics.csv"
    if row == "bc" or not path.exists():
        return []
    phase = phase_of(row)
    return [(float(m["interactions"]), float(m["eval_return_mean"]), float(m["wall_time_s"]))
            for m in read_csv(path) if m["phase"] == phase and m.get("eval_return_mean") not in ("", None)
            and m.get("wall_time_s") not in ("", None)]


def peer_runs(folder: Path, expert: dict[str, float], budget: dict[str, int]) -> list[dict]:
    out = []
    for path in sorted(folder.glob("*.csv")):
        match = PEER_FILE.match(path.name)
        if match is None:
            continue
        env = match["env"]
        key = env if env in expert else task(env)
        target = expert.get(key)
        if target is None:
            raise SystemExit(f"{path}: no acganirl run of {env} (or its -v5) gives the expert return")
        curve = read_csv(path)
        first = next((c for c in curve if float(c["eval_return_mean"]) >= target), None)
        out.append({"method": match["peer"], "env": env, "setting": "", "seed": int(match["seed"]),
                    "expert_return": target,
                    "interactions_to_expert": int(float(first["interactions"])) if first else None,
                    "wall_s_to_expert": float(first["wall_time_s"]) if first else None,
                    "final_return": float(curve[-1]["eval_return_mean"]),
                    "interactions_total": int(float(curve[-1]["interactions"])),
                    "return_at_acganirl_budget": return_at(curve, budget[key]),
                    "wall_s_total": float(curve[-1]["wall_time_s"]),
                    "eval_share": (sum(float(c["eval_s"]) for c in curve) / float(curve[-1]["wall_time_s"])
                                   if "eval_s" in curve[0] else None),
                    "curve": [(float(c["interactions"]), float(c["eval_return_mean"]), float(c["wall_time_s"]))
                              for c in curve]})
    return out


def return_at(curve: list[dict], interactions: int) -> float | None:
    """The evaluation at or just before ``interactions`` (None if the curve starts after it)."""
    before = [c for c in curve if float(c["interactions"]) <= interactions]
    return float(before[-1]["eval_return_mean"]) if before else None


def plot(runs: list[dict], path: Path) -> None:
    """Per task, two panels: evaluation return against interactions and against wall seconds, one line per run."""
    tasks = list(dict.fromkeys(task(r["env"]) for r in runs))
    methods = list(dict.fromkeys(r["method"] for r in runs if r["curve"]))
    colours = {m: f"C{i}" for i, m in enumerate(methods)}
    fig, axes = plt.subplots(len(tasks), 2, figsize=(10, 3.2 * len(tasks)), squeeze=False)
    for (ax_n, ax_t), name in zip(axes, tasks):
        group = [r for r in runs if task(r["env"]) == name]
        for r in group:
            if not r["curve"]:
                continue
            x, y, t = np.array(r["curve"]).T
            label = r["method"] if r["seed"] == min(g["seed"] for g in group if g["method"] == r["method"]) else None
            ax_n.plot(x, y, color=colours[r["method"]], lw=1, alpha=0.8, label=label)
            ax_t.plot(t, y, color=colours[r["method"]], lw=1, alpha=0.8)
        for ax in (ax_n, ax_t):
            ax.axhline(group[0]["expert_return"], color="k", ls="--", lw=0.8)
            ax.set_ylabel("evaluation return")
        ax_n.set_title(f"{name}: return against interactions")
        ax_t.set_title(f"{name}: return against wall seconds")
        ax_n.set_xlabel("interactions")
        ax_t.set_xlabel("wall seconds (evaluations included)")
        ax_n.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def spread(values) -> str:
    if not values:
        return "-"
    return f"{np.median(values):,.0f} (mean {np.mean(values):,.0f} +- {np.std(values):,.0f})"


def summary_rows(runs: list[dict]) -> list[list[str]]:
    table = []
    for key in dict.fromkeys((task(r["env"]), r["method"]) for r in runs):
        group = [r for r in runs if (task(r["env"]), r["method"]) == key]
        reached = [r for r in group if r["interactions_to_expert"] is not None]
        walls = [r["wall_s_to_expert"] for r in reached if r["wall_s_to_expert"] is not None]
        finals = [r["final_return"] for r in group]
        shares = [r["eval_share"] for r in group if r["eval_share"] is not None]
        at_budget = [r["return_at_acganirl_budget"] for r in group if r["return_at_acganirl_budget"] is not None]
        table.append([key[0], key[1], f"{len(reached)}/{len(group)}",
                      spread([r["interactions_to_expert"] for r in reached]), spread(walls),
                      f"{np.mean(finals):.0f} +- {np.std(finals):.0f}",
                      f"{np.mean(at_budget):.0f} +- {np.std(at_budget):.0f}" if at_budget else "-",
                      f"{np.mean([r['interactions_total'] for r in group]):,.0f}",
                      f"{np.mean([r['wall_s_total'] for r in group]):,.0f}",
                      f"{np.mean(shares):.0%}" if shares else "-"])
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
    budget = {env: max(r["interactions_total"] for r in ours if r["env"] == env) for env in expert}
    runs = ours + (peer_runs(args.peers, expert, budget) if args.peers else [])
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "side_by_side.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, [k for k in runs[0] if k != "curve"], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(runs)
    plot(runs, args.out / "side_by_side.png")
    header = ["task", "method", "reached", "interactions to expert: median (mean +- std, reached runs)",
              "wall s to expert: median (mean +- std)", "final return",
              "return at acganirl's budget (its final return for acganirl)", "interactions of the whole run (mean)",
              "wall s of the whole run (mean)",
              "of it evaluating"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in summary_rows(runs)]
    (args.out / "side_by_side.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
