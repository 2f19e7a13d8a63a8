"""True reward maps of the grid world: every cell pays 0 or 1 (paper Sec. IV.B, Fig. 4 left).

A map is either generated from a seed, from "objects" that the learned reward's
features (:mod:`acganirl.grid.features`) are built from, or loaded from a file:

* generated: a goal disc of radius ``goal_radius`` whose centre lies near a corner
  chosen by the seed (cells within ``goal_radius`` of the centre pay 1), plus
  ``n_objects`` scattered single cells outside the disc that pay 1;
* loaded: a CSV of 0/1 values (comma-separated, one grid row per line) or a PNG
  whose pixels are black (0 -> reward 0) and white (255 -> reward 1), or exactly
  0 and 1. A loaded map has no objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from acganirl.errors import UserError


@dataclass(frozen=True)
class RewardMapConfig:
    """How a reward map is generated."""

    size: int = 30
    """Side length N of the grid (the paper's 30)."""
    seed: int = 0
    """Chooses the goal's corner and jitter and the scattered cells."""
    goal_radius: float | None = None
    """Radius of the rewarding goal disc, in cells; None: max(1, N // 10)."""
    n_objects: int | None = None
    """Scattered single rewarding cells outside the disc; None: max(1, N * N // 50)."""


@dataclass(frozen=True, eq=False)
class RewardMap:
    """A 0/1 reward per cell and the objects it was generated from (none for a loaded map)."""

    cells: np.ndarray
    """[N, N] float32 of 0 and 1, row 0 at the top (see :mod:`acganirl.grid.mdp`)."""
    goal_centre: tuple[float, float] | None = None
    """(row, col) of the goal disc's centre; None for a loaded map."""
    goal_radius: float | None = None
    """Radius of the goal disc in cells; None for a loaded map."""
    objects: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    """[K, 2] (row, col) of the scattered rewarding cells; empty for a loaded map."""

    @property
    def size(self) -> int:
        return self.cells.shape[0]

    @property
    def flat(self) -> np.ndarray:
        """[S] cell rewards in state order (row-major)."""
        return self.cells.reshape(-1)


def generate_reward_map(config: RewardMapConfig = RewardMapConfig()) -> RewardMap:
    """A goal disc near a seeded corner plus scattered rewarding cells (see the module docstring)."""
    n = config.size
    if n < 2:
        raise UserError(f"grid size must be at least 2, got {n}")
    rng = np.random.default_rng(config.seed)
    radius = float(config.goal_radius if config.goal_radius is not None else max(1, n // 10))
    inset = radius + rng.integers(0, max(1, n // 10) + 1, size=2)
    corner = rng.integers(0, 2, size=2)  # 0: top / left edge, 1: bottom / right edge
    centre = np.where(corner == 0, inset, n - 1 - inset).clip(0, n - 1).astype(float)
    rows, cols = np.mgrid[0:n, 0:n]
    in_goal = (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2 <= radius**2
    free = np.flatnonzero(~in_goal.reshape(-1))
    n_objects = config.n_objects if config.n_objects is not None else max(1, n * n // 50)
    if n_objects > free.size:
        raise UserError(f"{n_objects} scattered cells do not fit outside the goal on a {n} x {n} grid")
    picked = np.sort(rng.choice(free, size=n_objects, replace=False))
    objects = np.stack(np.divmod(picked, n), axis=1)
    cells = in_goal.astype(np.float32)
    cells[objects[:, 0], objects[:, 1]] = 1.0
    return RewardMap(cells=cells, goal_centre=(centre[0], centre[1]), goal_radius=radius, objects=objects)


def load_reward_map(path) -> RewardMap:
    """A square 0/1 map from a ``.csv`` or ``.png`` file (see the module docstring); UserError on a bad file."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"reward map file not found: {path}")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        cells = _read_csv(path)
    elif suffix == ".png":
        cells = _read_png(path)
    else:
        raise UserError(f"reward map {path}: unknown format {suffix!r}, use .csv or .png")
    if cells.ndim != 2 or cells.shape[0] != cells.shape[1] or cells.shape[0] < 2:
        raise UserError(f"reward map {path}: expected a square grid of at least 2 x 2 cells, got shape {cells.shape}")
    return RewardMap(cells=cells.astype(np.float32))


def save_reward_map(path, reward_map: RewardMap) -> None:
    """Write ``reward_map.cells`` as a 0/1 ``.csv`` or a black-and-white ``.png``, as :func:`load_reward_map` reads."""
    path = Path(path)
    cells = reward_map.cells.astype(np.uint8)
    if path.suffix.lower() == ".png":
        from PIL import Image

        Image.fromarray(cells * 255).save(path)
    else:
        np.savetxt(path, cells, fmt="%d", delimiter=",")


def _read_csv(path: Path) -> np.ndarray:
    try:
        cells = np.loadtxt(path, delimiter=",", ndmin=2)
    except ValueError as e:
        raise UserError(f"reward map {path}: not a CSV of numbers ({str(e).splitlines()[0]})") from None
    if not np.isin(cells, (0.0, 1.0)).all():
        raise UserError(f"reward map {path}: cells must be 0 or 1, found {_bad_values(cells, (0.0, 1.0))}")
    return cells


def _read_png(path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            pixels = np.asarray(image.convert("L"), dtype=np.float64)
    except (UnidentifiedImageError, OSError) as e:
        raise UserError(f"reward map {path}: not a readable PNG ({e})") from None
    if np.isin(pixels, (0.0, 255.0)).all():
        return pixels / 255.0
    if np.isin(pixels, (0.0, 1.0)).all():
        return pixels
    raise UserError(f"reward map {path}: pixels must be black and white (0 and 255, or 0 and 1), "
                    f"found {_bad_values(pixels, (0.0, 1.0, 255.0))}")


def _bad_values(values: np.ndarray, allowed) -> str:
    bad = np.unique(values[~np.isin(values, allowed)])
    return ", ".join(f"{v:g}" for v in bad[:5]) + (" ..." if bad.size > 5 else "")
