"""Forecasting metrics, the physics baselines, and the manoeuvre subsets (lane change / turn; turning / stopping).

For predictions [N, K, F, 2] against the true futures [N, F, 2] (metres):

* ``minADE_K`` (best-of-K ADE): per scene, the smallest over the K trajectories of the
  mean pointwise distance; averaged over scenes;
* ``minFDE_K``: the same for the distance at the last step;
* ``miss_rate_K`` (at 2 m): the share of scenes in which every one of the K
  trajectories strays more than 2 m from the truth at some step (nuScenes' definition:
  the largest pointwise distance);
* ``offroad_rate_K``: the share of predicted trajectories with a point off the drivable
  layer of the scene's raster (points outside the raster are not judged); rasters only.

Baselines, from the last three past positions (:func:`~.features.motion_features`):
constant velocity (the last displacement, repeated) and constant turn rate and velocity
(CTRV: the last speed and the last change of direction per step, held). One trajectory
each, so their min-over-K metrics equal their K = 1 metrics.

Manoeuvres, from the true future in the target frame, named for the source's agents
(:func:`label_manoeuvres`). Vehicles (:func:`manoeuvres`; highway-env, nuScenes): a
**turn** when the direction of the last future step differs from the current heading (the
last past step) by more than 30 degrees; otherwise a **lane change** when the final lateral
offset exceeds 2 m (half a lane); otherwise **straight**. Pedestrians
(:func:`walking_manoeuvres`; text files): **turning** when the direction changes by more
than 30 degrees between the last past step and the last future step, both at walking
speed (at least 0.25 m/s); otherwise **stopping** when the last future step's speed is
below half the current (walking) speed; otherwise **straight** (standing still included).
"""

from __future__ import annotations

import numpy as np

MISS_THRESHOLD = 2.0
TURN_DEGREES = 30.0
LANE_CHANGE_METRES = 2.0
MANOEUVRES = ("straight", "lane_change", "turn")
WALKING_MANOEUVRES = ("straight", "turning", "stopping")
WALKING_SPEED = 0.25
"""m/s: a pedestrian slower than this stands; its direction of travel is noise."""
STOPPING_FRACTION = 0.5
PEDESTRIAN_SOURCES = ("text",)


def displacement_errors(predictions, future) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per scene and trajectory [N, K]: average, final and largest pointwise distance."""
    distance = np.linalg.norm(np.asarray(predictions) - np.asarray(future)[:, None], axis=-1)  # [N, K, F]
    return distance.mean(-1), distance[..., -1], distance.max(-1)


def forecast_metrics(predictions, future, k: int) -> dict[str, float]:
    """minADE_k, minFDE_k and miss_rate_k of the first k trajectories of predictions [N, >= k, F, 2]."""
    ade, fde, worst = displacement_errors(np.asarray(predictions)[:, :k], future)
    return {f"minADE_{k}": float(ade.min(1).mean()), f"minFDE_{k}": float(fde.min(1).mean()),
            f"miss_rate_{k}": float((worst.min(1) > MISS_THRESHOLD).mean())}


def offroad_rate(predictions, raster, extent, layer: int = 0) -> float:
    """Share of trajectories [N, K, F, 2] with a point on a cell of ``raster`` [N, C, R, R] layer ``layer`` = 0."""
    predictions = np.asarray(predictions)
    x_min, x_max, y_min, y_max = extent
    size = raster.shape[-1]
    i = np.floor((predictions[..., 0] - x_min) / (x_max - x_min) * size).astype(np.int64)
    j = np.floor((predictions[..., 1] - y_min) / (y_max - y_min) * size).astype(np.int64)
    inside = (i >= 0) & (i < size) & (j >= 0) & (j < size)
    scene = np.broadcast_to(np.arange(len(predictions))[:, None, None], i.shape)
    on = raster[scene, layer, np.clip(i, 0, size - 1), np.clip(j, 0, size - 1)] > 0
    return float((inside & ~on).any(-1).mean())


def constant_velocity_forecast(past, dt: float, n_future: int) -> np.ndarray:
    """[N, 1, F, 2] the last displacement, repeated."""
    past = np.asarray(past, np.float64)
    step = past[:, -1] - past[:, -2]
    return (step[:, None, :] * np.arange(1, n_future + 1)[None, :, None])[:, None]


def ctrv_forecast(past, dt: float, n_future: int) -> np.ndarray:
    """[N, 1, F, 2] constant turn rate and velocity: the last step's length and its turn from the step before, held."""
    past = np.asarray(past, np.float64)
    step1 = past[:, -1] - past[:, -2]
    step0 = past[:, -2] - past[:, -3] if past.shape[1] >= 3 else step1
    length = np.hypot(*step1.T)
    heading = np.arctan2(step1[:, 1], step1[:, 0])
    turn = np.arctan2(step0[:, 0] * step1[:, 1] - step0[:, 1] * step1[:, 0], (step0 * step1).sum(-1))
    turn = np.where((length > 0.05) & (np.hypot(*step0.T) > 0.05), turn, 0.0)
    angles = heading[:, None] + turn[:, None] * np.arange(1, n_future + 1)[None]
    steps = length[:, None, None] * np.stack([np.cos(angles), np.sin(angles)], -1)
    return np.cumsum(steps, axis=1)[:, None]


