"""One attempt at one run, in the process that does it (a worker process or a Ray task).

The attempt starts the run, or resumes it from its checkpoints when its directory
holds a config (its counters continue where the checkpoint left them), and reports
what happened: success or the error, the wall time of the attempt and the peak
resident memory of its process. Every attempt runs in a fresh process, so the peak
is the run's own.
"""

from __future__ import annotations

import datetime as dt
import os
import pickle
import platform
import resource
import shutil
import sys
import time
import traceback
from pathlib import Path

from acganirl.run_files import CHECKPOINT, CONFIG, GENERATOR_DIR, IRL_DIR

TRACEBACK_CHARS = 6_000
"""The end of a failed attempt's traceback that its record keeps."""


RETRAIN_TASK = "retrain"
"""A payload with this key is a retrain (:mod:`.retrain_stage`), not a pipeline config."""


def run_attempt(config: dict, run_dir: str, runner: str) -> dict:
    """Run or resume the pipeline run of ``config`` in ``run_dir`` (for a payload with :data:`RETRAIN_TASK`,
    the retrain whose folder ``run_dir`` is, inside its run's folder); never raises (the record says what
    failed)."""
    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    path = Path(run_dir)
    record = {"runner": runner, "host": platform.node(), "pid": os.getpid(), "started": started, "resumed_from": None}
    try:
        from acganirl.config import from_dict
        from acganirl.pipeline import Pipeline
        from acganirl.pipeline_config import PipelineConfig

        if RETRAIN_TASK in config:  # a suite's retrain stage (:mod:`.retrain_stage`)
            from acganirl.bench.retrain_stage import run_retrain

            record["resumed_from"] = checkpoint_interactions(path, phases=("",)) or None
            run_retrain(config[RETRAIN_TASK], path)
        elif (path / CONFIG).is_file():
            record["resumed_from"] = checkpoint_interactions(path)
            Pipeline.resume(path).train()
        else:
            if path.exists():  # an attempt that failed before the run wrote its config: start clean
                shutil.rmtree(path)
            Pipeline(from_dict(PipelineConfig, config), path).train()
        record.update(ok=True, error=None, traceback=None)
    except BaseException as exc:  # noqa: BLE001 - the record is the error report; KeyboardInterrupt too
        record.update(ok=False, error=one_line(exc), traceback=traceback.format_exc()[-TRACEBACK_CHARS:])
    record["wall_time_s"] = time.perf_counter() - t0
    record["peak_rss_mb"] = peak_rss_mb()
    return record


def one_line(exc: BaseException) -> str:
    """``Type: message`` on one line."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def peak_rss_mb() -> float:
    """Peak resident memory of this process (``getrusage``; kilobytes on Linux, bytes on macOS)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024 if sys.platform == "darwin" else 1024)


def checkpoint_interactions(path: Path, phases: tuple[str, ...] = (IRL_DIR, GENERATOR_DIR)) -> int:
    """The run's counter at its latest checkpoint (of the IRL phase, else of the generator; ``phases=("",)``: a
    retrain's, in the folder itself); 0 if none."""
    for phase in phases:
        checkpoint = path / phase / CHECKPOINT
        if checkpoint.is_file():
            try:
                return int(pickle.loads(checkpoint.read_bytes())["interactions"])
            except Exception:  # noqa: BLE001 - a corrupt checkpoint fails the resume itself, with its message
                return 0
    return 0
