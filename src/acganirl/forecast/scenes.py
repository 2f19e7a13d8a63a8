"""Forecasting scenes: a target agent's past and future, its neighbours' past, and a raster, in the target's frame.

**Target frame.** The origin is the target's current position (the last past
position) and the x axis its heading, y to its left; metres. A world point p maps to
``R(-heading) (p - origin)`` and back by ``R(heading) q + origin``
(:func:`to_target_frame`, :func:`to_world_frame`). The heading comes from the past
only, never the future (:func:`heading_from_past`).

**A scene set** holds N scenes as arrays (one scene is one index):

==============  ===================  ===========================================================
field           shape                meaning
==============  ===================  ===========================================================
``past``        [N, H + 1, 2]        the target's positions, oldest first; ``past[:, -1]`` = (0, 0)
``future``      [N, F, 2]            the target's next F positions, one every ``dt`` seconds
``others``      [N, M, H + 1, 2]     up to M neighbours' positions at the past times; NaN where absent
``origin``      [N, 2]               the target frame's origin in world coordinates
``heading``     [N]                  the target frame's x axis in world coordinates, radians
``scenario``    [N] int              index into ``scenario_names`` (the source's sub-dataset)
``episode``     [N] int              the recording (episode, log or scene) the scene was cut from
``raster``      [N, C, R, R] uint8   optional map layers (``raster_channels``) over ``raster_extent``
==============  ===================  ===========================================================

``raster_extent`` = (x_min, x_max, y_min, y_max) in the target frame; raster row i
covers x from x_min + i * (x_max - x_min) / R (row 0 behind the target), column j
y from y_min + j * (y_max - y_min) / R (column 0 on the target's right).

Files (:func:`save_scene_splits`, :func:`load_scene_splits`): one compressed ``.npz``
holding any of the splits ``train``, ``val``, ``test`` as ``SPLIT.FIELD`` arrays plus a
JSON ``meta`` entry (dt, names, raster layout). Loading checks every shape and value
and names the first thing wrong in one line.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from acganirl.errors import UserError

SPLITS = ("train", "val", "test")
ARRAY_FIELDS = ("past", "future", "others", "origin", "heading", "scenario", "episode")
MIN_HEADING_DISPLACEMENT = 0.1
"""Metres the target must have moved over the past for its heading to be read off it (else the
recorded heading, or 0, is used): below this, position noise decides the direction."""


def rotation(angle) -> np.ndarray:
    """[..., 2, 2] rotation matrices by ``angle`` radians (counter-clockwise)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def to_target_frame(points, origin, heading) -> np.ndarray:
    """World points [..., 2] -> target frame, for one frame (origin [2], heading scalar)."""
    return (np.asarray(points, np.float64) - np.asarray(origin, np.float64)) @ rotation(float(heading))


def to_world_frame(points, origin, heading) -> np.ndarray:
    """Target-frame points [..., 2] -> world, the inverse of :func:`to_target_frame`."""
    return np.asarray(points, np.float64) @ rotation(float(heading)).T + np.asarray(origin, np.float64)


def heading_from_past(past_world, fallback: float = 0.0) -> float:
    """Direction of travel over the past positions [H + 1, 2] (world): of the last displacement of at least
    :data:`MIN_HEADING_DISPLACEMENT` back from the current position; ``fallback`` if the target stood still."""
    past_world = np.asarray(past_world, np.float64)
    current = past_world[-1]
    for earlier in past_world[-2::-1]:
        step = current - earlier
        if np.hypot(*step) >= MIN_HEADING_DISPLACEMENT:
            return float(np.arctan2(step[1], step[0]))
    return float(fallback)


