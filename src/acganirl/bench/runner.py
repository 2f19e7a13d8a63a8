"""Running a suite's jobs: local worker processes or Ray tasks, with retries and failure records.

Each attempt (:func:`~acganirl.bench.attempt.run_attempt`) runs in a fresh process: a
spawned worker process here (``workers`` at a time), or a Ray task (:mod:`.ray_runner`).
A failed attempt (an exception, or a worker that died) is tried again, resuming from
the run's checkpoints, up to ``retries`` more times. Every attempt is recorded in the
run directory's ``bench.json``; a run whose last attempt failed also gets ``error.json``,
which its next successful attempt removes.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import multiprocessing.connection
import shutil
import signal
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from acganirl.bench.attempt import run_attempt
from acganirl.bench.keys import is_finished
from acganirl.bench.runspec import RunSpec
from acganirl.config import to_dict
from acganirl.errors import UserError
from acganirl.rundir import write_json

RUNNERS = ("local", "ray")
RECORD = "bench.json"
ERROR = "error.json"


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
    def status(self) -> str:
        """finished, failed (its last attempt), resumable (a config, no summary) or new."""
        if is_finished(self.path):
            return "finished"
        if (self.path / ERROR).is_file():
            return "failed"
        return "resumable" if (self.path / "config.json").is_file() else "new"


def read_record(path: Path) -> dict:
    try:
        return json.loads((path / RECORD).read_text())
    except (OSError, ValueError):
        return {"attempts": []}


def record_attempt(job: Job, attempt: dict) -> None:
    """Append the attempt to ``bench.json``; write or remove ``error.json``."""
    job.attempts.append(attempt)
    job.path.mkdir(parents=True, exist_ok=True)
    write_json(job.path / RECORD, {"key": job.key, "status": "finished" if attempt["ok"] else "failed",
                                   "attempts": job.attempts})
    if attempt["ok"]:
        (job.path / ERROR).unlink(missing_ok=True)
    else:
        write_json(job.path / ERROR, {"key": job.key, "error": attempt["error"], "traceback": attempt["traceback"],
                                      "attempts": len(job.attempts)})


def execute(jobs: list[Job], runner: str = "local", workers: int = 1, retries: int = 1, address: str | None = None,
            log=print) -> None:
    """Run every job (each at most ``1 + retries`` times), recording each attempt."""
    if runner not in RUNNERS:
        raise UserError(f"unknown runner {runner!r}: choose one of {', '.join(RUNNERS)}")
    if workers < 1 or retries < 0:
        raise UserError("workers must be at least 1 and retries at least 0")
    if not jobs:
        return
    if runner == "ray":
        from acganirl.bench.ray_runner import execute_on_ray

        execute_on_ray(jobs, retries, address, workers, log)
    else:
        execute_locally(jobs, workers, retries, log)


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


# --- local worker processes ------------------------------------------------------------------------
def execute_locally(jobs: list[Job], workers: int, retries: int, log) -> None:
    """``workers`` spawned processes at a time, a fresh one per attempt."""
    context = mp.get_context("spawn")
    pending = deque((job, 1) for job in jobs)
    running: dict = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                job, number = pending.popleft()
                log(f"  start {job.label} ({job.status}) in {job.path}")
                receive, send = context.Pipe(duplex=False)
                process = context.Process(target=_worker_main, args=(send, job.config, str(job.path)),
                                          name=f"bench-{job.path.name}")
                process.start()
                send.close()
                running[process.sentinel] = (job, number, process, receive)
            for sentinel in mp.connection.wait(list(running)):
                job, number, process, receive = running.pop(sentinel)
                attempt = receive.recv() if receive.poll() else None
                process.join()
                receive.close()
                if attempt is None:
                    attempt = died(process.exitcode)
                if report_attempt(job, attempt, number, retries, log):
                    pending.append((job, number + 1))
    finally:
        for job, _, process, _ in running.values():  # interrupted: stop the workers this call started
            process.terminate()
            process.join()


def died(exitcode: int | None) -> dict:
    """The record of a worker process that ended without reporting (killed, out of memory, crashed)."""
    killed = exitcode is not None and exitcode < 0
    how = f"signal {signal.Signals(-exitcode).name}" if killed else f"exit code {exitcode}"
    return {"runner": "local", "ok": False, "error": f"WorkerDied: the worker process ended with {how}",
            "traceback": None, "wall_time_s": None, "peak_rss_mb": None, "resumed_from": None}


def _worker_main(send, config: dict, run_dir: str) -> None:
    _die_with_parent()
    send.send(run_attempt(config, run_dir, "local"))
    send.close()


def _die_with_parent() -> None:
    """On Linux, end this worker if the process that started it dies (no orphaned runs writing to the store)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def replace_dir(target: Path, source: Path) -> None:
    """Put ``source`` where ``target`` is (for a run directory shipped back from a Ray node)."""
    if target.exists():
        shutil.rmtree(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.move(str(source), str(target))
