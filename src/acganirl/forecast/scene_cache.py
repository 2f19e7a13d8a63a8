"""A cache of the scenes cut from trajectory text files: one entry per input file and cut settings.

**Key** (:func:`cut_key`): the SHA-256 of :data:`CUT_VERSION`, the cut settings (frame_step,
dt, n_past, n_future, stride, max_others, and walked when set; JSON with sorted keys) and the file's bytes. Editing a
file or changing a setting (a protocol sets some of them) cuts it again; renaming or moving it
does not. The grid is not part of the key: it does not change the cut.

**Entry**: ``KEY.npz`` in the cache folder (``--data.cache-dir``, default
:func:`default_cache_dir`) holding the scene arrays, the raster if any, and a JSON ``meta`` (dt, source, raster layout), written
atomically. Scenario and episode indices depend on the file's place in a list, so the entry
holds zeros and the caller sets them. An entry that cannot be read is cut again and replaced.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from acganirl.demos import atomic_write_bytes
from acganirl.errors import UserError
from acganirl.forecast.scenes import ARRAY_FIELDS, SceneSet

CUT_VERSION = 1
"""Part of every key: raise it when reading or cutting changes what a file gives."""


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/acganirl/forecast``, else ``~/.cache/acganirl/forecast``."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "acganirl" / "forecast"


def cut_key(content: bytes, settings: dict) -> str:
    """The hex SHA-256 naming the entry of a file with bytes ``content`` cut with ``settings`` (module docstring)."""
    digest = hashlib.sha256(f"acganirl-text-scenes-v{CUT_VERSION}\n".encode())
    digest.update(json.dumps(settings, sort_keys=True).encode() + b"\n")
    digest.update(content)
    return digest.hexdigest()


def save_entry(path: Path, scenes: SceneSet) -> None:
    """Write one scene set (its raster too, without extra fields) to ``path``, atomically."""
    buffer = io.BytesIO()
    meta = json.dumps({"dt": scenes.dt, "source": scenes.source, "raster_channels": list(scenes.raster_channels),
                       "raster_extent": None if scenes.raster_extent is None else list(scenes.raster_extent)}).encode()
    arrays = {f: getattr(scenes, f) for f in ARRAY_FIELDS}
    if scenes.raster is not None:
        arrays["raster"] = scenes.raster
    np.savez_compressed(buffer, meta=np.frombuffer(meta, np.uint8), **arrays)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buffer.getvalue())


def load_entry(path: Path) -> SceneSet | None:
    """The scene set in ``path``, or None when it is missing or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(data["meta"].tobytes().decode())
            arrays = {f: data[f] for f in ARRAY_FIELDS}
            raster = data["raster"] if "raster" in data.files else None
        extent = meta.get("raster_extent")
        return SceneSet(**arrays, dt=float(meta["dt"]), scenario_names=("cached",), source=meta["source"], raster=raster,
                        raster_channels=tuple(meta.get("raster_channels", ())),
                        raster_extent=None if extent is None else tuple(extent)).validate()
    except (OSError, KeyError, ValueError, UserError, zipfile.BadZipFile, EOFError):
        return None


def cached_cut(cache_dir: Path, content: bytes, settings: dict, cut) -> tuple[SceneSet, bool]:
    """(the scenes of ``cut()`` for this content and settings, whether they came from the cache)."""
    path = Path(cache_dir) / f"{cut_key(content, settings)}.npz"
    scenes = load_entry(path) if path.is_file() else None
    if scenes is not None:
        return scenes, True
    scenes = cut()
    try:
        save_entry(path, scenes)
    except OSError as err:
        raise UserError(f"cannot write the scene cache {cache_dir} ({type(err).__name__}): pass --data.cache-dir "
                        f"DIR or --data.no-cache") from None
    return scenes, False
