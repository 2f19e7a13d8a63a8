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
import os
import signal
from collections import deque
from contextlib import contextmanager

from acganirl.bench.attempt import run_attempt
from acganirl.bench.jobs import Job, claim, report_attempt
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
def cpu_slots(workers: int, cpus: set[int] | None = None) -> list[tuple[int, ...] | None]:
    """One CPU set per worker slot: the CPUs this process may use (``cpus``), split in order into ``workers``
    disjoint groups that cover them all (the first ``len(cpus) % workers`` one CPU larger), so that runs at once
    do not share cores; ``[None] * workers`` (no pinning) for one worker, more workers than CPUs, or an OS
    without CPU affinity. Runs at once on this project's 2-core machine are faster pinned (BENCHMARKS.md,
    "Runs at once: one core each")."""
    if cpus is None and not hasattr(os, "sched_getaffinity"):  # not Linux: the OS places the workers
        return [None] * workers
    cpus = sorted(os.sched_getaffinity(0) if cpus is None else cpus)
    if workers < 2 or len(cpus) < workers:
        return [None] * workers
    per, extra = divmod(len(cpus), workers)
    starts = [i * per + min(i, extra) for i in range(workers + 1)]
    return [tuple(cpus[starts[i]:starts[i + 1]]) for i in range(workers)]


BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def blas_threads(cpus: tuple[int, ...] | None):
    """While a worker pinned to ``cpus`` is started: its BLAS and OpenMP thread pools sized to its slot (numpy, imported before the
    worker can pin itself, reads these when it loads), unless the user set them."""
    names = [n for n in BLAS_THREAD_VARIABLES if n not in os.environ] if cpus is not None else []
    os.environ.update({n: str(len(cpus)) for n in names})
    try:
        yield
    finally:
        for n in names:
            os.environ.pop(n, None)


def execute_locally(jobs: list[Job], workers: int, retries: int, log) -> None:
    """``workers`` spawned processes at a time, a fresh one per attempt, each pinned to its slot's CPUs."""
    context = mp.get_context("spawn")
    pending = deque((job, 1) for job in jobs)
    running: dict = {}
    free_slots = deque(cpu_slots(workers))
    try:
        while pending or running:
            while pending and len(running) < workers:
                job, number = pending.popleft()
                held = claim(job, log)
                if held is None:
                    continue
                cpus = free_slots.popleft()
                where = "" if cpus is None else f" on CPUs {','.join(map(str, cpus))}"
                log(f"  start {job.label} ({job.status}) in {job.path}{where}")
                receive, send = context.Pipe(duplex=False)
                process = context.Process(target=_worker_main, args=(send, job.config, str(job.path), cpus),
                                          name=f"bench-{job.path.name}")
                with blas_threads(cpus):
                    process.start()
                send.close()
                running[process.sentinel] = (job, number, process, receive, cpus, held)
            if not running:
                continue
            for sentinel in mp.connection.wait(list(running)):
                job, number, process, receive, cpus, held = running.pop(sentinel)
                free_slots.append(cpus)
                attempt = receive.recv() if receive.poll() else None
                process.join()
                receive.close()
                if attempt is None:
                    attempt = died(process.exitcode, cpus)
                again = report_attempt(job, attempt, number, retries, log)
                held.release()
                if again:
                    pending.append((job, number + 1))
    finally:
        for job, _, process, _, _, held in running.values():  # interrupted: stop the workers this call started
            process.terminate()
            process.join()
            held.release()


def died(exitcode: int | None, cpus: tuple[int, ...] | None) -> dict:
    """The record of a worker process that ended without reporting (killed, out of memory, crashed)."""
    killed = exitcode is not None and exitcode < 0
    how = f"signal {signal.Signals(-exitcode).name}" if killed else f"exit code {exitcode}"
    return {"runner": "local", "ok": False, "error": f"WorkerDied: the worker process ended with {how}",
            "traceback": None, "wall_time_s": None, "peak_rss_mb": None, "resumed_from": None,
            "cpus": None if cpus is None else list(cpus)}


def _worker_main(send, config: dict, run_dir: str, cpus: tuple[int, ...] | None) -> None:
    _die_with_parent()
    if cpus is not None:  # before jax is imported: XLA sizes its thread pool by the CPUs this process may use
        os.sched_setaffinity(0, cpus)
    attempt = run_attempt(config, run_dir, "local")
    send.send(dict(attempt, cpus=sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None))
    send.close()


def _die_with_parent() -> None:
    """On Linux, end this worker if the process that started it dies (no orphaned runs writing to the store)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass

