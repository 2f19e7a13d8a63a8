"""A run's folder: the only thing a run writes, and the only thing a resume reads.

::

    RUN_DIR/
      config.json        the resolved config
      provenance.json    package versions, git commit, command line, start time, CPU and load
      metrics.csv        one row per evaluation: interactions, returns, losses, steps/s
      episodes.csv       one row per training episode: interactions, return, length
      tb/                TensorBoard events
      checkpoint.pkl     the latest checkpoint, replaced atomically
      result.json        written when the run ends: metric 1 and metric 2, wall time

On resume the CSV files are cut back to the rows the checkpoint had seen, so a
run killed at any moment and resumed writes the same rows as one that never stopped.
"""

from __future__ import annotations

import csv
import datetime as dt
import importlib.metadata
import json
import os
import pickle
import platform
import subprocess
import sys
from pathlib import Path

from acganirl.demos import atomic_write_bytes
from acganirl.errors import UserError
from acganirl.run_files import CHECKPOINT, CONFIG, PROVENANCE, RESULT

TRACKED_PACKAGES = ("acganirl", "jax", "jaxlib", "flax", "optax", "gymnasium", "mujoco", "numpy")


def package_versions(names=TRACKED_PACKAGES) -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in names:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def git_commit() -> str | None:
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo`` (Linux), else what :mod:`platform` says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """What a run's wall clock was measured on: the CPU, its cores, the cores this process may use, and the
    1-minute load average at the start (``None`` where the OS has none), since seconds are comparable only
    between runs of one machine at one load."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "cores_usable": usable, "load_average_1min": load}


def provenance() -> dict:
    return {
        "versions": package_versions(),
        "git_commit": git_commit(),
        "command": " ".join(sys.argv),
        "started": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(),
        "machine": machine(),
    }


def write_json(path: Path, data) -> None:
    atomic_write_bytes(Path(path), (json.dumps(data, indent=2, default=_json_default) + "\n").encode())


def _json_default(value):
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


class CsvLog:
    """An append-only CSV with a fixed header; ``truncate(n)`` keeps the first n rows.

    An existing file keeps its own header: a run resumed by a newer version that logs more columns
    appends rows in the file's columns (the new ones left out) rather than misaligned ones."""

    def __init__(self, path: Path, fields: list[str]):
        self.path, self.fields = Path(path), list(fields)
        if not self.path.exists():
            with open(self.path, "w", newline="") as f:
                csv.writer(f).writerow(self.fields)
        else:
            with open(self.path, newline="") as f:
                self.fields = next(csv.reader(f), self.fields)
        self.rows = self._count()

    def _count(self) -> int:
        with open(self.path, newline="") as f:
            return max(0, sum(1 for _ in f) - 1)

    def append(self, row: dict) -> None:
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, self.fields, extrasaction="ignore").writerow(row)
            f.flush()
        self.rows += 1

    def truncate(self, n_rows: int) -> None:
        with open(self.path, newline="") as f:
            lines = f.readlines()[: n_rows + 1]
        atomic_write_bytes(self.path, "".join(lines).encode())
        self.rows = n_rows


class RunDir:
    """Paths and writers of one run directory."""

    CHECKPOINT = CHECKPOINT

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    @classmethod
    def create(cls, path: str | os.PathLike, config: dict, overwrite: bool = False) -> "RunDir":
        run = cls(path)
        if run.path.exists() and any(run.path.iterdir()) and not overwrite:
            raise UserError(f"run directory {run.path} is not empty: use --resume {run.path} or another --run-dir")
        run.path.mkdir(parents=True, exist_ok=True)
        write_json(run.path / CONFIG, config)
        write_json(run.path / PROVENANCE, provenance())
        return run

    @classmethod
    def open_existing(cls, path: str | os.PathLike) -> "RunDir":
        run = cls(path)
        if not (run.path / CONFIG).is_file():
            raise UserError(f"{run.path} is not a run directory (no {CONFIG})")
        return run

    def write_config(self, config: dict) -> None:
        """Replace the recorded config (atomically): a run whose budget was extended."""
        write_json(self.path / CONFIG, config)

    def read_config(self) -> dict:
        try:
            return json.loads((self.path / CONFIG).read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise UserError(f"{self.path / CONFIG} is not valid JSON ({exc})") from None

    # --- checkpoints --------------------------------------------------------------
    @property
    def checkpoint_path(self) -> Path:
        return self.path / self.CHECKPOINT

    def save_checkpoint(self, state: dict) -> None:
        """Pickle ``state`` (numpy arrays and plain values) atomically."""
        atomic_write_bytes(self.checkpoint_path, pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))

    def load_checkpoint(self) -> dict:
        if not self.checkpoint_path.is_file():
            raise UserError(f"no checkpoint in {self.path} (expected {self.checkpoint_path.name})")
        try:
            return pickle.loads(self.checkpoint_path.read_bytes())
        except Exception as exc:  # a truncated or foreign file
            raise UserError(f"checkpoint {self.checkpoint_path} is corrupt ({type(exc).__name__})") from None

    def has_checkpoint(self) -> bool:
        return self.checkpoint_path.is_file()

    def write_result(self, result: dict) -> None:
        write_json(self.path / RESULT, result)
