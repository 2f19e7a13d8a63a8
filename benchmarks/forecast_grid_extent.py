"""Choose a text source's planning grid by measurement: the share of futures that end inside, and plan lengths.

For each candidate grid (extent and cells per side), on the scenes of a trajectory folder cut with the
pedestrian protocol: the share of futures whose last position is inside the grid, and the
median and 90th percentile of the expert paths' moves. A grid too small cuts futures; one too
coarse leaves the planner two or three moves to plan. Writes a CSV and a Markdown table.

    python benchmarks/forecast_grid_extent.py --text data/crowd/train \
        --out benchmarks/results/forecast/crowd-grid-extent
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from acganirl.forecast.experiment import DataConfig, text_window
from acganirl.forecast.grid import GridSpec, expert_path, futures_inside
from acganirl.forecast.text_tracks import load_text_track_files
from acganirl.tables import markdown_table

CANDIDATES = {
    "25 x 25, 1 m cells": ((-8.0, 17.0, -12.5, 12.5), 25),
    "13 x 13, 1 m cells": ((-4.0, 9.0, -6.5, 6.5), 13),
    "25 x 25, 0.5 m cells": ((-4.0, 8.5, -6.25, 6.25), 25),
    "25 x 25, 0.4 m cells": ((-2.0, 8.0, -5.0, 5.0), 25),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--text", required=True, help="a .txt file or a folder of them")
    parser.add_argument("--frame-step", type=float, default=10.0)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    window = text_window(DataConfig(text=args.text, protocol="pedestrian", frame_step=args.frame_step))
    scenes = load_text_track_files(args.text, frame_step=args.frame_step, **window)
    speed = np.linalg.norm(scenes.future[:, -1], axis=-1) / (scenes.n_future * scenes.dt)
    rows = []
    for name, (extent, size) in CANDIDATES.items():
        grid = GridSpec(extent, size)
        moves = np.array([len(expert_path(grid, future)) - 1 for future in scenes.future])
        rows.append({"grid": name, "extent": " ".join(f"{v:g}" for v in extent),
                     "cell_m": grid.cell_size[0], "futures_inside": futures_inside(grid, scenes.future),
                     "median_moves": float(np.median(moves)), "p90_moves": float(np.percentile(moves, 90))})
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "grid_extent.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    table = markdown_table([[r["grid"], r["extent"], f"{r['cell_m']:g}", f"{r['futures_inside']:.3f}",
                             f"{r['median_moves']:g}", f"{r['p90_moves']:g}"] for r in rows],
                           ["grid", "extent (x_min x_max y_min y_max)", "cell (m)", "futures ending inside",
                            "median moves", "90th pct moves"])
    summary = (f"{len(scenes)} scenes from {args.text}; displacement over the {scenes.n_future * scenes.dt:g} s "
               f"future: median {np.median(speed):.2f} m/s, 99th percentile {np.percentile(speed, 99):.2f} m/s")
    (args.out / "grid_extent.md").write_text(f"# Planning grid for {args.text}\n\n{summary}\n\n{table}\n")
    print(summary)
    print(table)


if __name__ == "__main__":
    main()