@dataclass(frozen=True)
class SceneSet:
    """N scenes as arrays (module docstring); ``len`` is N, indexing with an index array gives a subset."""

    past: np.ndarray
    future: np.ndarray
    others: np.ndarray
    origin: np.ndarray
    heading: np.ndarray
    scenario: np.ndarray
    episode: np.ndarray
    dt: float
    scenario_names: tuple[str, ...]
    source: str
    raster: np.ndarray | None = None
    raster_channels: tuple[str, ...] = ()
    raster_extent: tuple[float, float, float, float] | None = None
    extra: dict = field(default_factory=dict)
    """Per-scene arrays a source adds (for example ``maneuver``: lane change or turn), [N, ...] each."""

    def __len__(self) -> int:
        return len(self.past)

    @property
    def n_past(self) -> int:
        """H: past positions before the current one."""
        return self.past.shape[1] - 1

    @property
    def n_future(self) -> int:
        return self.future.shape[1]

    def subset(self, index) -> "SceneSet":
        index = np.asarray(index)
        pick = lambda a: None if a is None else a[index]  # noqa: E731
        return replace(self, past=self.past[index], future=self.future[index], others=self.others[index],
                       origin=self.origin[index], heading=self.heading[index], scenario=self.scenario[index],
                       episode=self.episode[index], raster=pick(self.raster),
                       extra={k: v[index] for k, v in self.extra.items()})

    def future_world(self) -> np.ndarray:
        """[N, F, 2] the futures back in world coordinates."""
        return np.stack([to_world_frame(f, o, h) for f, o, h in zip(self.future, self.origin, self.heading)])

    def validate(self, where: str = "scene set") -> "SceneSet":
        """Raise :class:`UserError` naming the first field with a wrong shape or value; return self."""
        n = len(self.past)
        if self.past.ndim != 3 or self.past.shape[2] != 2 or self.past.shape[1] < 2:
            raise UserError(f"{where}: past must be [N, H + 1 >= 2, 2], got {self.past.shape}")
        expect = {"future": (n, None, 2), "others": (n, None, self.past.shape[1], 2), "origin": (n, 2),
                  "heading": (n,), "scenario": (n,), "episode": (n,)}
        for name, shape in expect.items():
            value = getattr(self, name)
            if value.ndim != len(shape) or any(s is not None and s != v for s, v in zip(shape, value.shape)):
                raise UserError(f"{where}: {name} must have shape {_shape_text(shape)}, got {value.shape}")
        if self.future.shape[1] < 1:
            raise UserError(f"{where}: future needs at least one position")
        for name in ("past", "future", "origin", "heading"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise UserError(f"{where}: {name} holds NaN or infinite values")
        if n and not np.allclose(self.past[:, -1], 0.0, atol=1e-4):
            raise UserError(f"{where}: past[:, -1] must be the target frame's origin (0, 0)")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise UserError(f"{where}: dt must be a positive number of seconds, got {self.dt}")
        if n and (self.scenario.min() < 0 or self.scenario.max() >= len(self.scenario_names)):
            raise UserError(f"{where}: scenario indices must lie in [0, {len(self.scenario_names)})")
        if self.raster is not None:
            r = self.raster
            if r.ndim != 4 or r.shape[0] != n or r.shape[1] != len(self.raster_channels) or r.shape[2] != r.shape[3]:
                raise UserError(f"{where}: raster must be [N, {len(self.raster_channels)}, R, R], got {r.shape}")
            if self.raster_extent is None or len(self.raster_extent) != 4:
                raise UserError(f"{where}: a raster needs raster_extent (x_min, x_max, y_min, y_max)")
        for name, value in self.extra.items():
            if len(value) != n:
                raise UserError(f"{where}: extra field {name} has {len(value)} rows for {n} scenes")
        return self


def _shape_text(shape) -> str:
    return "[" + ", ".join("*" if s is None else str(s) for s in shape) + "]"


def concatenate(sets: list[SceneSet]) -> SceneSet:
    """One set of the scenes of ``sets`` (same dt, source, names, raster layout); neighbours padded to the widest."""
    if not sets:
        raise UserError("no scene sets to concatenate")
    first = sets[0]
    width = max(s.others.shape[1] for s in sets)
    pad = lambda o: np.concatenate(  # noqa: E731
        [o, np.full((o.shape[0], width - o.shape[1], *o.shape[2:]), np.nan, o.dtype)], axis=1)
    cat = lambda name: np.concatenate([getattr(s, name) for s in sets])  # noqa: E731
    raster = None if first.raster is None else np.concatenate([s.raster for s in sets])
    return replace(first, past=cat("past"), future=cat("future"), others=np.concatenate([pad(s.others) for s in sets]),
                   origin=cat("origin"), heading=cat("heading"), scenario=cat("scenario"), episode=cat("episode"),
                   raster=raster, extra={k: np.concatenate([s.extra[k] for s in sets]) for k in first.extra})


def scenes_from_tracks(tracks: dict, dt: float, n_past: int, n_future: int, stride: int = 1, max_others: int = 8,
                       scenario: int = 0, episode: int = 0, scenario_names: tuple[str, ...] = ("default",),
                       source: str = "tracks", targets=None, headings: dict | None = None,
                       with_steps: bool = False):
    """Cut scenes from agent tracks on a common clock.

    ``tracks`` maps an agent id to (steps [T] int, positions [T, 2] world metres), steps
    counting ``dt``; a scene needs the target at every one of its n_past + 1 + n_future
    steps (gaps break it). Windows start every ``stride`` steps. Neighbours are the
    ``max_others`` agents nearest the target at the current step among those seen then;
    their positions at the past steps are NaN where they were not seen. ``targets``
    limits which agents become targets (default: all). ``headings`` (agent -> {step: radians},
    optional) gives the recorded heading used for a target that stood still over its past. With
    ``with_steps``, returns (scenes, [N] each scene's current step) instead of the scenes alone.
    """
    window = n_past + 1 + n_future
    lookup = {agent: dict(zip(np.asarray(steps).tolist(), np.asarray(xy, np.float64))) for agent, (steps, xy) in
              tracks.items()}
    rows = {name: [] for name in ARRAY_FIELDS}
    current_steps = []
    for agent in (tracks if targets is None else targets):
        steps = np.sort(np.asarray(tracks[agent][0], np.int64))
        if len(steps) < window:
            continue
        at = lookup[agent]
        for start in range(int(steps[0]), int(steps[-1]) - window + 2, stride):
            span = range(start, start + window)
            if any(t not in at for t in span):
                continue
            world = np.stack([at[t] for t in span])
            now = start + n_past
            past_world, future_world = world[: n_past + 1], world[n_past + 1:]
            recorded = (headings or {}).get(agent, {}).get(now, 0.0)
            heading = heading_from_past(past_world, fallback=recorded)
            origin = past_world[-1]
            neighbours = _nearest_others(lookup, agent, now, origin, max_others)
            others = np.full((max_others, n_past + 1, 2), np.nan)
            for k, other in enumerate(neighbours):
                for i, t in enumerate(range(start, now + 1)):
                    if t in lookup[other]:
                        others[k, i] = to_target_frame(lookup[other][t], origin, heading)
            rows["past"].append(to_target_frame(past_world, origin, heading))
            rows["future"].append(to_target_frame(future_world, origin, heading))
            rows["others"].append(others)
            rows["origin"].append(origin)
            rows["heading"].append(heading)
            rows["scenario"].append(scenario)
            rows["episode"].append(episode)
            current_steps.append(now)
    n_others_shape = (0, max_others, n_past + 1, 2)
    dtypes = {"scenario": np.int32, "episode": np.int32, "origin": np.float64, "heading": np.float64}
    arrays = {name: np.asarray(values, dtypes.get(name, np.float32)) for name, values in rows.items()}
    if not rows["past"]:
        arrays = {"past": np.zeros((0, n_past + 1, 2), np.float32), "future": np.zeros((0, n_future, 2), np.float32),
                  "others": np.zeros(n_others_shape, np.float32), "origin": np.zeros((0, 2)),
                  "heading": np.zeros(0), "scenario": np.zeros(0, np.int32),
                  "episode": np.zeros(0, np.int32)}
    scenes = SceneSet(**arrays, dt=float(dt), scenario_names=tuple(scenario_names), source=source)
    return (scenes, np.asarray(current_steps, np.int64)) if with_steps else scenes


def _nearest_others(lookup: dict, agent, step: int, origin, limit: int) -> list:
    seen = [(np.hypot(*(xy[step] - origin)), other) for other, xy in lookup.items() if other != agent and step in xy]
    return [other for _, other in sorted(seen, key=lambda pair: pair[0])[:limit]]


def save_scene_splits(path: Path, splits: dict[str, SceneSet]) -> None:
    """Write ``splits`` (any of train/val/test) to one compressed ``.npz``, atomically."""
    path = Path(path)
    arrays, meta = {}, {"splits": {}}
    for name, scenes in splits.items():
        if name not in SPLITS:
            raise UserError(f"unknown split {name!r}: use {', '.join(SPLITS)}")
        for f in ARRAY_FIELDS:
            arrays[f"{name}.{f}"] = getattr(scenes, f)
        if scenes.raster is not None:
            arrays[f"{name}.raster"] = scenes.raster
        for k, v in scenes.extra.items():
            arrays[f"{name}.extra.{k}"] = v
        meta["splits"][name] = {"dt": scenes.dt, "scenario_names": list(scenes.scenario_names),
                                "source": scenes.source, "raster_channels": list(scenes.raster_channels),
                                "raster_extent": None if scenes.raster_extent is None else list(scenes.raster_extent),
                                "extra": sorted(scenes.extra)}
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)


