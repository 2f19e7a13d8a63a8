"""What a run's D_vir measured, kept in the run's own folder (``RUN/sample_quality.json``).

A committed bench store keeps no ``virtual_demos.npz`` (D_vir is large), so a report
rebuilt from a clone could not measure D_vir again. Each time the bench report measures a
run it writes this record beside the run's other results, and a later build reads it for
a run whose D_vir is gone::

    {"parameters": {"permutations": 100, "max_pairs": 1000, "seed": 0},
     "rows": [{...the reference row...}, {...the D_vir row...}],      SampleRow fields
     "projection": {"label": ..., "explained": [pc1, pc2],
                    "points": {"training demos": [[x, y], ...], "held-out demos": ..., "D_vir": ...}}}

``projection`` is null in a record made from a report's tables, without the pairs. A
record measured with other parameters is not used.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acganirl.demos import atomic_write_bytes
from acganirl.errors import UserError
from acganirl.run_files import SAMPLE_QUALITY
from acganirl.sample_quality.report import PROJECTED_SETS, Projection, SampleRow

DECIMALS = 3
"""Decimals kept of each projected coordinate (the figure draws them as dots)."""


@dataclass(frozen=True)
class Record:
    parameters: dict
    reference: SampleRow
    virtual: SampleRow
    projection: Projection | None


def write_record(run_dir: Path, record: Record) -> Path:
    """``run_dir/sample_quality.json``, replaced whole."""
    projection = None
    if record.projection is not None:
        p = record.projection
        projection = {"label": p.label, "explained": list(p.explained),
                      "points": {name: np.round(p.points[name], DECIMALS).tolist() for name in PROJECTED_SETS}}
    payload = {"parameters": record.parameters,
               "rows": [dataclasses.asdict(record.reference), dataclasses.asdict(record.virtual)],
               "projection": projection}
    path = Path(run_dir) / SAMPLE_QUALITY
    atomic_write_bytes(path, (json.dumps(payload) + "\n").encode())
    return path


def read_record(run_dir: Path, parameters: dict) -> Record | None:
    """The run's record, or None when it has none or measured with other ``parameters``.

    Rows name the run's folder as it is now; a record that cannot be read is a one-line :class:`UserError`.
    """
    path = Path(run_dir) / SAMPLE_QUALITY
    if not path.is_file():
        return None
    try:
        payload = json.loads(path.read_text())
        if payload["parameters"] != parameters:
            return None
        reference, virtual = (SampleRow(**{**row, "run_dir": str(run_dir)}) for row in payload["rows"])
        projection = payload["projection"]
        if projection is not None:
            points = {name: np.asarray(projection["points"][name], np.float64).reshape(-1, 2)
                      for name in PROJECTED_SETS}
            projection = Projection(projection["label"], tuple(projection["explained"]), points)
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError) as exc:
        raise UserError(f"{path} is not a sample-quality record ({type(exc).__name__}: {exc})") from None
    return Record(parameters, reference, virtual, projection)
