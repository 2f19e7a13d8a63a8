"""``acganirl forecast train`` and ``eval``: one forecasting run in a run directory, and the results table.

Sources (:class:`DataConfig`): the embedded highway-env scene file (default;
:mod:`.highway_scenes`), any scene file written by ``forecast make-data``, trajectory
text files (:mod:`.text_tracks`) or nuScenes' tables (:mod:`.nuscenes_tables`). Text files
come with their own splits as ``--data.train/val/test`` paths or as a ``--data.text`` folder
holding ``train/``, ``val/`` and ``test/``, and their cut scenes are cached
(:mod:`.scene_cache`). A source without splits is split by recording (:func:`~.scenes.split_by_episode`) with the run's
seed, or, with fewer than three recordings, in the order the scenes were cut (target by
target, each in time order): the first 70% train, the next 15% validate, the last 15% test,
so no target's windows sit in two splits except at the two cuts.

The run directory::

    config.json, provenance.json   resolved config; versions, command, start time
    training.csv                   the reward's training NLL every 100 steps, validation NLL every epoch
    checkpoint.pkl                 reward params, optimiser and epoch, every ``checkpoint_every`` epochs
    reward.msgpack, decoder.msgpack  the trained reward model and trajectory decoder
    virtual_plans.npz              with ``virtual=True``: the generator's plans in the training scenes
    summary.json                   scenes, grid coverage, path statistics, speeds, generator costs, wall time

``eval`` (:func:`evaluate_runs`) predicts the test split with each run and writes, beside
the constant-velocity and CTRV baselines, ``results.md`` / ``results.csv`` (overall and
on the manoeuvre subset: lane change / turn for vehicles, turning / stopping for
pedestrians) and ``figure5.png``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Literal

import jax
import numpy as np
from flax import serialization

from acganirl.config import to_dict
from acganirl.errors import UserError
from acganirl.forecast.decoder import DecoderConfig, train_decoder
from acganirl.forecast.features import channel_names, check_input_groups, scene_inputs
from acganirl.forecast.grid import GridSpec, expert_path, futures_inside, padded_expert_paths
from acganirl.forecast.model import RewardTrainConfig, check_reward_config, train_reward
from acganirl.forecast.scenes import SPLITS, SceneSet, load_scene_splits, split_by_episode
from acganirl.forecast.virtual import VirtualConfig, virtual_plans
from acganirl.rundir import RunDir, atomic_write_bytes, write_json
from acganirl.shipped_data import DEFAULT_SCENE_FILE

DEFAULT_EXTENTS = {
    "highway-env": (-30.0, 145.0, -40.0, 60.0),
    "nuscenes": (-10.0, 40.0, -25.0, 25.0),
    "text": (-4.0, 9.0, -6.5, 6.5),
}
"""Grid extents (x_min, x_max, y_min, y_max) per source (README, "Vehicle forecasting"). highway-env: 6 s at
highway speed (median 21 m/s) reaches up to 143 m ahead (99th percentile), intersection turns end up to 37 m to
the side; 99.5% of the test futures end inside. nuScenes: P2T's 50 m x 50 m. Text (pedestrians): 13 m x 13 m
of 1 m cells (:data:`DEFAULT_GRID_SIZES`), measured on the synthetic crowds (BENCHMARKS.md, "Pedestrian
forecasting"): 99.5% of the 4.8 s futures end inside; against 25 x 25 cells of 1 m it had the same validation
NLL (4.70 and 4.72 after 12 epochs) and minADE_5 (0.42), minADE_1 0.68 against 0.67, and trained 5.3x faster;
25 x 25 cells of 0.5 m did no better (0.70 and 0.42). A run records the grid it used, so a changed default does
not change a trained run's grid."""
DEFAULT_GRID_SIZES = {"highway-env": 25, "nuscenes": 25, "text": 13}
"""Cells per side per source: P2T's 25, and 13 for pedestrians (:data:`DEFAULT_EXTENTS`)."""


@dataclass(frozen=True)
class DataConfig:
    """Where the scenes come from (one of ``scenes``, ``text``, ``nuscenes``; default: the embedded file)."""

    scenes: str | None = None
    """A scene file (.npz) with train / val / test splits; default: the embedded highway-env set."""
    text: str | None = None
    """Trajectory text file(s) or a folder of them: ``frame agent_id x y``; a folder of train/ val/ test/ folders."""
    train: str | None = None
    """text: the training split, a .txt file or a folder of them (with val and test, instead of text)."""
    val: str | None = None
    """text: the validation split, a .txt file or a folder of them."""
    test: str | None = None
    """text: the test split, a .txt file or a folder of them."""
    protocol: Literal["custom", "pedestrian"] = "custom"
    """text: ``pedestrian`` (ETH/UCY: 8 observed, the current included, 12 predicted, 0.4 s) sets dt and the counts."""
    frame_step: float = 1.0
    """text: frame numbers per time step."""
    dt: float = 0.4
    """text: seconds per time step."""
    n_past: int = 8
    """text: past positions before the current one (a scene observes n_past + 1 positions)."""
    n_future: int = 12
    """text: future positions."""
    cache: bool = True
    """text: keep the scenes cut from each file, by a hash of its content and the cut settings."""
    cache_dir: str | None = None
    """text: the scene cache's folder; default ``$XDG_CACHE_HOME/acganirl/forecast`` (``~/.cache/...``)."""
    walked: bool = True
    """text: add the ``walked`` raster layer, the cells anyone of the recording was seen in before the scene's
    current step (:mod:`.walked`): the only map a recording without one has. On the synthetic crowds it lowered
    the validation NLL from 4.70 to 4.63 and minFDE_5 by 10% (two seeds, BENCHMARKS.md)."""
    nuscenes: str | None = None
    """nuScenes data root (the folder holding ``VERSION/``)."""
    version: str = "v1.0-mini"


@dataclass(frozen=True)
class ForecastConfig:
    data: DataConfig = field(default_factory=DataConfig)
    extent: tuple[float, float, float, float] | None = None
    """Grid extent in the target frame; default: the source's (:data:`DEFAULT_EXTENTS`)."""
    grid_size: int | None = None
    """Cells per side of the planning grid; default: the source's (:data:`DEFAULT_GRID_SIZES`: 25, P2T's, for
    vehicles; 13 for pedestrians). Set it with ``--extent`` to keep the cells the size you want."""
    reward: RewardTrainConfig = field(default_factory=RewardTrainConfig)
    decoder: DecoderConfig = field(default_factory=DecoderConfig)
    drop_inputs: tuple[str, ...] = ()
    """Ablation: input groups the encoder sees as zeros (``neighbours``, ``history``, ``raster``,
    ``constant_velocity``, ``position``, ``motion``; :data:`~.features.INPUT_GROUPS`), in training and in eval."""
    virtual: bool = False
    """Add the AC generator's virtual expert plans (:mod:`.virtual`) to the reward's training set."""
    generator: VirtualConfig = field(default_factory=VirtualConfig)
    checkpoint_every: int = 10
    """Epochs between checkpoints of the reward training."""
    seed: int = 0
    """Seeds the split of a source without one, and the generator."""


def load_splits(data: DataConfig, seed: int) -> dict[str, SceneSet]:
    """train / val / test scene sets of the configured source (module docstring)."""
    chosen = [name for name in ("scenes", "text", "nuscenes") if getattr(data, name)]
    if any(getattr(data, s) for s in SPLITS):
        chosen.append("train/val/test")
    if len(chosen) > 1:
        raise UserError(f"give one data source, not {' and '.join('--data.' + c for c in chosen)}")
    if chosen == ["text"] or chosen == ["train/val/test"]:
        return load_text_splits(data, seed)
    if data.nuscenes:
        from acganirl.forecast.nuscenes_tables import load_nuscenes_tables
        return split_scenes(load_nuscenes_tables(data.nuscenes, data.version), seed)
    path = Path(data.scenes) if data.scenes else DEFAULT_SCENE_FILE
    splits = load_scene_splits(path)
    missing = [s for s in SPLITS if s not in splits]
    if missing:
        raise UserError(f"scene file {path} lacks the {', '.join(missing)} split(s)")
    return splits


def text_window(data: DataConfig) -> dict:
    """dt, n_past, n_future and stride of the text source: the protocol's, or the fields as given. A protocol
    with a field set to neither its default nor the protocol's value is a :class:`UserError`."""
    if data.protocol == "custom":
        return {"dt": data.dt, "n_past": data.n_past, "n_future": data.n_future, "stride": 1}
    from acganirl.forecast.text_tracks import PROTOCOLS
    if data.protocol not in PROTOCOLS:
        raise UserError(f"unknown protocol {data.protocol!r}: use custom or {', '.join(PROTOCOLS)}")
    protocol = PROTOCOLS[data.protocol]
    fixed = {"dt": protocol.dt, "n_past": protocol.n_past, "n_future": protocol.predicted}
    defaults = {f.name: f.default for f in fields(DataConfig)}
    for name, value in fixed.items():
        given = getattr(data, name)
        if given not in (value, defaults[name]):
            flag = "--data." + name.replace("_", "-")
            raise UserError(f"--data.protocol {data.protocol} sets {flag} {value:g}: drop {flag} {given:g}")
    return {**fixed, "stride": protocol.stride}


def text_split_paths(data: DataConfig) -> dict[str, str] | None:
    """The text source's own train / val / test paths (``--data.train/val/test`` or a ``--data.text`` folder of
    split folders), or None for one path to split by recording."""
    from acganirl.forecast.text_tracks import split_paths
    given = {s: getattr(data, s) for s in SPLITS if getattr(data, s)}
    if given and len(given) < len(SPLITS):
        missing = [s for s in SPLITS if s not in given]
        raise UserError(f"--data.{' and --data.'.join(given)} needs --data.{' and --data.'.join(missing)} too: "
                        f"give all of --data.train, --data.val and --data.test")
    return given or (split_paths(data.text) if data.text else None)


def load_text_splits(data: DataConfig, seed: int) -> dict[str, SceneSet]:
    """The text source's splits: its own (:func:`text_split_paths`), else one path split by recording."""
    from acganirl.forecast.scene_cache import default_cache_dir
    from acganirl.forecast.text_tracks import load_text_track_files
    cache_dir = (Path(data.cache_dir) if data.cache_dir else default_cache_dir()) if data.cache else None
    options = {"frame_step": data.frame_step, "cache_dir": cache_dir, "walked": data.walked, **text_window(data)}
    paths = text_split_paths(data)
    if paths is None:
        return split_scenes(load_text_track_files([data.text], **options), seed)
    splits = {}
    for split, path in paths.items():
        try:
            splits[split] = load_text_track_files([path], **options)
        except UserError as err:
            raise UserError(f"{split} split: {err}") from None
    return splits


def split_scenes(scenes: SceneSet, seed: int) -> dict[str, SceneSet]:
    """By recording when there are at least three, else in cutting order (module docstring)."""
    if len(np.unique(scenes.episode)) >= 3:
        return split_by_episode(scenes, seed=seed)
    order = np.arange(len(scenes))
    n = len(order)
    cut1, cut2 = int(0.7 * n), int(0.85 * n)
    if cut1 < 1 or cut2 <= cut1 or cut2 >= n:
        raise UserError(f"{n} scenes are too few to split into train, validation and test")
    return {"train": scenes.subset(order[:cut1]), "val": scenes.subset(order[cut1:cut2]),
            "test": scenes.subset(order[cut2:])}


def grid_for(config: ForecastConfig, scenes: SceneSet) -> GridSpec:
    extent = config.extent or DEFAULT_EXTENTS.get(scenes.source)
    if extent is None:
        raise UserError(f"no default grid extent for source {scenes.source!r}: pass --extent X_MIN X_MAX Y_MIN Y_MAX")
    size = config.grid_size or DEFAULT_GRID_SIZES.get(scenes.source, 25)
    return GridSpec(tuple(float(v) for v in extent), size)


def train_run(config: ForecastConfig, run_dir: Path, resume: bool = False, log=print) -> dict:
    """Train the reward (and virtual plans, and the decoder) of one run; write the run directory."""
    check_input_groups(config.drop_inputs)  # before anything is read or written
    check_reward_config(config.reward)
    start = time.perf_counter()
    splits = load_splits(config.data, config.seed)
    train, val = splits["train"], splits["val"]
    grid = grid_for(config, train)
    config = replace(config, extent=grid.extent, grid_size=grid.size)  # kept when a source's default changes
    run = RunDir.open_existing(run_dir) if resume else RunDir.create(run_dir, to_dict(config))
    horizon = config.reward.horizon
    inputs = scene_inputs(train, grid, config.drop_inputs)
    cells, actions, lengths = padded_expert_paths(grid, train.future, horizon)
    raw_lengths = np.array([len(expert_path(grid, f)) - 1 for f in train.future])
    plans_cells, plans_actions = cells[:, None], actions[:, None]
    weights = np.ones((len(train), 1), np.float32)
    generator = {}
    if config.virtual:
        plans_file = run.path / "virtual_plans.npz"
        if plans_file.is_file():
            with np.load(plans_file) as saved:
                (v_cells, v_actions, v_lengths), generator = (saved["cells"], saved["actions"], saved["lengths"]), \
                    dict(zip(saved["info_keys"].tolist(), saved["info_values"].tolist()))
        else:
            log(f"AC generator: {config.generator.train.total_steps} grid-MDP interactions over {len(train)} scenes")
            (v_cells, v_actions, v_lengths), generator = virtual_plans(inputs, cells, actions, grid.start_cell,
                                                                       horizon, config.generator, config.seed)
            _save_npz(plans_file, cells=v_cells, actions=v_actions, lengths=v_lengths,
                      info_keys=np.array(list(generator)), info_values=np.array(list(generator.values()), float))
        plans_cells = np.stack([cells, v_cells], 1)
        plans_actions = np.stack([actions, v_actions], 1)
        weights = np.concatenate([weights, np.full((len(train), 1), config.reward.virtual_weight, np.float32)], 1)
        generator["virtual_mean_moves"] = float(v_lengths.mean())
    val_inputs = scene_inputs(val, grid, config.drop_inputs)
    val_cells, val_actions, _ = padded_expert_paths(grid, val.future, horizon)
    params, history = train_reward(inputs, plans_cells, plans_actions, config.reward, weights=weights,
                                   validation=(val_inputs, val_cells[:, None], val_actions[:, None]), log=log, run=run,
                                   checkpoint_every=config.checkpoint_every)
    reward_wall = max((h.get("wall_s", 0.0) for h in history), default=0.0)  # every invocation's, not only this one's
    atomic_write_bytes(run.path / "reward.msgpack", serialization.msgpack_serialize(jax.device_get(params)))
    t = time.perf_counter()
    decoder_params, decoder_mse = train_decoder(train, grid.centres().reshape(-1, 2), cells, lengths, config.decoder,
                                                log=log)
    decoder_wall = time.perf_counter() - t
    atomic_write_bytes(run.path / "decoder.msgpack", serialization.msgpack_serialize(jax.device_get(decoder_params)))
    steps = max((h["step"] for h in history), default=0)
    summary = {
        "source": train.source, "scenes": {s: len(v) for s, v in splits.items()},
        "scenarios": list(train.scenario_names), "grid": {"extent": list(grid.extent), "size": grid.size,
                                                          "cell_m": list(grid.cell_size)},
        "channels": list(channel_names(train)),
        "test_futures_inside_grid": futures_inside(grid, splits["test"].future),
        "train_futures_inside_grid": futures_inside(grid, train.future),
        "expert_moves": {"median": float(np.median(lengths)), "max": int(raw_lengths.max()),
                         "cut_at_horizon": float(np.mean(raw_lengths > horizon))},
        "reward_training": {"max_epochs": config.reward.epochs, "steps": steps,
                            "wall_time_s": reward_wall,
                            "scenes_per_s": steps * config.reward.batch_size / reward_wall if reward_wall else None,
                            "final_train_nll": next((h["train_nll"] for h in reversed(history)
                                                     if h["train_nll"] != ""), None),
                            **_validation_summary(history)},
        "decoder": {"train_mse_m2": decoder_mse, "wall_time_s": decoder_wall},
        "virtual": config.virtual, "generator": generator,
        "wall_time_s": time.perf_counter() - start,
        "resumed": resume,
    }
    write_json(run.path / "summary.json", summary)
    return summary


def _validation_summary(history: list[dict]) -> dict:
    """Epochs run, the epoch whose parameters were kept (lowest validation NLL) and that NLL."""
    rows = [h for h in history if h["val_nll"] != ""]
    if not rows:
        return {}
    best = min(rows, key=lambda h: h["val_nll"])
    return {"epochs_run": rows[-1]["epoch"] + 1, "kept_epoch": best["epoch"] + 1, "lowest_val_nll": best["val_nll"],
            "last_val_nll": rows[-1]["val_nll"]}


def _save_npz(path: Path, **arrays) -> None:
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)