def _first_and_last_steps(future, past) -> tuple[np.ndarray, np.ndarray]:
    """The current step (last past displacement) and the last future step, [N, 2] each."""
    future, past = np.asarray(future, np.float64), np.asarray(past, np.float64)
    last = future[:, -1] - future[:, -2] if future.shape[1] >= 2 else future[:, -1]
    return past[:, -1] - past[:, -2], last


def _turn_degrees(now, last) -> np.ndarray:
    """[N] the absolute angle between two displacements [N, 2], degrees."""
    return np.degrees(np.abs(np.arctan2(now[:, 0] * last[:, 1] - now[:, 1] * last[:, 0], (now * last).sum(-1))))


def manoeuvres(future, past) -> np.ndarray:
    """[N] index into :data:`MANOEUVRES` of each scene's true future (module docstring: vehicles)."""
    now, last = _first_and_last_steps(future, past)
    moving = (np.hypot(*last.T) > 0.1) & (np.hypot(*now.T) > 0.1)
    turn = moving & (_turn_degrees(now, last) > TURN_DEGREES)
    lane_change = ~turn & (np.abs(np.asarray(future)[:, -1, 1]) > LANE_CHANGE_METRES)
    return np.where(turn, 2, np.where(lane_change, 1, 0)).astype(np.int32)


def walking_manoeuvres(future, past, dt: float) -> np.ndarray:
    """[N] index into :data:`WALKING_MANOEUVRES` of each scene's true future, steps ``dt`` s apart (module
    docstring: pedestrians)."""
    now, last = _first_and_last_steps(future, past)
    speed_now, speed_last = np.hypot(*now.T) / dt, np.hypot(*last.T) / dt
    walking_now = speed_now >= WALKING_SPEED
    turning = walking_now & (speed_last >= WALKING_SPEED) & (_turn_degrees(now, last) > TURN_DEGREES)
    stopping = ~turning & walking_now & (speed_last < STOPPING_FRACTION * speed_now)
    return np.where(turning, 1, np.where(stopping, 2, 0)).astype(np.int32)


def label_manoeuvres(scenes) -> tuple[tuple[str, ...], np.ndarray]:
    """(the manoeuvre names that fit the scenes' agents, [N] each scene's index into them): pedestrians for the
    sources in :data:`PEDESTRIAN_SOURCES`, vehicles otherwise."""
    if scenes.source in PEDESTRIAN_SOURCES:
        return WALKING_MANOEUVRES, walking_manoeuvres(scenes.future, scenes.past, scenes.dt)
    return MANOEUVRES, manoeuvres(scenes.future, scenes.past)


def subset_name(names: tuple[str, ...]) -> str:
    """The name of the subset of every manoeuvre but the first (straight): ``lane change / turn``."""
    return " / ".join(name.replace("_", " ") for name in names[1:])
