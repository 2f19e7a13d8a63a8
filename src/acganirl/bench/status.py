"""A run folder's status, as bench plans and reports it; worked out here only.

* ``finished``: the run wrote ``summary.json`` and ``metrics.csv`` (its last act);
* ``failed``: its last attempt failed (``error.json``, removed by the next successful one);
* ``resumable``: it has a config but no summary: an attempt stopped, a later one continues it;
* ``new``: nothing of it yet.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from acganirl.run_files import BENCH_ERROR, CONFIG, METRICS, SUMMARY

RunStatus = Literal["finished", "failed", "resumable", "new"]
STATUSES: tuple[RunStatus, ...] = ("finished", "resumable", "failed", "new")


def run_status(path: Path) -> RunStatus:
    """The status of the run folder at ``path`` (module docstring)."""
    if (path / SUMMARY).is_file() and (path / METRICS).is_file():
        return "finished"
    if (path / BENCH_ERROR).is_file():
        return "failed"
    return "resumable" if (path / CONFIG).is_file() else "new"
