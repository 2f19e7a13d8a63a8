"""A suite's jobs and the record of their attempts, shared by both runners (:mod:`.runner`, :mod:`.ray_runner`).

Every attempt is recorded in the run directory's ``bench.json``; a run whose last attempt
failed also gets ``error.json``, which its next successful attempt removes. A runner claims a job's
folder (:mod:`.claim`) before each attempt, so that a second bench process on the same store leaves it alone.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from acganirl.bench.claim import RunClaim, claim_file
from acganirl.bench.runspec import RunSpec
from acganirl.bench.status import RunStatus, run_status
from acganirl.config import to_dict
from acganirl.run_files import BENCH_ERROR, BENCH_RECORD
from acganirl.rundir import write_json


@dataclass
class Job:
    """One run directory, made for one or more specs of identical config (one key)."""

    key: str
    path: Path
    specs: list[RunSpec] = field(default_factory=list)
    attempts: list[dict] = field(default_factory=list)
    """Every attempt at this run so far (``bench.json``), read when the job is planned."""

    @property
    def config(self) -> dict:
        return to_dict(self.specs[0].config)

    @property
    def label(self) -> str:
        return self.specs[0].label

    @property
    def status(self) -> RunStatus:
        return run_status(self.path)


def read_record(path: Path) -> dict:
    """A run directory's ``bench.json`` (no attempts if it has none)."""
    try:
        return json.loads((path / BENCH_RECORD).read_text())
    except (OSError, ValueError):
        return {"attempts": []}


def claim(job: Job, log) -> RunClaim | None:
    """This process's claim on the job's folder for one attempt, or None (and a line in the log) where another
    bench process runs it now or finished it since this one planned it."""
    held = RunClaim.take(job.path)
    if held is None:
        log(f"  skip  {job.label}: another bench process is running it ({held_by(job.path)})")
        return None
    if job.status == "finished":
        held.release()
        log(f"  skip  {job.label}: another bench process finished it after this one planned it")
        return None
    return held


def held_by(run_dir: Path) -> str:
    """Who holds the claim on ``run_dir``, as its lock file says."""
    try:
        return f"process {int(claim_file(run_dir).read_text())}"
    except (OSError, ValueError):
        return "its lock file is " + str(claim_file(run_dir))


def record_attempt(job: Job, attempt: dict) -> None:
    """Append the attempt to ``bench.json`` as it is on disk now (another bench process may have added to it
    since this one planned the job); write or remove ``error.json``. A record shorter than the one read at
    planning was removed with its folder by an attempt that started the run clean, and the earlier one stands."""
    on_disk = read_record(job.path).get("attempts", [])
    job.attempts = [*max(on_disk, job.attempts, key=len), attempt]
    job.path.mkdir(parents=True, exist_ok=True)
    write_json(job.path / BENCH_RECORD, {"key": job.key, "status": "finished" if attempt["ok"] else "failed",
                                         "attempts": job.attempts})
    if attempt["ok"]:
        (job.path / BENCH_ERROR).unlink(missing_ok=True)
    else:
        write_json(job.path / BENCH_ERROR, {"key": job.key, "error": attempt["error"],
                                            "traceback": attempt["traceback"], "attempts": len(job.attempts)})


def report_attempt(job: Job, attempt: dict, number: int, retries: int, log) -> bool:
    """Record and print an attempt; True if the job should be tried again."""
    record_attempt(job, attempt)
    where = f"resumed at {attempt['resumed_from']} interactions, " if attempt.get("resumed_from") else ""
    if attempt["ok"]:
        log(f"  done  {job.label}: {where}{attempt['wall_time_s']:.0f} s, peak {attempt['peak_rss_mb']:.0f} MB")
        return False
    again = number <= retries
    log(f"  FAIL  {job.label} (attempt {number} of {retries + 1}): {attempt['error']}"
        + ("; trying again" if again else ""))
    return again


def replace_dir(target: Path, source: Path) -> None:
    """Put ``source`` where ``target`` is (for a run directory shipped back from a Ray node)."""
    if target.exists():
        shutil.rmtree(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.move(str(source), str(target))
