"""The data shipped inside the package: demonstrations, their manifest, expert parameters, the forecast scenes.

The files live in the package's ``data/`` folder (package data, so a wheel or
``pip install .`` carries them), laid out as::

    data/demos/manifest.json      one entry per set: files, sha256, split, returns, provenance
    data/demos/NAME.npz           the set's 40 demonstration episodes
    data/experts/NAME.msgpack     the expert's actor parameters
    data/forecast/highway-env.npz the embedded scene file of the forecasting experiment

Every function that reads or writes a data folder takes it as an argument
(``--data-dir`` on the command line); the default is the package's own folder,
which in an editable install is the checkout's ``src/acganirl/data``, where
``acganirl expert`` writes the sets that are shipped.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import hashlib
import json
import os
from importlib.resources import as_file, files
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from acganirl.demos import Demonstrations, atomic_write_bytes, load_demos
from acganirl.errors import UserError
from acganirl.rundir import write_json

if TYPE_CHECKING:
    from acganirl.rl.policy import HostActor

_extracted = contextlib.ExitStack()
atexit.register(_extracted.close)


def _package_data_dir() -> Path:
    """A filesystem path to the package's data folder, valid for the life of the process."""
    # as_file is the identity for a package installed as files (from a wheel, or editable). Imported from an
    # archive, it would extract a copy, which Python 3.11 can do for single files but not for folders.
    return _extracted.enter_context(as_file(files("acganirl") / "data"))


DEFAULT_DATA_DIR: Path = _package_data_dir()
"""The package's data folder, holding ``demos/``, ``experts/`` and ``forecast/``."""
DEFAULT_SCENE_FILE: Path = DEFAULT_DATA_DIR / "forecast" / "highway-env.npz"
"""The embedded highway-env scene file of the forecasting experiment."""


DRAW_RULE = ("A run with n_demos = n is given the first n episodes of its set's split.train, in the order listed; "
             "split.heldout is never given to a run. With demo_subsample = k > 1 the e-th of them keeps transitions "
             "o, o + k, o + 2k, ... with o = numpy.random.default_rng([seed, 20]).integers(0, k, size=n)[e] and "
             "seed the run's. R_expert, the level a run is normalised by, is the mean return of all of split.train.")
"""How a run draws its demonstrations from a shipped set (:func:`acganirl.pipeline_config.demo_split`), written in
the manifest as ``draw``."""


def manifest_path(data_dir: str | os.PathLike = DEFAULT_DATA_DIR) -> Path:
    """The demonstration manifest of a data folder."""
    return Path(data_dir) / "demos" / "manifest.json"


def sha256(path: str | os.PathLike) -> str:
    """Hex sha256 of a file's bytes, as the manifest records it."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_manifest(path: str | os.PathLike = manifest_path(DEFAULT_DATA_DIR)) -> dict:
    """The manifest at ``path`` (default: the shipped one); a missing or malformed file is a :class:`UserError`."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"demonstration manifest {path} does not exist")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise UserError(f"demonstration manifest {path} is not valid JSON ({exc})") from None


def _write_manifest(path: Path, manifest: dict) -> None:
    """Write a manifest, with the rule by which runs draw from its sets (``draw``, :data:`DRAW_RULE`)."""
    write_json(path, {**manifest, "draw": DRAW_RULE})


def update_manifest(path: str | os.PathLike, entry: dict) -> None:
    """Add or replace one entry; a lock file keeps concurrent expert runs from losing each other's entries."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        manifest = read_manifest(path) if path.exists() else {"sets": {}}
        manifest["sets"][entry["name"]] = entry
        manifest["sets"] = dict(sorted(manifest["sets"].items()))
        _write_manifest(path, manifest)


def update_manifest_table(path: str | os.PathLike, table: str, key: str, record: dict) -> None:
    """Add or replace ``manifest[table][key]`` (e.g. the ``random_policy`` returns), under the same lock."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        manifest = read_manifest(path) if path.exists() else {"sets": {}}
        manifest[table] = dict(sorted({**manifest.get(table, {}), key: record}.items()))
        _write_manifest(path, manifest)


def shipped(name: str, data_dir: str | os.PathLike = DEFAULT_DATA_DIR) -> tuple[Demonstrations, Demonstrations, dict]:
    """(train, held-out, manifest entry) of a shipped set, e.g. ``shipped("Hopper-v5")``; checks its sha256."""
    manifest = read_manifest(manifest_path(data_dir))
    if name not in manifest["sets"]:
        raise UserError(f"no shipped demonstrations named {name!r}; shipped: {', '.join(manifest['sets'])}")
    entry = manifest["sets"][name]
    path = Path(data_dir) / "demos" / entry["demos"]
    if path.is_file() and sha256(path) != entry["demos_sha256"]:
        raise UserError(f"demonstration file {path} does not match the sha256 in its manifest")
    demos = load_demos(path, env_id=entry["env_id"])
    return demos.select(entry["split"]["train"]), demos.select(entry["split"]["heldout"]), entry


def save_expert(path: str | os.PathLike, actor_params, low, high, obs_stats, env_id: str, hidden) -> None:
    """Write a deterministic actor (an expert, or a run's final policy) as a msgpack file, atomically: its
    parameters, action bounds and observation statistics. ``obs_stats`` None: the actor reads raw
    observations (no normalisation, and so no clipping at +-10)."""
    import jax  # here, not at the top: reading the manifest and the demonstrations needs no JAX
    from flax import serialization

    payload = {
        "env_id": env_id,
        "hidden": list(hidden),
        "low": np.asarray(low, np.float32),
        "high": np.asarray(high, np.float32),
        "actor_params": jax.device_get(actor_params),
    }
    if obs_stats is not None:
        payload["obs_mean"], payload["obs_std"] = (np.asarray(x, np.float32) for x in obs_stats)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, serialization.msgpack_serialize(payload))


def load_expert(path: str | os.PathLike, env_id: str | None = None) -> tuple["HostActor", dict]:
    """A saved expert as a numpy policy obs -> action (:class:`~acganirl.rl.policy.HostActor`), and its metadata."""
    from flax import serialization

    from acganirl.rl.policy import HostActor

    path = Path(path)
    if not path.is_file():
        raise UserError(f"expert file {path} does not exist")
    try:
        payload = serialization.msgpack_restore(path.read_bytes())
        meta = {k: payload[k] for k in ("env_id", "hidden")}
        stats = (payload["obs_mean"], payload["obs_std"]) if "obs_mean" in payload else None
        policy = HostActor(payload["actor_params"], payload["low"], payload["high"], stats)
    except Exception as exc:
        raise UserError(f"expert file {path} is corrupt ({type(exc).__name__})") from None
    if env_id is not None and meta["env_id"] != env_id:
        raise UserError(f"expert file {path} is for {meta['env_id']}, not {env_id}")
    return policy, meta
