"""``acganirl forecast eval``: the results table of trained runs beside the physics baselines, and Figure 5.

All runs must share one test split (the same source and seed). Rows: constant velocity,
CTRV, then each run (``model`` without virtual plans, ``model + virtual`` with them);
columns: minADE_K, minFDE_K (best-of-K ADE / FDE) and miss rate (2 m) for each K of ``ks``
(default :data:`KS`: 1, 5, 10 and the pedestrian papers' 20), and the off-road rate of the
K = 5 trajectories where the scenes have a raster; one table over all test scenes and one
over the subset of manoeuvres other than straight, named for the source's agents
(:func:`~.metrics.label_manoeuvres`: lane change / turn for vehicles, turning / stopping
for pedestrians). K = 1 is the chosen single guess (:data:`~.predict.SINGLE_GUESSES`); a second
table (``single_guess.csv``) gives minADE_1, minFDE_1 and the miss rate of every single guess of every
run beside the physics baselines. Prediction speed is timed with K = 5 alone, after compilation.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

from acganirl.errors import UserError
from acganirl.forecast.features import scene_inputs
from acganirl.forecast.figure import plot_figure5
from acganirl.forecast.metrics import (PEDESTRIAN_SOURCES, constant_velocity_forecast, ctrv_forecast,
                                       forecast_metrics, label_manoeuvres, offroad_rate, subset_name)
from acganirl.forecast.predict import SINGLE_GUESS, check_single_guess, predict
from acganirl.rundir import write_json
from acganirl.tables import markdown_table

KS = (1, 5, 10, 20)
FIGURE_K = 5
"""The K of the off-road rate, the figure and the timing; every ``ks`` includes it."""
FIGURE_SCENES = 4


def check_ks(ks, n_samples: int) -> tuple[int, ...]:
    """``ks`` sorted, without repeats; a :class:`UserError` unless each is an integer in [1, n_samples] and
    :data:`FIGURE_K` is among them."""
    ks = tuple(ks)
    for k in ks:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= n_samples:
            raise UserError(f"every K must be an integer from 1 to the {n_samples} sampled plans, got {k!r}")
    if FIGURE_K not in ks:
        raise UserError(f"the Ks must include {FIGURE_K} (the off-road rate, the figure and the timing use it), "
                        f"got {', '.join(map(str, ks)) or 'none'}")
    return tuple(sorted(set(int(k) for k in ks)))


def _metrics_row(predictions_by_k: dict, future, scenes, subset) -> dict:
    row = {}
    for k in predictions_by_k:
        row.update(forecast_metrics(predictions_by_k[k][subset], future[subset], k))
    if scenes.raster is not None and "drivable" in scenes.raster_channels:  # not the walked map: no road there
        row[f"offroad_rate_{FIGURE_K}"] = offroad_rate(predictions_by_k[FIGURE_K][subset], scenes.raster[subset],
                                                       scenes.raster_extent, scenes.raster_channels.index("drivable"))
    return row


def evaluate_runs(run_dirs, out: Path, n_samples: int = 200, seed: int = 0, log=print, ks=KS,
                  single_guess: str = SINGLE_GUESS) -> list[dict]:
    """Predict the test split with every run; write results.md, results.csv, single_guess.csv, figure5.png and
    eval.json to ``out``. K = 1 in the results table is ``single_guess``; single_guess.csv compares them all."""
    from acganirl.forecast.experiment import load_run

    if not run_dirs:
        raise UserError("forecast eval needs at least one run directory")
    ks = check_ks(ks, n_samples)
    check_single_guess(single_guess)
    loaded = [(Path(d), *load_run(d)) for d in run_dirs]
    test = loaded[0][2]["test"]
    for run_dir, _, splits, *_ in loaded[1:]:
        other = splits["test"]
        if len(other) != len(test) or not np.allclose(other.future, test.future):
            raise UserError(f"{run_dir} was trained on another test split than {loaded[0][0]}: compare runs of one source")
    future = test.future.astype(np.float64)
    names, kinds = label_manoeuvres(test)
    subsets = {"all": np.ones(len(test), bool), subset_name(names): kinds > 0}
    methods = {"constant velocity": {k: constant_velocity_forecast(test.past, test.dt, test.n_future) for k in ks},
               "CTRV": {k: ctrv_forecast(test.past, test.dt, test.n_future) for k in ks}}
    speeds, figure, singles = {}, None, {}
    for run_dir, config, splits, grid, reward_params, decoder_params in loaded:
        name = ("model + virtual" if config.virtual else "model") + (
            f" without {', '.join(config.drop_inputs)}" if config.drop_inputs else "")
        if name in methods:
            name = f"{name} ({run_dir.name})"
        inputs = scene_inputs(test, grid, config.drop_inputs)
        forecast = predict(test, inputs, config.reward, reward_params, config.decoder, decoder_params, grid,
                           config.reward.horizon, n_samples, ks, seed, single_guess=single_guess)
        predictions, goal_maps = forecast.by_k, forecast.goal_maps
        methods[name] = predictions
        singles.update({(name, guess): trajectories[:, None] for guess, trajectories in forecast.single.items()})
        speeds[name] = _prediction_speed(test, inputs, config, reward_params, decoder_params, grid, n_samples)
        log(f"{name}: {speeds[name]:.0f} test scenes/s with K = {FIGURE_K} ({n_samples} sampled plans each)")
        if figure is None:
            figure = (grid, goal_maps, predictions[FIGURE_K], name)
    rows, single_rows = [], []
    baselines = {(method, "-"): methods[method][1] for method in ("constant velocity", "CTRV")}
    for label, subset in subsets.items():
        if not subset.any():
            log(f"no test scene in the subset {label!r}: its table is left out")
            continue
        for method, predictions in methods.items():
            rows.append({"subset": label, "method": method, "scenes": int(subset.sum()),
                         **_metrics_row(predictions, future, test, subset)})
        for (method, guess), predictions in {**baselines, **singles}.items():
            single_rows.append({"subset": label, "method": method, "single_guess": guess, "scenes": int(subset.sum()),
                                **forecast_metrics(predictions[subset], future[subset], 1)})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _write_tables(out, rows, single_rows, single_guess, test, names, kinds, speeds, loaded)
    grid, goal_maps, predictions5, name = figure
    index = figure_scenes(test, kinds)
    titles = [f"{test.scenario_names[test.scenario[i]]}, {names[kinds[i]].replace('_', ' ')}" for i in index]
    plot_figure5(out / "figure5.png", test, index, grid, goal_maps, predictions5, titles)
    return rows


FIGURE_MOVE_M = {"vehicles": 15.0, "pedestrians": 3.0}


def figure_scenes(test, kinds, n: int = FIGURE_SCENES) -> list[int]:
    """One test scene per scenario, up to ``n``: the middle one (in the split's order) of those whose target
    moves at least :data:`FIGURE_MOVE_M` (15 m for vehicles, 3 m for pedestrians) with a manoeuvre other than
    straight, else of those that move that far, else of all; then turning scenes spread over the split. The
    middle, not the first: a text recording's first scenes come before anyone has walked its paths."""
    chosen = []
    agents = "pedestrians" if test.source in PEDESTRIAN_SOURCES else "vehicles"
    moves = np.linalg.norm(test.future[:, -1], axis=-1) >= FIGURE_MOVE_M[agents]
    for s in range(len(test.scenario_names)):
        candidates = np.flatnonzero(test.scenario == s)
        if len(candidates) == 0:
            continue
        ranked = [candidates[(kinds[candidates] > 0) & moves[candidates]], candidates[moves[candidates]], candidates]
        pool = next(r for r in ranked if len(r))
        chosen.append(int(pool[len(pool) // 2]))
    turning = [i for i in np.flatnonzero(kinds > 0) if i not in chosen]
    spread = [turning[j] for j in np.linspace(0, len(turning) - 1, max(n - len(chosen), 0)).astype(int)] if turning else []
    return list(dict.fromkeys(chosen + spread))[:n] or [0]


def _prediction_speed(test, inputs, config, reward_params, decoder_params, grid, n_samples: int) -> float:
    count = min(len(test), 256)
    part = test.subset(np.arange(count))
    args = (part, inputs[:count], config.reward, reward_params, config.decoder, decoder_params, grid,
            config.reward.horizon, n_samples, (FIGURE_K,))
    predict(*args)  # compile
    start = time.perf_counter()
    predict(*args)
    return count / (time.perf_counter() - start)


def _write_csv(path: Path, rows: list[dict]) -> list[str]:
    fields = list(dict.fromkeys(k for row in rows for k in row))
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fields)
        writer.writeheader()
        writer.writerows(rows)
    return fields


def _write_tables(out: Path, rows: list[dict], single_rows: list[dict], single_guess: str, test, names, kinds,
                  speeds: dict, loaded) -> None:
    fields = _write_csv(out / "results.csv", rows)
    _write_csv(out / "single_guess.csv", single_rows)
    metric_fields = [f for f in fields if f not in ("subset", "method", "scenes")]
    lines = [f"# Forecasting results: {test.source}, test split ({len(test)} scenes, {test.dt:g} s steps, "
             f"{test.n_past + 1} positions observed ({test.n_past * test.dt:g} s past), {test.n_future} predicted "
             f"({test.n_future * test.dt:g} s future))", ""]
    for subset in dict.fromkeys(r["subset"] for r in rows):
        chosen = [r for r in rows if r["subset"] == subset]
        lines += [f"## {subset} ({chosen[0]['scenes']} scenes)", "",
                  markdown_table([[r["method"], *(f"{r[m]:.3f}" for m in metric_fields if m in r)] for r in chosen],
                                 ["method", *metric_fields]), ""]
    single_fields = ["minADE_1", "minFDE_1", "miss_rate_1"]
    lines += [f"## the best single guess (K = 1 above: {single_guess})", ""]
    for subset in dict.fromkeys(r["subset"] for r in single_rows):
        chosen = [r for r in single_rows if r["subset"] == subset]
        lines += [f"### {subset} ({chosen[0]['scenes']} scenes)", "",
                  markdown_table([[r["method"], r["single_guess"], *(f"{r[m]:.3f}" for m in single_fields)]
                                  for r in chosen], ["method", "single guess", *single_fields]), ""]
    mix = [[name, *(int(((test.scenario == s) & (kinds == m)).sum()) for m in range(len(names))),
            int((test.scenario == s).sum())] for s, name in enumerate(test.scenario_names)]
    lines += ["## manoeuvre mix of the test split", "",
              markdown_table(mix, ["scenario", *names, "scenes"]), "",
              f"## prediction speed (K = {FIGURE_K}, after compilation)", "",
              markdown_table([[k, f"{v:.0f}"] for k, v in speeds.items()], ["method", "scenes/s"]), "",
              "Runs: " + ", ".join(str(run_dir) for run_dir, *_ in loaded), ""]
    (out / "results.md").write_text("\n".join(lines))
    write_json(out / "eval.json", {"rows": rows, "single_guess": single_guess, "single_guess_rows": single_rows,
                                   "prediction_scenes_per_s": speeds,
                                   "runs": [str(d) for d, *_ in loaded]})
