"""Forecasting speed: a reward-training step and prediction (K = 5), with this planner and, optionally, another
planner or other encoders.

Uses a trained run folder (default: the committed highway-env model) and its test scenes: the
training step is the loss and gradient of a batch of ``--batch`` scenes' expert plans through the
encoder and the planner (the optimiser step is left out), prediction is ``forecast eval``'s (200
sampled plans per scene, K-means, the decoder) on ``--predict-scenes`` scenes. Each is timed after its
compilation, ``--repeats`` times, alternating between the rows so that all see the same load.
An ``--encoder`` row changes reward-model fields (``pointwise_layers=3``, ``widths=16,16,16,16``) and is
timed for training only, with freshly initialised parameters (a step's cost does not depend on their values).

    git show REV:src/acganirl/forecast/planning.py > /tmp/planning_old.py
    python benchmarks/forecast_speed.py --reference-planner /tmp/planning_old.py --out RESULTS.json
    python benchmarks/forecast_speed.py --encoder pointwise_layers=3 --encoder widths=16,16,16,16
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import json
import os
import time
from dataclasses import replace
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from acganirl.forecast import model as model_module
from acganirl.forecast import predict as predict_module
from acganirl.forecast import planning
from acganirl.forecast.experiment import forecast_config_from_dict, grid_for, load_splits
from acganirl.forecast.features import scene_inputs
from acganirl.forecast.grid import padded_expert_paths
from acganirl.forecast.model import SceneReward, make_loss
from acganirl.forecast.predict import predict
from acganirl.rundir import RunDir

DEFAULT_RUN = Path(__file__).parent / "results" / "forecast" / "model"


def _load_module(path: Path):
    spec = importlib.util.spec_from_file_location("reference_planning", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_PREDICTORS: dict = {}


def _use(module) -> None:
    """Make the training loss and the predictor use ``module``'s planner, each planner with its own compiled
    predictor (traced with its ``sample_plans`` on first use, then reused)."""
    model_module.plan_log_likelihood = module.plan_log_likelihood
    predict_module.sample_plans = module.sample_plans
    if module not in _PREDICTORS:
        _PREDICTORS[module] = functools.lru_cache(maxsize=8)(predict_module.compiled_predictor.__wrapped__)
    predict_module.compiled_predictor = _PREDICTORS[module]


def _encoder_fields(spec: str) -> dict:
    """``name=value[,value...]`` -> a reward-config field (an int, or a tuple of ints)."""
    name, _, value = spec.partition("=")
    parts = tuple(int(v) for v in value.split(","))
    return {name: parts if "," in value or name == "widths" else parts[0]}


def _best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", type=Path, default=DEFAULT_RUN)
    parser.add_argument("--reference-planner", type=Path, default=None,
                        help="another planning.py (e.g. an earlier revision's) to time beside this one")
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--predict-scenes", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--encoder", action="append", default=[],
                        help="a reward-model variant to time for training beside the run's (FIELD=VALUE, repeatable)")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()

    run = RunDir.open_existing(args.run)
    config = forecast_config_from_dict(run.read_config())
    from flax import serialization
    reward_params = serialization.msgpack_restore((args.run / "reward.msgpack").read_bytes())
    decoder_params = serialization.msgpack_restore((args.run / "decoder.msgpack").read_bytes())
    splits = load_splits(config.data, config.seed)
    grid = grid_for(config, splits["train"])
    horizon = config.reward.horizon
    train = splits["train"].subset(np.arange(args.batch))
    inputs = scene_inputs(train, grid, config.drop_inputs)
    cells, actions, _ = padded_expert_paths(grid, train.future, horizon)
    batch = (inputs, cells[:, None], actions[:, None], np.ones((args.batch, 1), np.float32))
    test = splits["test"].subset(np.arange(min(args.predict_scenes, len(splits["test"]))))
    test_inputs = scene_inputs(test, grid, config.drop_inputs)
    planners = {"this planner": planning}
    if args.reference_planner is not None:
        planners["reference planner"] = _load_module(args.reference_planner)
    steps, predictors = {}, {}
    for name, module in planners.items():
        _use(module)
        step = jax.jit(jax.value_and_grad(make_loss(SceneReward.from_config(config.reward), horizon)))
        jax.block_until_ready(step(reward_params, *batch))  # compile
        steps[name] = (module, step, reward_params)
        predict_args = (test, test_inputs, config.reward, reward_params, config.decoder, decoder_params, grid,
                        horizon, 200, (5,))
        predict(*predict_args)  # compile
        predictors[name] = predict_args
    for spec in args.encoder:
        net = SceneReward.from_config(replace(config.reward, **_encoder_fields(spec)))
        params = net.init(jax.random.PRNGKey(0), jnp.asarray(inputs[0]))
        _use(planning)
        step = jax.jit(jax.value_and_grad(make_loss(net, horizon)))
        jax.block_until_ready(step(params, *batch))  # compile
        steps[f"encoder {spec}"] = (planning, step, params)
    results = {name: {"train_s": [], "predict_s": []} for name in steps}
    for _ in range(args.repeats):  # alternate, so that a change in the machine's load hits every row
        for name, (module, step, params) in steps.items():
            _use(module)
            results[name]["train_s"].append(_best_of(lambda: step(params, *batch), 1))
            if name in predictors:
                results[name]["predict_s"].append(_best_of(lambda: predict(*predictors[name]).by_k[5], 1))
    report = {"run": str(args.run), "batch": args.batch, "predict_scenes": len(test), "grid": grid.size,
              "horizon": horizon, "load_average_1min": os.getloadavg()[0], "rows": {}}
    for name, r in results.items():
        train_rate = args.batch / min(r["train_s"])
        row = {"training_scenes_per_s": train_rate, "train_step_s": r["train_s"]}
        line = f"{name}: reward training {train_rate:.0f} scenes/s (loss and gradient, batch {args.batch})"
        if r["predict_s"]:
            row.update(prediction_scenes_per_s=len(test) / min(r["predict_s"]), predict_s=r["predict_s"])
            line += f", prediction {row['prediction_scenes_per_s']:.0f} scenes/s (K = 5, 200 plans)"
        report["rows"][name] = row
        print(line)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
