"""The paper's grid-world setting (Sec. IV.B, Fig. 4) for AC-GAN-IRL, GAN-IRL and IRL over seeds.

Setting: 30 x 30 grid, 10 expert demonstrations of 50 cells, discount 0.9, tabular
MaxEnt IRL with Adam at 0.01 for 1000 iterations; seed s sets the reward map, the
experts and every generator. Each (algorithm, seed) is one ``acganirl gridworld`` run
(:func:`acganirl.grid.run_gridworld`, default settings), its run directory under
``--runs-dir``. Two reference rows besides the three algorithms:

* ``ac-gan-irl/position``: the AC generator seeing only the cell's position
  (``generator.observation="position"``) instead of the cell features around it;
* ``expert-virtual``: D_vir made of the *true* expert's trajectories from the same
  uniform start cells as ac-gan-irl's, mixed in the same way: what perfect virtual
  experts would give (not an algorithm: it uses the true reward).

Writes ``grid-paper.csv`` (one row per run), ``grid-paper.md`` (mean +- std per row
label) and the seed-0 Figure 4 of each algorithm, ``grid-paper-figure4-ALGO.png``.

    python benchmarks/grid_paper.py --seeds 0 1 2 3 4
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import os
import shutil
import time
from pathlib import Path

import numpy as np

from acganirl.grid import (ExpertConfig, MaxEntGridConfig, RewardMapConfig, expert_trajectories, generate_reward_map,
                           grid_run_config, make_grid_mdp, mix, recovery_metrics, run_gridworld, train_maxent,
                           trajectory_returns)
from acganirl.grid.ac_generator import virtual_start_cells

ALGOS = ("ac-gan-irl", "gan-irl", "irl")
FIELDS = ["label", "seed", "reward_correlation", "expected_value_difference", "greedy_agreement",
          "generator_interactions", "wall_time_s", "generator_wall_s", "virtual_return", "expert_return_same_starts"]
SUMMARY = [("reward_correlation", "Pearson r", 3), ("expected_value_difference", "EVD", 3),
           ("greedy_agreement", "greedy agreement", 3), ("generator_interactions", "generator interactions", 0),
           ("wall_time_s", "wall time (s)", 1), ("virtual_return", "D_vir true return", 1)]


def algorithm_row(label: str, config, run_dir: Path) -> dict:
    m = run_gridworld(config, run_dir, overwrite=True)
    v = m.get("virtual", {})
    return {"label": label, "seed": config.seed, **{k: m[k] for k in FIELDS[2:6]}, "wall_time_s": m["wall_time_s"],
            "generator_wall_s": m["wall_time_by_phase_s"]["generator"], "virtual_return": v.get("mean_true_return"),
            "expert_return_same_starts": v.get("expert_return_same_starts")}


def expert_virtual_row(seed: int, n_virtual: int, share: float) -> dict:
    """The reference row: the true expert's trajectories as D_vir (module docstring)."""
    start = time.perf_counter()
    mdp = make_grid_mdp(30)
    reward = generate_reward_map(RewardMapConfig(size=30, seed=seed)).flat
    demos = expert_trajectories(mdp, reward, ExpertConfig(10, 50, seed=seed))
    cells = virtual_start_cells(mdp, demos, n_virtual, "uniform", seed)
    starts = tuple(map(tuple, np.stack(np.divmod(cells, 30), axis=1).tolist()))
    virtual = expert_trajectories(mdp, reward, ExpertConfig(starts=starts, length=50, seed=seed))
    states, weights = mix(demos.states, virtual.states, share)
    m = recovery_metrics(mdp, reward, train_maxent(mdp, states, MaxEntGridConfig(), weights=weights).cell_reward)
    returns = float(trajectory_returns(reward, virtual.states).mean())
    return {"label": "expert-virtual", "seed": seed, **m, "generator_interactions": 0,
            "wall_time_s": time.perf_counter() - start, "generator_wall_s": 0.0, "virtual_return": returns,
            "expert_return_same_starts": returns}


def summary_table(rows: list[dict], labels: list[str]) -> str:
    head = "| row | seeds | " + " | ".join(name for _, name, _ in SUMMARY) + " |"
    lines = [head, "|" + "---|" * (len(SUMMARY) + 2)]
    for label in labels:
        part = [r for r in rows if r["label"] == label]
        cells = []
        for key, _, digits in SUMMARY:
            values = np.array([r[key] for r in part if r[key] is not None], np.float64)
            cells.append("-" if values.size == 0 else f"{values.mean():.{digits}f} ± {values.std():.{digits}f}")
        lines.append(f"| {label} | {len(part)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--out-dir", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--runs-dir", type=Path, default=Path("runs/grid-paper"))
    args = parser.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    start, load = time.perf_counter(), os.getloadavg()[0]
    rows = []
    for seed in args.seeds:
        for algo in ALGOS:
            rows.append(algorithm_row(algo, grid_run_config(algo, seed=seed), args.runs_dir / f"{algo}-s{seed}"))
            print(f"seed {seed} {algo}: {rows[-1]}", flush=True)
        base = grid_run_config("ac-gan-irl", seed=seed)
        position = dataclasses.replace(base, generator=dataclasses.replace(base.generator, observation="position"))
        rows.append(algorithm_row("ac-gan-irl/position", position, args.runs_dir / f"ac-gan-irl-position-s{seed}"))
        rows.append(expert_virtual_row(seed, base.n_virtual, base.virtual_share))
        print(f"seed {seed} references: {rows[-2]} {rows[-1]}", flush=True)
    total = time.perf_counter() - start

    with open(args.out_dir / "grid-paper.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    if args.seeds[0] == 0:
        for algo in ALGOS:
            shutil.copyfile(args.runs_dir / f"{algo}-s0" / "figure4.png",
                            args.out_dir / f"grid-paper-figure4-{algo}.png")
    labels = [*ALGOS, "ac-gan-irl/position", "expert-virtual"]
    text = [
        "# Grid world, the paper's setting (Sec. IV.B)",
        "",
        f"30 x 30, 10 demonstrations of 50 cells, gamma 0.9, tabular MaxEnt IRL (Adam 0.01, 1000 iterations); "
        f"seeds {', '.join(map(str, args.seeds))} (the seed sets the map, the experts and the generators). "
        "Mean ± std over seeds. EVD: true value lost by the recovered reward's greedy policy, "
        "mean over all cells (the mean V* is 4.2-4.8 on these maps). Generator interactions: env steps of the AC "
        "generator (adversarial training + D_vir); MaxEnt IRL plans with the known dynamics and takes none. "
        "D_vir: 50 trajectories at a virtual share of 0.5. Wall time: the whole run (JIT compilation included).",
        "",
        summary_table(rows, labels),
        "",
        "Reference rows: `ac-gan-irl/position` is the AC generator seeing the cell position only; "
        "`expert-virtual` puts the true expert's trajectories from the same start cells in D_vir "
        "(uses the true reward: a ceiling, not an algorithm).",
        "",
        f"Command: `python benchmarks/grid_paper.py --seeds {' '.join(map(str, args.seeds))}`; "
        f"benchmark wall time {total:.0f} s on {os.cpu_count()} CPU cores, 1-min load average {load:.1f} at start "
        "(another job shared the machine).",
    ]
    (args.out_dir / "grid-paper.md").write_text("\n".join(text) + "\n")
    print("\n".join(text))


if __name__ == "__main__":
    main()
