"""``acganirl forecast make-data | make-crowd | train | eval``: trajectory forecasting (paper Sec. IV.B, Fig. 5)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import tyro
from tyro.conf import Positional

from acganirl.errors import UserError
from acganirl.forecast.experiment import DEFAULT_SCENE_FILE, ForecastConfig


def make_data(out: Path = DEFAULT_SCENE_FILE, seed: int = 0) -> None:
    """Record the highway-env scenes (highway, merge, roundabout, intersection) into one compressed file.

    Args:
        out: the scene file to write (default: the embedded one, data/forecast/highway-env.npz in the acganirl package).
        seed: seeds every recording; the same seed gives the same file.
    """
    import time

    import numpy as np

    from acganirl.forecast.highway_scenes import make_highway_dataset
    from acganirl.forecast.metrics import MANOEUVRES, manoeuvres
    from acganirl.forecast.scenes import save_scene_splits

    start = time.perf_counter()
    splits = make_highway_dataset(seed)
    save_scene_splits(out, splits)
    for name, scenes in splits.items():
        kinds = np.bincount(manoeuvres(scenes.future, scenes.past), minlength=len(MANOEUVRES))
        mix = ", ".join(f"{m.replace('_', ' ')} {c}" for m, c in zip(MANOEUVRES, kinds))
        print(f"{name}: {len(scenes)} scenes ({mix})")
    print(f"wrote {out} ({Path(out).stat().st_size / 1e6:.1f} MB) in {time.perf_counter() - start:.0f} s")


def make_crowd(out: Path = Path("data/crowd"), seed: int = 0, duration_s: float = 300.0) -> None:
    """Simulate synthetic pedestrian crowds (a plaza with three exits per entrance, a two-way corridor) and write
    them as ETH/UCY-format text in train/, val/ and test/ folders (read them with --data.text OUT
    --data.protocol pedestrian --data.frame-step 10).

    Args:
        out: the folder to write train/, val/ and test/ into.
        seed: seeds every recording; the same seed gives the same files.
        duration_s: simulated seconds per recording.
    """
    from acganirl.forecast.crowd import make_crowd_splits

    for split, files in make_crowd_splits(out, seed, duration_s).items():
        print(f"{split}: {', '.join(f.name for f in files)}")
    print(f"wrote {out}/train, val and test")


def train(config: Annotated[ForecastConfig, tyro.conf.arg(name="")], run_dir: Path = Path("runs/forecast"), resume: bool = False) -> None:
    """Train the reward model (optionally with AC-GAN virtual plans) and the trajectory decoder.

    Args:
        run_dir: where the run writes.
        resume: continue the run in ``run_dir`` from its last checkpoint (its own config is used).
    """
    from acganirl.forecast.experiment import forecast_config_from_dict, train_run
    from acganirl.rundir import RunDir

    if resume:
        config = forecast_config_from_dict(RunDir.open_existing(run_dir).read_config())
    summary = train_run(config, run_dir, resume=resume)
    r = summary["reward_training"]
    speed = f"{r['scenes_per_s']:.0f} scenes/s" if r["scenes_per_s"] else "reward training time not recorded"
    print(f"trained on {summary['scenes']['train']} scenes in {summary['wall_time_s']:.0f} s "
          f"({speed}; kept epoch {r['kept_epoch']} of {r['epochs_run']}, validation NLL "
          f"{r['lowest_val_nll']:.3f}); "
          f"{100 * summary['test_futures_inside_grid']:.1f}% of test futures end inside the grid; run directory "
          f"{run_dir}")


def evaluate(run_dirs: Positional[tuple[Path, ...]], out: Path = Path("runs/forecast-eval"), samples: int = 200,
             seed: int = 0, ks: tuple[int, ...] = (1, 5, 10, 20), single_guess: str = "largest-cluster") -> None:
    """Predict the test split with each run; write the results table (Markdown, CSV) and figure5.png.

    Args:
        run_dirs: trained runs of one source (for example with and without virtual plans).
        out: folder for results.md, results.csv, eval.json and figure5.png.
        samples: plans sampled per scene before clustering.
        seed: seeds the plan sampling.
        ks: the numbers K of predicted trajectories whose best-of-K errors are reported (5 among them).
        single_guess: the K = 1 trajectory: largest-cluster, likeliest-plan or sample-mean (every one is compared
            in single_guess.csv).
    """
    from acganirl.forecast.evaluate import FIGURE_K, evaluate_runs

    rows = evaluate_runs(list(run_dirs), out, samples, seed, ks=ks, single_guess=single_guess)
    for row in rows:
        if row["method"] and row["subset"] == "all":
            errors = "  ".join(f"minADE/FDE_{k} {row[f'minADE_{k}']:.2f}/{row[f'minFDE_{k}']:.2f}"
                               for k in sorted(set(ks)))
            print(f"{row['method']:>24}: {errors}  miss_{FIGURE_K} {row[f'miss_rate_{FIGURE_K}']:.2f}")
    print(f"wrote {out}/results.md, results.csv, single_guess.csv and figure5.png")


COMMANDS = {"make-data": make_data, "make-crowd": make_crowd, "train": train, "eval": evaluate}


def main(argv: list[str]) -> None:
    if not argv or argv[0] not in COMMANDS:
        if argv and argv[0] not in ("-h", "--help"):
            raise UserError(f"unknown forecast command {argv[0]!r}: use {', '.join(COMMANDS)}")
    tyro.extras.subcommand_cli_from_dict(COMMANDS, args=argv, prog="acganirl forecast",
                                         description="vehicle trajectory forecasting with a learned reward map")
