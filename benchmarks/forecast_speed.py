"""Forecasting speed: a reward-training step and prediction (K = 5), with this planner and, optionally, another
planner or other encoders.

Uses a trained run folder (default: the committed highway-env model) and its test scenes: the
training step is the loss and gradient of a batch of ``--batch`` scenes' expert plans through the
encoder and the planner (the optimiser step is left out), prediction is ``forecast eval``'s (200
sampled plans per scene, K-means, the decoder) on ``--predict-scenes`` scenes. Each is timed after its
compilation, ``--repeats`` times, alternating between the rows so that all see the same load.
An ``--encoder`` row changes reward-model fields (``pointwise_layers=3``, ``widths=16,16,16,16``) and is
timed for training only, with freshly initialised parameters (a step's cost does not depend on their values);
``--bfloat16`` adds a row with the run's encoder computing in bfloat16 (parameters and inputs cast, the maps
cast back to float32 for the planner).

    git show REV:src/acganirl/forecast/planning.py > /tmp/planning_old.py
    python benchmarks/forecast_speed.py --reference-planner /tmp/planning_old.py --out RESULTS.json
    python benchmarks/forecast_speed.py --encoder pointwise_layers=3 --encoder widths=16,16,16,16
    python benchmarks/forecast_speed.py --components   # where a training step's time goes

``--components`` times the parts of the run's training step on the same batch: the encoder's forward pass, its
forward and backward pass, the planner's loss and gradient given the maps, and one 32 -> 32 3 x 3 convolution
of the batch (forward, input gradient, weight gradient), with XLA's FLOP count of the encoder's pass and a
large float32 matmul's rate in the same run for scale.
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


def _bfloat16_loss(net, horizon: int):
    """:func:`make_loss` with the encoder in bfloat16 and the planner in float32."""
    def loss(params, inputs, cells, actions, weights):
        params = jax.tree.map(lambda a: a.astype(jnp.bfloat16), params)

        def scene_nll(x, c, a):
            path, goal = net.apply(params, x.astype(jnp.bfloat16))
            return -planning.plan_log_likelihood(path.astype(jnp.float32), goal.astype(jnp.float32), c, a, horizon)

        nll = jax.vmap(scene_nll)(inputs, cells, actions)
        return jnp.sum(weights * nll) / jnp.sum(weights)

    return loss


def _components(net, params, batch, horizon: int, repeats: int) -> dict:
    """Milliseconds of each part of a training step (module docstring), best of ``repeats``."""
    inputs, cells, actions, _ = batch
    inputs = jnp.asarray(inputs)
    maps = jax.jit(lambda p, x: jax.vmap(lambda one: net.apply(p, one))(x))

    def encoder_objective(p, x):  # any scalar of both maps: the backward pass is the encoder's whatever the loss
        path, goal = maps(p, x)
        return jnp.sum(path) + jnp.sum(goal * goal)

    def planner_loss(path, goal):
        nll = jax.vmap(lambda a, b, c, d: -planning.plan_log_likelihood(a, b, c, d, horizon))
        return jnp.mean(nll(path, goal, cells, actions))

    encoder_grad = jax.jit(jax.grad(encoder_objective))
    planner_grad = jax.jit(jax.grad(planner_loss, argnums=(0, 1)))
    path, goal = maps(params, inputs)
    width = 32
    x = jax.random.normal(jax.random.PRNGKey(0), (*inputs.shape[:3], width))
    w = jax.random.normal(jax.random.PRNGKey(1), (3, 3, width, width)) * 0.1
    conv = lambda x, w: jax.lax.conv_general_dilated(x, w, (1, 1), ((1, 1), (1, 1)),  # noqa: E731
                                                     dimension_numbers=("NHWC", "HWIO", "NHWC"))
    out = conv(x, w)
    conv_dx = jax.jit(lambda x, w, g: jax.vjp(lambda x: conv(x, w), x)[1](g)[0])
    conv_dw = jax.jit(lambda x, w, g: jax.vjp(lambda w: conv(x, w), w)[1](g)[0])
    big = jnp.ones((4096, 4096), jnp.float32)
    matmul = jax.jit(lambda a: a @ a)
    parts = {"encoder forward": (maps, (params, inputs)),
             "encoder forward and backward": (encoder_grad, (params, inputs)),
             "planner loss and gradient": (planner_grad, (path, goal)),
             "conv 32->32 forward": (jax.jit(conv), (x, w)),
             "conv 32->32 input gradient": (conv_dx, (x, w, out)),
             "conv 32->32 weight gradient": (conv_dw, (x, w, out)),
             "matmul 4096^3": (matmul, (big,))}
    ms = {}
    for name, (fn, args) in parts.items():
        jax.block_until_ready(fn(*args))  # compile
        ms[name] = 1e3 * _best_of(lambda: fn(*args), repeats)
    cost = encoder_grad.lower(params, inputs).compile().cost_analysis()
    flops = (cost[0] if isinstance(cost, list) else cost)["flops"]
    report = {"ms": ms, "encoder_forward_backward_gflop": flops / 1e9,
              "encoder_forward_backward_gflop_per_s": flops / 1e6 / ms["encoder forward and backward"],
              "matmul_gflop_per_s": 2 * 4096 ** 3 / 1e6 / ms["matmul 4096^3"]}
    for name, value in ms.items():
        print(f"  {name}: {value:.1f} ms")
    print(f"  encoder forward and backward: {flops / 1e9:.2f} GFLOP, "
          f"{report['encoder_forward_backward_gflop_per_s']:.0f} GFLOP/s; the large matmul "
          f"{report['matmul_gflop_per_s']:.0f} GFLOP/s")
    return report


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
    parser.add_argument("--bfloat16", action="store_true", help="also time the run's encoder in bfloat16")
    parser.add_argument("--components", action="store_true", help="also time the parts of a training step")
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
    if args.bfloat16:
        step = jax.jit(jax.value_and_grad(_bfloat16_loss(SceneReward.from_config(config.reward), horizon)))
        jax.block_until_ready(step(reward_params, *batch))  # compile
        steps["encoder in bfloat16"] = (planning, step, reward_params)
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
    if args.components:
        print(f"the parts of a training step (batch {args.batch}):")
        report["components"] = _components(SceneReward.from_config(config.reward), reward_params, batch, horizon,
                                           args.repeats)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
