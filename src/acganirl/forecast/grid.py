"""The planning grid around the target, and the expert's grid path through it.

A :class:`GridSpec` covers ``extent`` = (x_min, x_max, y_min, y_max) of the target
frame (x ahead, y to the left; metres) with ``size`` x ``size`` cells: row i spans x
in [x_min + i dx, x_min + (i + 1) dx), column j spans y in [y_min + j dy, ...), so
cells may be rectangles (dx = (x_max - x_min) / size, dy likewise). Cells are numbered
row-major, ``s = i * size + j``.

**Expert grid path.** The target's trajectory (its current position, then the F
future positions) becomes a 4-connected cell path: consecutive positions' cells are
joined by unit moves, each step taken along the axis (row or column) with the larger
share of the remaining displacement (in cells), so the path follows the segment
between them. The path ends at the cell of the last position inside the grid: a
trajectory that leaves the grid is cut where it leaves (:func:`futures_inside`
reports how often that happens, and the extents are chosen to keep it rare).
Immediate repeats (two positions in one cell) add no move.

Moves (:data:`MOVES`): 0 = ahead (row + 1), 1 = back (row - 1), 2 = left (column + 1),
3 = right (column - 1); action 4 (:data:`END`) ends the plan in its cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acganirl.errors import UserError

MOVES = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])
"""(row, column) step of each move: ahead, back, left, right."""
MOVE_NAMES = ("ahead", "back", "left", "right")
END = 4
N_ACTIONS = 5


@dataclass(frozen=True)
class GridSpec:
    """A ``size`` x ``size`` grid over ``extent`` of the target frame (module docstring)."""

    extent: tuple[float, float, float, float]
    size: int = 25

    def __post_init__(self):
        x_min, x_max, y_min, y_max = self.extent
        if not (x_max > x_min and y_max > y_min and self.size >= 2):
            raise UserError(f"a grid needs x_max > x_min, y_max > y_min and size >= 2, got {self.extent}, {self.size}")
        if not (x_min < 0 < x_max and y_min < 0 < y_max):
            raise UserError(f"the grid extent {self.extent} must contain the target's position (0, 0)")

    @property
    def n_cells(self) -> int:
        return self.size * self.size

    @property
    def cell_size(self) -> tuple[float, float]:
        x_min, x_max, y_min, y_max = self.extent
        return (x_max - x_min) / self.size, (y_max - y_min) / self.size

    def cell_rc(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, column, inside) of target-frame points [..., 2]; row/column are clipped where outside."""
        points = np.asarray(points, np.float64)
        dx, dy = self.cell_size
        rows = np.floor((points[..., 0] - self.extent[0]) / dx).astype(np.int64)
        cols = np.floor((points[..., 1] - self.extent[2]) / dy).astype(np.int64)
        inside = (rows >= 0) & (rows < self.size) & (cols >= 0) & (cols < self.size)
        return np.clip(rows, 0, self.size - 1), np.clip(cols, 0, self.size - 1), inside

    def centres(self) -> np.ndarray:
        """[size, size, 2] target-frame centres of the cells."""
        dx, dy = self.cell_size
        xs = self.extent[0] + (np.arange(self.size) + 0.5) * dx
        ys = self.extent[2] + (np.arange(self.size) + 0.5) * dy
        return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)

    def cell_centres(self, cells) -> np.ndarray:
        """[..., 2] centres of cell indices [...]."""
        return self.centres().reshape(-1, 2)[np.asarray(cells)]

    @property
    def start_cell(self) -> int:
        """The cell of the target's current position (0, 0)."""
        r, c, _ = self.cell_rc(np.zeros(2))
        return int(r * self.size + c)


def _join(a: tuple[int, int], b: tuple[int, int]) -> list[tuple[int, int]]:
    """Unit moves from cell a to cell b along the segment between them (a excluded, b included)."""
    (r, c), (r1, c1) = a, b
    total_r, total_c = r1 - r, c1 - c
    path = []
    while (r, c) != (r1, c1):
        left_r, left_c = r1 - r, c1 - c
        share_r = abs(left_r) / max(abs(total_r), 1)
        share_c = abs(left_c) / max(abs(total_c), 1)
        if left_r != 0 and (share_r >= share_c or left_c == 0):
            r += int(np.sign(left_r))
        else:
            c += int(np.sign(left_c))
        path.append((r, c))
    return path


def expert_path(grid: GridSpec, future) -> np.ndarray:
    """The 4-connected cell path [n + 1] (cell indices, start cell first) of a future [F, 2] (module docstring)."""
    rows, cols, inside = grid.cell_rc(np.concatenate([np.zeros((1, 2)), np.asarray(future, np.float64)]))
    cells = [(int(rows[0]), int(cols[0]))]
    for r, c, ok in zip(rows[1:], cols[1:], inside[1:]):
        if not ok:
            break
        cells.extend(_join(cells[-1], (int(r), int(c))))
    return np.asarray([r * grid.size + c for r, c in cells], np.int32)


def path_actions(grid: GridSpec, path) -> np.ndarray:
    """The moves [n] between consecutive cells of a path (each a unit step; :data:`MOVES`)."""
    path = np.asarray(path, np.int64)
    steps = np.stack(np.divmod(path[1:], grid.size), -1) - np.stack(np.divmod(path[:-1], grid.size), -1)
    match = (steps[:, None, :] == MOVES[None]).all(-1)
    if len(path) > 1 and not match.any(-1).all():
        raise UserError("a grid path must move one cell at a time (ahead, back, left or right)")
    return match.argmax(-1).astype(np.int32)


def padded_plans(paths, moves, horizon: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plans (cell paths of n + 1 cells and their n moves, n <= horizon) as fixed-size arrays for the planner:
    cells [N, horizon + 1] (the path, then its end cell repeated), actions [N, horizon + 1] (the moves, then
    :data:`END` at the path's end, then -1 padding) and lengths [N] (moves made)."""
    n = len(paths)
    cells = np.zeros((n, horizon + 1), np.int32)
    actions = np.full((n, horizon + 1), -1, np.int32)
    lengths = np.zeros(n, np.int32)
    for k, (path, taken) in enumerate(zip(paths, moves)):
        m = len(taken)
        cells[k, : m + 1] = path
        cells[k, m + 1:] = path[-1]
        actions[k, :m] = taken
        actions[k, m] = END
        lengths[k] = m
    return cells, actions, lengths


def padded_expert_paths(grid: GridSpec, futures, horizon: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Expert paths of futures [N, F, 2] as :func:`padded_plans`; a path longer than ``horizon`` moves is cut
    to its first ``horizon`` moves and ends there."""
    paths = [expert_path(grid, future)[: horizon + 1] for future in futures]
    return padded_plans(paths, [path_actions(grid, path) for path in paths], horizon)


def futures_inside(grid: GridSpec, futures) -> float:
    """Share of futures [N, F, 2] whose last position lies inside the grid."""
    return float(np.mean(grid.cell_rc(np.asarray(futures)[:, -1])[2])) if len(futures) else float("nan")