def load_run(run_dir: Path):
    """(config, reward params, decoder params) of a trained run; one-line errors for what is missing."""
    from acganirl.forecast.model import SceneReward

    run = RunDir.open_existing(run_dir)
    config = forecast_config_from_dict(run.read_config())
    for name in ("reward.msgpack", "decoder.msgpack"):
        if not (run.path / name).is_file():
            raise UserError(f"{run.path} has no {name}: its training did not finish (forecast train --resume)")
    splits = load_splits(config.data, config.seed)
    grid = grid_for(config, splits["train"])
    sample = scene_inputs(splits["train"].subset(np.arange(1)), grid)
    reward_template = SceneReward.from_config(config.reward).init(jax.random.PRNGKey(0), sample[0])
    reward_params = _restore(run.path / "reward.msgpack", reward_template)
    decoder_template = _decoder_template(config, splits["train"], grid)
    decoder_params = _restore(run.path / "decoder.msgpack", decoder_template)
    return config, splits, grid, reward_params, decoder_params


def _decoder_template(config, scenes, grid):
    import jax.numpy as jnp

    from acganirl.forecast.decoder import PLAN_POINTS, TrajectoryDecoder, history_features
    net = TrajectoryDecoder(scenes.n_future, config.decoder.hidden)
    history = history_features(scenes.past[:1], scenes.dt)
    return net.init(jax.random.PRNGKey(0), jnp.zeros((1, PLAN_POINTS, 2)), history,
                    jnp.zeros((1, scenes.n_future, 2)))


def _restore(path: Path, template):
    try:
        return serialization.from_bytes(template, path.read_bytes())
    except Exception as exc:  # a truncated or foreign file
        raise UserError(f"{path} is not a checkpoint of this model ({type(exc).__name__})") from None


def forecast_config_from_dict(raw: dict) -> ForecastConfig:
    """Rebuild a :class:`ForecastConfig` from its ``config.json``; a run recorded before the walked map existed
    (no ``data.walked``) trained without it."""
    from acganirl.config import from_dict
    raw = {**raw, "data": {"walked": False, **raw.get("data", {})}}
    return from_dict(ForecastConfig, raw)
