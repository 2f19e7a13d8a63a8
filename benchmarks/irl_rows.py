"""The five rows of the paper's result tables on a grid of envs and seeds: metric 1, metric 2, wall time.

Runs go one after another (two runs sharing 2 cores are slower in total than one
after the other; BENCHMARKS.md). Each run is a pipeline run directory under
``--out``; a run with ``summary.json`` is read, not repeated, and an unfinished
one resumes from its checkpoints, so the script can be stopped and started again.
The generator-only row comes from the AC-GAN-IRL runs (the generator's actor
evaluated on the true reward during its adversarial phase). The numbers over seeds are
:mod:`acganirl.bench.aggregate`'s, as in ``acganirl bench``, which runs such grids from
suites, keyed by config, locally or on Ray; this script keeps its own layout
(``--out/ALGO-ENV-sSEED``) for the results it made.

    python benchmarks/irl_rows.py --envs Hopper-v5 HalfCheetah-v5 --seeds 0 1 2 --out benchmarks/results/mujoco
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

from acganirl.bench.aggregate import IRL_ROWS, ROWS, row_cells, row_source
from acganirl.pipeline import Pipeline
from acganirl.presets import preset_config
from acganirl.tables import markdown_table


def run_one(out: Path, algo: str, env_id: str, seed: int, preset: str, steps: int, generator_steps: int | None,
            virtual_steps: int | None) -> dict:
    run_dir = out / f"{algo}-{env_id}-s{seed}"
    if (run_dir / "summary.json").exists():
        return json.loads((run_dir / "summary.json").read_text())
    if (run_dir / "config.json").exists():
        print(f"resuming {run_dir}", flush=True)
        return Pipeline.resume(run_dir).run()
    config = preset_config(preset, algo=algo, env_id=env_id, seed=seed, total_steps=steps)
    overrides = {"generator_steps": generator_steps, "virtual_steps": virtual_steps}  # over the preset's values
    return Pipeline(config.replace(**{k: v for k, v in overrides.items() if v is not None}), run_dir).run()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--envs", nargs="+", default=["Hopper-v5", "HalfCheetah-v5"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--algos", nargs="+", default=["ac-gan-irl", "gan-irl", "irl", "bc"])
    parser.add_argument("--preset", default="tuned")
    parser.add_argument("--steps", type=int, default=200_000, help="interaction budget of every run")
    parser.add_argument("--generator-steps", type=int, default=None)
    parser.add_argument("--virtual-steps", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/mujoco"))
    parser.add_argument("--report-only", action="store_true", help="tabulate the finished runs under --out; run nothing")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    results: dict[tuple[str, str], list[dict]] = {}
    for env_id in args.envs:
        for seed in args.seeds:
            for algo in args.algos:
                done = args.out / f"{algo}-{env_id}-s{seed}" / "summary.json"
                if args.report_only:
                    if done.exists():
                        results.setdefault((env_id, algo), []).append(json.loads(done.read_text()))
                    continue
                t0 = time.perf_counter()
                summary = run_one(args.out, algo, env_id, seed, args.preset, args.steps, args.generator_steps,
                                  args.virtual_steps)
                results.setdefault((env_id, algo), []).append(summary)
                print(f"{algo} {env_id} s{seed}: metric 1 {summary['policy'].get('interactions_to_expert')}, "
                      f"final {summary['policy']['final_return']:.1f} ({time.perf_counter() - t0:.0f} s)", flush=True)
    write_report(args, results)


def write_report(args, results) -> None:
    header = ["env", "row", "metric 1: interactions to expert", "IRL phase alone", "reached", "metric 2: final return",
              "wall min"]
    table, flat = [], []
    for env_id in args.envs:
        for row in ROWS:
            algo, key = row_source(row)
            summaries = results.get((env_id, algo), [])
            if not summaries:
                continue
            m1, reached, m2, wall = row_cells(summaries, key)
            irl = row_cells(summaries, key, irl_phase=True)[0] if row in IRL_ROWS else "-"
            if row in ("bc", "generator-only"):
                wall = "-" if row == "generator-only" else wall
            table.append([env_id, row, m1, irl, reached, m2, wall])
            for s in summaries:
                part = s.get(key) or {}
                flat.append({"env": env_id, "row": row, "seed": s["seed"], "budget": s["budget"],
                             "expert_return": s["expert_return"], "reached": part.get("reached_expert"),
                             "interactions_to_expert": part.get("interactions_to_expert"),
                             "final_return": part.get("final_return"), "best_return": part.get("best_return"),
                             "wall_time_s": s["wall_time_s"], "interactions_total": s["interactions"]["total"]})
    seeds = sorted({s["seed"] for runs in results.values() for s in runs})
    text = markdown_table(table, header) + f"\n\nSeeds: {', '.join(map(str, seeds))} (each row: the runs finished under {args.out})."
    (args.out / "table.md").write_text(text + "\n")
    with open(args.out / "runs.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, list(flat[0]))
        writer.writeheader()
        writer.writerows(flat)
    print(text)


if __name__ == "__main__":
    main()