def load_scene_splits(path: Path) -> dict[str, SceneSet]:
    """The splits of a file written by :func:`save_scene_splits`, each validated."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"scene file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            contents = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        raise UserError(f"scene file {path} is not a readable .npz ({type(err).__name__}: {err})") from None
    if "meta" not in contents:
        raise UserError(f"scene file {path} has no 'meta' entry: not written by acganirl forecast")
    try:
        meta = json.loads(contents["meta"].tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise UserError(f"scene file {path}: its 'meta' entry is not valid JSON") from None
    splits = {}
    for name, info in meta.get("splits", {}).items():
        missing = [f for f in ARRAY_FIELDS if f"{name}.{f}" not in contents]
        if missing:
            raise UserError(f"scene file {path}: split {name} lacks {', '.join(missing)}")
        extent = info.get("raster_extent")
        scenes = SceneSet(**{f: contents[f"{name}.{f}"] for f in ARRAY_FIELDS}, dt=float(info["dt"]),
                          scenario_names=tuple(info["scenario_names"]), source=info["source"],
                          raster=contents.get(f"{name}.raster"), raster_channels=tuple(info["raster_channels"]),
                          raster_extent=None if extent is None else tuple(extent),
                          extra={k: contents[f"{name}.extra.{k}"] for k in info.get("extra", [])})
        splits[name] = scenes.validate(f"scene file {path}, split {name}")
    if not splits:
        raise UserError(f"scene file {path} holds no splits")
    return splits


def split_by_episode(scenes: SceneSet, fractions=(0.7, 0.15, 0.15), seed: int = 0) -> dict[str, SceneSet]:
    """Train / val / test by whole recordings (no recording's scenes in two splits), shuffled by ``seed``."""
    episodes = np.unique(scenes.episode)
    if len(episodes) < 3:
        raise UserError(f"splitting by recording needs at least 3 recordings, got {len(episodes)}")
    order = np.random.default_rng(seed).permutation(episodes)
    n_val = max(1, int(round(fractions[1] * len(order))))
    n_test = max(1, int(round(fractions[2] * len(order))))
    groups = np.split(order, [len(order) - n_val - n_test, len(order) - n_test])
    return {name: scenes.subset(np.flatnonzero(np.isin(scenes.episode, group))) for name, group in zip(SPLITS, groups)}
