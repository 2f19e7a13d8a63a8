"""Per-cell inputs of the scene encoder: map layers, agents, the target's motion, cell positions.

For a grid (:class:`~acganirl.forecast.grid.GridSpec`) and N scenes, :func:`scene_inputs`
gives [N, G, G, C] float32 channels (:data:`CHANNELS` plus one per raster layer):

* raster layers (``drivable``, ``lane_centre`` for highway-env): the share of each
  cell's 3 x 3 sample points that fall on the layer, looked up in the scene's raster
  (a point outside the raster counts as off it); absent for agents-only sources;
* ``others_now`` / ``others_past``: neighbours in the cell now, and at any past step;
* ``target_past``: the target's past positions in the cell;
* ``constant_velocity``: the cells the constant-velocity extrapolation passes
  through over the future horizon (a motion prior the reward can follow or not);
* ``x``, ``y``: the cell centre, scaled by the extent's larger half-width;
* ``speed``, ``acceleration``, ``yaw_rate``: the target's motion from its last three
  positions, scaled by 20 m/s, 5 m/s^2 and 0.5 rad/s, the same in every cell.

:func:`motion_features` gives those three scalars per scene; the trajectory decoder
reads them too.
"""

from __future__ import annotations

import numpy as np

from acganirl.errors import UserError
from acganirl.forecast.grid import GridSpec
from acganirl.forecast.scenes import SceneSet

CHANNELS = ("others_now", "others_past", "target_past", "constant_velocity", "x", "y", "speed", "acceleration",
            "yaw_rate")
INPUT_GROUPS = {"raster": (), "neighbours": ("others_now", "others_past"), "history": ("target_past",),
                "constant_velocity": ("constant_velocity",), "position": ("x", "y"),
                "motion": ("speed", "acceleration", "yaw_rate")}
"""Groups of channels an ablation can zero (``ForecastConfig.drop_inputs``); ``raster`` is every raster layer."""
MOTION_SCALES = np.array([20.0, 5.0, 0.5])
SUBSAMPLES = 3


def motion_features(past, dt: float) -> np.ndarray:
    """[N, 3] speed, acceleration, yaw rate (unscaled) from the last three past positions [N, H + 1, 2]."""
    past = np.asarray(past, np.float64)
    v1 = (past[:, -1] - past[:, -2]) / dt
    v0 = (past[:, -2] - past[:, -3]) / dt if past.shape[1] >= 3 else v1
    s1, s0 = np.hypot(*v1.T), np.hypot(*v0.T)
    turn = np.arctan2(v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0], (v0 * v1).sum(-1))
    moving = (s1 > 0.5) & (s0 > 0.5)
    return np.stack([s1, (s1 - s0) / dt, np.where(moving, turn / dt, 0.0)], -1)


def constant_velocity(past, dt: float, n_future: int) -> np.ndarray:
    """[N, F, 2] the constant-velocity extrapolation of the last displacement."""
    velocity = (np.asarray(past)[:, -1] - np.asarray(past)[:, -2]) / dt
    return velocity[:, None, :] * dt * np.arange(1, n_future + 1)[None, :, None]


def _occupancy(grid: GridSpec, points) -> np.ndarray:
    """[N, P, 2] points (NaN = absent) -> [N, G, G] counts of points per cell (outside the grid: dropped)."""
    n = points.shape[0]
    flat = points.reshape(n, -1, 2)
    finite = np.isfinite(flat).all(-1)
    rows, cols, inside = grid.cell_rc(np.where(finite[..., None], flat, 0.0))
    keep = finite & inside
    out = np.zeros((n, grid.size * grid.size), np.float32)
    scene = np.broadcast_to(np.arange(n)[:, None], keep.shape)
    np.add.at(out, (scene[keep], (rows * grid.size + cols)[keep]), 1.0)
    return out.reshape(n, grid.size, grid.size)


def raster_cells(scenes: SceneSet, grid: GridSpec) -> np.ndarray:
    """[N, G, G, L] share of each cell's sample points on each raster layer (module docstring)."""
    if scenes.raster is None:
        return np.zeros((len(scenes), grid.size, grid.size, 0), np.float32)
    dx, dy = grid.cell_size
    offsets = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES - 0.5
    centres = grid.centres()
    points = (centres[:, :, None, None, :] + np.stack(np.meshgrid(offsets * dx, offsets * dy, indexing="ij"), -1)
              [None, None]).reshape(grid.size, grid.size, -1, 2)
    x_min, x_max, y_min, y_max = scenes.raster_extent
    size = scenes.raster.shape[-1]
    i = np.floor((points[..., 0] - x_min) / (x_max - x_min) * size).astype(np.int64)
    j = np.floor((points[..., 1] - y_min) / (y_max - y_min) * size).astype(np.int64)
    inside = (i >= 0) & (i < size) & (j >= 0) & (j < size)
    values = scenes.raster[:, :, np.clip(i, 0, size - 1), np.clip(j, 0, size - 1)].astype(np.float32)  # [N, L, G, G, P]
    return (values * inside).mean(-1).transpose(0, 2, 3, 1)


def check_input_groups(drop) -> tuple[str, ...]:
    """``drop`` unless it names a group :data:`INPUT_GROUPS` lacks (a :class:`UserError` naming it)."""
    unknown = [g for g in drop if g not in INPUT_GROUPS]
    if unknown:
        raise UserError(f"unknown input group(s) {', '.join(map(repr, unknown))}: use {', '.join(INPUT_GROUPS)}")
    return tuple(drop)


def scene_inputs(scenes: SceneSet, grid: GridSpec, drop: tuple[str, ...] = ()) -> np.ndarray:
    """[N, G, G, C] float32 encoder inputs (module docstring); the channels of the :data:`INPUT_GROUPS` named in
    ``drop`` are zero (an ablation: the encoder keeps its shape, the inputs carry nothing)."""
    check_input_groups(drop)
    n, g = len(scenes), grid.size
    others = scenes.others
    motion = motion_features(scenes.past, scenes.dt) / MOTION_SCALES
    cv = constant_velocity(scenes.past, scenes.dt, scenes.n_future)
    half = max(abs(v) for v in grid.extent)
    centres = np.broadcast_to(grid.centres() / half, (n, g, g, 2))
    layers = [
        _occupancy(grid, others[:, :, -1:]),
        np.minimum(_occupancy(grid, others[:, :, :-1]), 1.0),
        _occupancy(grid, scenes.past[:, :-1]),
        np.minimum(_occupancy(grid, cv), 1.0),
    ]
    stacked = np.stack(layers, -1)
    broadcast = np.broadcast_to(motion[:, None, None, :], (n, g, g, 3))
    inputs = np.concatenate([raster_cells(scenes, grid), stacked, centres, broadcast], -1).astype(np.float32)
    names = channel_names(scenes)
    for group in drop:
        for i, name in enumerate(names):
            if name in INPUT_GROUPS[group] or (group == "raster" and name in scenes.raster_channels):
                inputs[..., i] = 0.0
    return inputs


def channel_names(scenes: SceneSet) -> tuple[str, ...]:
    """Names of :func:`scene_inputs`' channels, in order."""
    return tuple(scenes.raster_channels) + CHANNELS
