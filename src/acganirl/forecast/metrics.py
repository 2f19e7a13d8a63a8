"""Forecasting metrics, the physics baselines, and the lane-change / turn subset.

For predictions [N, K, F, 2] against the true futures [N, F, 2] (metres):

* ``minADE_K``: per scene, the smallest over the K trajectories of the mean pointwise
  distance; averaged over scenes;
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

Manoeuvres (:func:`manoeuvres`), from the true future in the target frame: a **turn**
when the direction of the last future step differs from the current heading by more
than 30 degrees; otherwise a **lane change** when the final lateral offset exceeds 2 m
(half a lane); otherwise **straight**.
"""

from __future__ import annotations

import numpy as np

MISS_THRESHOLD = 2.0
TURN_DEGREES = 30.0
LANE_CHANGE_METRES = 2.0
MANOEUVRES = ("straight", "lane_change", "turn")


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


def manoeuvres(future, past) -> np.ndarray:
    """[N] index into :data:`MANOEUVRES` of each scene's true future (module docstring)."""
    future, past = np.asarray(future, np.float64), np.asarray(past, np.float64)
    last = future[:, -1] - future[:, -2] if future.shape[1] >= 2 else future[:, -1]
    now = past[:, -1] - past[:, -2]
    angle = np.degrees(np.abs(np.arctan2(now[:, 0] * last[:, 1] - now[:, 1] * last[:, 0], (now * last).sum(-1))))
    moving = (np.hypot(*last.T) > 0.1) & (np.hypot(*now.T) > 0.1)
    turn = moving & (angle > TURN_DEGREES)
    lane_change = ~turn & (np.abs(future[:, -1, 1]) > LANE_CHANGE_METRES)
    return np.where(turn, 2, np.where(lane_change, 1, 0)).astype(np.int32)
