"""Per-cell input features of the deep reward model; they never contain the true reward map.

Built only from a generated map's objects (:class:`~acganirl.grid.reward_maps.RewardMap`:
the goal centre and the scattered cells' positions), never from ``cells``. For a
cell at (row, col) on an N x N grid, the channels are, in order:

=====================  ===================================================================
``row``                row / (N - 1), in [0, 1]
``col``                col / (N - 1), in [0, 1]
``goal_proximity``     exp(-d), d the Euclidean distance in cells from the cell to the goal
                       centre: 1 at the centre, e^-1 one cell away
``object_proximity``   exp(-d), d the Euclidean distance in cells to the nearest scattered
                       cell: 1 on an object, e^-1 beside one (a distance transform)
=====================  ===================================================================

The goal's radius is not a feature: the network has to find where the reward
stops. exp(-d) rather than d itself: the reward changes near the objects, and
there the proximity changes most. A loaded
map has no objects, so it has no features (use the tabular model).
"""

from __future__ import annotations

import numpy as np

from acganirl.errors import UserError
from acganirl.grid.reward_maps import RewardMap

FEATURE_NAMES = ("row", "col", "goal_proximity", "object_proximity")


def cell_features(reward_map: RewardMap) -> np.ndarray:
    """[N, N, 4] float32 features of every cell, channels as in :data:`FEATURE_NAMES`."""
    if reward_map.goal_centre is None:
        raise UserError("a loaded reward map has no goal or objects to build features from: "
                        "use the tabular reward model")
    n = reward_map.size
    rows, cols = np.mgrid[0:n, 0:n].astype(np.float64)
    goal_distance = np.hypot(rows - reward_map.goal_centre[0], cols - reward_map.goal_centre[1])
    if len(reward_map.objects):
        object_rows = reward_map.objects[:, 0][:, None, None]
        object_cols = reward_map.objects[:, 1][:, None, None]
        object_distance = np.hypot(rows - object_rows, cols - object_cols).min(axis=0)
        object_proximity = np.exp(-object_distance)
    else:
        object_proximity = np.zeros((n, n))
    scale = n - 1
    return np.stack([rows / scale, cols / scale, np.exp(-goal_distance), object_proximity], axis=-1).astype(np.float32)
