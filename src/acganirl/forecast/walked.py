"""The walked map: where the agents of a recording have been before a scene's current step.

Text recordings (ETH/UCY and the synthetic crowds) come without a map, so nothing in a
scene's inputs says where walls, doors or paths are. What a recording does show is where
people walk. For a scene whose current step is t, the walked map marks every world cell of
:data:`WORLD_CELL` metres that any agent of the same recording (the target included) was
seen in at a step before t; it is sampled into the target's frame as one raster layer,
``walked``, over :data:`WALKED_EXTENT` at :data:`WALKED_CELLS` x :data:`WALKED_CELLS`.

It is causal: nothing at or after the scene's current step enters it, so a scene's future
never leaks into its inputs. Early in a recording the map is nearly empty; it fills as
people pass. Scenes are visited in order of their current step while the world map fills
in one pass over the recording's observations.
"""

from __future__ import annotations

import numpy as np

from acganirl.forecast.scenes import rotation

WORLD_CELL = 0.5
"""Metres per world cell of the accumulated map (walkers at 1.3 m/s move about 0.5 m per 0.4 s step)."""
WALKED_EXTENT = (-8.0, 12.0, -10.0, 10.0)
"""The walked layer's extent in the target frame (x_min, x_max, y_min, y_max), metres; it covers the text
source's default grid with room for larger ones."""
WALKED_CELLS = 40
"""Raster cells per side: 0.5 m at :data:`WALKED_EXTENT`."""
CHANNEL = "walked"


def _cell_centres(extent, cells: int) -> np.ndarray:
    """[R, R, 2] the target-frame centres of the raster's cells (row: x, column: y; module scenes' layout)."""
    x_min, x_max, y_min, y_max = extent
    xs = x_min + (np.arange(cells) + 0.5) * (x_max - x_min) / cells
    ys = y_min + (np.arange(cells) + 0.5) * (y_max - y_min) / cells
    return np.stack(np.meshgrid(xs, ys, indexing="ij"), -1)


def walked_rasters(tracks: dict, steps, origins, headings, extent=WALKED_EXTENT, cells: int = WALKED_CELLS,
                   world_cell: float = WORLD_CELL) -> np.ndarray:
    """[N, 1, R, R] uint8: for scene i (current step ``steps[i]``, frame ``origins[i]``, ``headings[i]``),
    1 where the target-frame cell's centre lies in a world cell some agent of ``tracks`` occupied at a step
    before ``steps[i]`` (module docstring). ``tracks`` maps an agent to (steps [T], positions [T, 2])."""
    steps = np.asarray(steps, np.int64)
    n = len(steps)
    out = np.zeros((n, 1, cells, cells), np.uint8)
    if n == 0 or not tracks:
        return out
    obs_steps = np.concatenate([np.asarray(s, np.int64) for s, _ in tracks.values()])
    obs_xy = np.concatenate([np.asarray(xy, np.float64).reshape(-1, 2) for _, xy in tracks.values()])
    order = np.argsort(obs_steps, kind="stable")
    obs_steps, obs_xy = obs_steps[order], obs_xy[order]
    centres = _cell_centres(extent, cells).reshape(-1, 2)
    world = np.asarray(origins, np.float64)[:, None, :] + centres[None] @ np.swapaxes(
        rotation(np.asarray(headings, np.float64)), -1, -2)  # [N, R*R, 2]: R(heading) q + origin
    low = np.minimum(obs_xy.min(0), world.reshape(-1, 2).min(0)) - world_cell
    shape = tuple(np.ceil((np.maximum(obs_xy.max(0), world.reshape(-1, 2).max(0)) + world_cell - low)
                          / world_cell).astype(np.int64))
    visited = np.zeros(shape, bool)
    obs_cells = np.floor((obs_xy - low) / world_cell).astype(np.int64)
    scene_cells = np.floor((world - low) / world_cell).astype(np.int64)
    added = 0
    for i in np.argsort(steps, kind="stable"):
        upto = np.searchsorted(obs_steps, steps[i], side="left")  # observations strictly before the current step
        if upto > added:
            visited[obs_cells[added:upto, 0], obs_cells[added:upto, 1]] = True
            added = upto
        out[i, 0] = visited[scene_cells[i, :, 0], scene_cells[i, :, 1]].reshape(cells, cells)
    return out
