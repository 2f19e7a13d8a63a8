"""Running a suite's jobs: local worker processes or Ray tasks, with retries and failure records.

Each attempt (:func:`~acganirl.bench.attempt.run_attempt`) runs in a fresh process: a
spawned worker process here (``workers`` at a time), or a Ray task (:mod:`.ray_runner`).
A failed attempt (an exception, or a worker that died) is tried again, resuming from
the run's checkpoints, up to ``retries`` more times. Every attempt is recorded
(:mod:`.jobs`: ``bench.json``, and ``error.json`` while the run's last attempt failed).
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection
import signal
from collections import deque

from acganirl.bench.attempt import run_attempt
from acganirl.bench.jobs import Job, report_attempt
from acganirl.errors import UserError

RUNNERS = ("local", "ray")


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

