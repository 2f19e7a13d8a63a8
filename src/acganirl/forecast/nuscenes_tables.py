"""Scenes from nuScenes, read straight from its JSON tables with the standard library.

The nuScenes devkit is not imported or needed: it pins numpy < 2, which current JAX
cannot share a process with. The tables are those of the v1.0 release, in
``DATAROOT/VERSION/`` (e.g. ``v1.0-mini/``); of each record only these keys are read:

=====================  ==============================================================
table                  keys read
=====================  ==============================================================
``scene``              token, name, first_sample_token, last_sample_token, log_token
``sample``             token, timestamp (microseconds), scene_token, next ("" at the end)
``sample_annotation``  token, sample_token, instance_token, translation [x, y, z] (metres, global frame),
                       rotation [w, x, y, z] (a quaternion, global frame)
``instance``           token, category_token
``category``           token, name (e.g. ``vehicle.car``, ``human.pedestrian.adult``)
``log``                token, location (e.g. ``singapore-onenorth``)
=====================  ==============================================================

**Clock.** Samples are the 2 Hz keyframes: a scene's samples, in the order of
``first_sample_token`` and ``next``, are its steps 0, 1, 2, ... of ``dt = 0.5`` s.
Consecutive samples further than :data:`GAP_TOLERANCE` from 0.5 s apart stop the load
with an error naming the scene.

**Scenes** are cut by :func:`acganirl.forecast.scenes.scenes_from_tracks` once per
nuScenes scene, from each instance's annotated (x, y) per sample. The targets are the
instances whose category name starts with one of ``categories``; the neighbours are all
annotated instances, pedestrians and cyclists included. The episode is the scene's
position in ``scene.json``; ``scenario_names`` are the locations of the scenes' logs,
sorted, and a scene's scenario index is its log's location. ``source`` is ``"nuscenes"``.

**Heading.** A target's frame takes its heading from its past motion
(:func:`acganirl.forecast.scenes.heading_from_past`); a target that stood still over its
past (a parked car) gets instead its annotated yaw at the current sample, read off the
rotation quaternion by :func:`yaw_from_quaternion`, so that it faces where its box faces
rather than along the world x axis.

**Not used.** Maps: no raster is made (``raster=None``).

Tested only on a small fixture written in the tables' format, not on the real dataset.
Anything missing or inconsistent (a table file, invalid JSON, a record without a key
read here, a token pointing to no record) is a :class:`~acganirl.errors.UserError` naming
the file and the token.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from acganirl.errors import UserError
from acganirl.forecast.scenes import SceneSet, concatenate, scenes_from_tracks
from acganirl.forecast.text_tracks import check_window, longest_run

DT = 0.5
GAP_TOLERANCE = 0.1
"""Seconds a gap between consecutive samples may differ from :data:`DT` (the lidar runs at 20 Hz, so a keyframe
one or two sweeps early or late is normal; a dropped keyframe is not)."""
KEYS = {
    "scene": ("token", "name", "first_sample_token", "last_sample_token", "log_token"),
    "sample": ("token", "timestamp", "scene_token", "next"),
    "sample_annotation": ("token", "sample_token", "instance_token", "translation", "rotation"),
    "instance": ("token", "category_token"),
    "category": ("token", "name"),
    "log": ("token", "location"),
}


def read_table(folder: Path, name: str) -> dict:
    """Table ``name`` of ``folder`` as token -> record, each record holding the keys in :data:`KEYS`."""
    file = Path(folder) / f"{name}.json"
    if not file.is_file():
        raise UserError(f"{file}: nuScenes table missing")
    try:
        with open(file, encoding="utf-8") as f:
            records = json.load(f)
    except json.JSONDecodeError as err:
        raise UserError(f"{file}: not valid JSON (line {err.lineno}, column {err.colno}: {err.msg})") from None
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{file}: cannot be read as UTF-8 text ({type(err).__name__})") from None
    if not isinstance(records, list):
        raise UserError(f"{file}: expected a JSON list of records, got a {type(records).__name__}")
    table = {}
    for i, record in enumerate(records):
        if not isinstance(record, dict):
            raise UserError(f"{file}: record {i} is not a JSON object")
        token = record.get("token")
        missing = [key for key in KEYS[name] if key not in record]
        if missing:
            what = f"record {token}" if isinstance(token, str) else f"record {i}"
            raise UserError(f"{file}: {what} lacks {', '.join(missing)}")
        if token in table:
            raise UserError(f"{file}: token {token} appears twice")
        table[token] = record
    return table


def load_nuscenes_tables(dataroot, version: str = "v1.0-mini", n_past: int = 4, n_future: int = 12, stride: int = 1,
                         max_others: int = 8, categories=("vehicle.",)) -> SceneSet:
    """The scenes of the nuScenes tables in ``dataroot/version`` (module docstring)."""
    window = check_window(n_past, n_future, stride, max_others)
    prefixes = _prefixes(categories)
    folder = Path(dataroot) / version
    if not folder.is_dir():
        raise UserError(f"nuScenes tables folder {folder} does not exist (expected DATAROOT/{version}/)")
    t = {name: read_table(folder, name) for name in KEYS}
    file = {name: folder / f"{name}.json" for name in KEYS}

    location = {}
    for token, scene in t["scene"].items():
        log = t["log"].get(scene["log_token"])
        if log is None:
            raise UserError(f"{file['scene']}: scene {token} points to unknown log {scene['log_token']}")
        location[token] = str(log["location"])
    names = tuple(sorted(set(location.values())))
    category = {}
    for token, instance in t["instance"].items():
        record = t["category"].get(instance["category_token"])
        if record is None:
            raise UserError(f"{file['instance']}: instance {token} points to unknown category "
                            f"{instance['category_token']}")
        category[token] = str(record["name"])

    for token, sample in t["sample"].items():
        if sample["scene_token"] not in t["scene"]:
            raise UserError(f"{file['sample']}: sample {token} points to unknown scene {sample['scene_token']}")
    where = {}  # sample token -> (episode, step)
    for episode, (token, scene) in enumerate(t["scene"].items()):
        for step, sample in enumerate(_scene_samples(token, scene, t["sample"], file["sample"])):
            where[sample] = (episode, step)
    for token, sample in t["sample"].items():
        if token not in where:
            name = t["scene"][sample["scene_token"]]["name"]
            raise UserError(f"{file['sample']}: sample {token} of scene {name} is not on the scene's chain of "
                            f"first_sample_token and next")

    positions = [{} for _ in t["scene"]]  # per episode: instance -> {step: (x, y)}
    yaws = [{} for _ in t["scene"]]  # per episode: instance -> {step: yaw in radians}
    for token, ann in t["sample_annotation"].items():
        if ann["sample_token"] not in where:
            raise UserError(f"{file['sample_annotation']}: annotation {token} points to unknown sample "
                            f"{ann['sample_token']}")
        if ann["instance_token"] not in t["instance"]:
            raise UserError(f"{file['sample_annotation']}: annotation {token} points to unknown instance "
                            f"{ann['instance_token']}")
        episode, step = where[ann["sample_token"]]
        track = positions[episode].setdefault(ann["instance_token"], {})
        if step in track:
            raise UserError(f"{file['sample_annotation']}: annotation {token}: instance {ann['instance_token']} "
                            f"is annotated twice in sample {ann['sample_token']}")
        track[step] = _xy(ann, token, file["sample_annotation"])
        yaws[episode].setdefault(ann["instance_token"], {})[step] = _yaw(ann, token, file["sample_annotation"])

    sets, longest = [], (0, None, None)
    for episode, (token, scene) in enumerate(t["scene"].items()):
        tracks = {instance: (np.array(sorted(track), np.int64), np.array([track[s] for s in sorted(track)]))
                  for instance, track in positions[episode].items()}
        targets = [instance for instance in tracks if category[instance].startswith(prefixes)]
        for instance in targets:
            longest = max(longest, (longest_run(tracks[instance][0]), instance, scene["name"]), key=lambda r: r[0])
        sets.append(scenes_from_tracks(tracks, DT, n_past, n_future, stride=stride, max_others=max_others,
                                       scenario=names.index(location[token]), episode=episode, scenario_names=names,
                                       source="nuscenes", targets=targets, headings=yaws[episode]))
    if not sets:
        raise UserError(f"{file['scene']}: no scenes")
    scenes = concatenate(sets)
    if not len(scenes):
        wanted = " or ".join(repr(p) for p in prefixes)
        if longest[1] is None:
            raise UserError(f"{folder}: no annotated instance's category starts with {wanted}")
        raise UserError(f"{folder}: no scene long enough: a scene needs a target at {window} consecutive samples "
                        f"(n_past + 1 + n_future), the longest target track was {longest[0]} samples "
                        f"(instance {longest[1]} in {longest[2]})")
    return scenes


def _prefixes(categories) -> tuple[str, ...]:
    prefixes = (categories,) if isinstance(categories, str) else tuple(categories)
    if not prefixes or not all(isinstance(p, str) and p for p in prefixes):
        raise UserError(f"categories must be category name prefixes such as 'vehicle.', got {categories!r}")
    return prefixes


def _scene_samples(token: str, scene: dict, samples: dict, file: Path) -> list[str]:
    """The scene's sample tokens in order, checked: on the scene, no loop, ending at last_sample_token, 2 Hz."""
    order, seen, sample = [], set(), scene["first_sample_token"]
    name = scene["name"]
    while sample != "":
        if sample not in samples:
            raise UserError(f"{file}: scene {name} ({token}) reaches unknown sample {sample}")
        if sample in seen:
            raise UserError(f"{file}: scene {name} ({token}): the chain of next loops back to sample {sample}")
        if samples[sample]["scene_token"] != token:
            raise UserError(f"{file}: sample {sample} on the chain of scene {name} ({token}) belongs to scene "
                            f"{samples[sample]['scene_token']}")
        seen.add(sample)
        order.append(sample)
        sample = samples[sample]["next"]
    if not order:
        raise UserError(f"{file}: scene {name} ({token}) has no samples (first_sample_token is empty)")
    if order[-1] != scene["last_sample_token"]:
        raise UserError(f"{file}: scene {name} ({token}): the chain of next ends at sample {order[-1]}, not at "
                        f"last_sample_token {scene['last_sample_token']}")
    stamps = []
    for sample in order:
        stamp = samples[sample]["timestamp"]
        if isinstance(stamp, bool) or not isinstance(stamp, (int, float)) or not math.isfinite(stamp):
            raise UserError(f"{file}: sample {sample}: timestamp must be a number of microseconds, got {stamp!r}")
        stamps.append(stamp)
    gaps = np.diff(np.asarray(stamps, np.float64)) / 1e6
    bad = np.flatnonzero(np.abs(gaps - DT) > GAP_TOLERANCE)
    if len(bad):
        i = int(bad[0])
        raise UserError(f"{file}: scene {name} ({token}): samples {i} and {i + 1} are {gaps[i]:.3f} s apart, not "
                        f"about {DT} s (2 Hz keyframes)")
    return order


def yaw_from_quaternion(quaternion) -> float:
    """Yaw (radians, counter-clockwise about z from the x axis) of a rotation quaternion [w, x, y, z].

    ``atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))``, after scaling the quaternion to unit length.
    """
    w, x, y, z = (float(v) for v in quaternion)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _yaw(annotation: dict, token: str, file: Path) -> float:
    value = annotation["rotation"]
    if (not isinstance(value, list) or len(value) != 4
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
            or not any(value)):
        raise UserError(f"{file}: annotation {token}: rotation must be a quaternion [w, x, y, z] of finite numbers, "
                        f"not all zero, got {json.dumps(value)[:60]}")
    return yaw_from_quaternion(value)


def _xy(annotation: dict, token: str, file: Path) -> tuple[float, float]:
    value = annotation["translation"]
    if (not isinstance(value, list) or len(value) < 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise UserError(f"{file}: annotation {token}: translation must be [x, y, z] finite metres, "
                        f"got {json.dumps(value)[:60]}")
    return float(value[0]), float(value[1])
