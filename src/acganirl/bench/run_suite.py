"""A suite end to end: expand its grid, find each config's run in the store, run what is not finished, report.

A run already in the store with the same key is reused (finished), resumed from its
checkpoints (unfinished), or tried again (its last attempt failed); specs of the suite
that resolve to the same config share one run.
"""

from __future__ import annotations

import time
from pathlib import Path

from acganirl.bench.jobs import Job, read_record
from acganirl.bench.keys import Store, key_of_run_dir
from acganirl.bench.records import load_outcomes
from acganirl.bench.report import write_report
from acganirl.bench.runner import RUNNERS, execute
from acganirl.bench.runspec import RunSpec, expand
from acganirl.bench.status import STATUSES
from acganirl.bench.suites import Suite
from acganirl.errors import UserError
from acganirl.run_files import CONFIG
from acganirl.tables import markdown_table

DEFAULT_STORE = Path("runs")
"""Where bench keeps run directories by default: the folder ``acganirl train`` writes to, so its runs are found."""


def plan(specs: list[RunSpec], store: Store) -> list[Job]:
    """One job per distinct key, at the store's directory of that config (or a new one)."""
    jobs: dict[str, Job] = {}
    for spec in specs:
        if spec.key not in jobs:
            path = store.path_for(spec.name, spec.key)
            if (path / CONFIG).is_file() and key_of_run_dir(path) != spec.key:
                raise UserError(f"{path} holds a run of another config; move it out of the store {store.root}")
            jobs[spec.key] = Job(spec.key, path, attempts=read_record(path).get("attempts", []))
        jobs[spec.key].specs.append(spec)
    return list(jobs.values())


def run_suite(suite: Suite, out: Path, store: Path = DEFAULT_STORE, runner: str = "local", workers: int = 1,
              retries: int = 1, address: str | None = None, report_only: bool = False, dry_run: bool = False,
              log=print) -> Path | None:
    """Run (or with ``report_only`` just read) every run of ``suite`` and write its results directory ``out``.
    Returns the report's path (None for ``dry_run``, which prints the plan)."""
    if runner not in RUNNERS:
        raise UserError(f"unknown runner {runner!r}: choose one of {', '.join(RUNNERS)}")
    if address is not None and runner != "ray":
        raise UserError("--address is for --runner ray")
    specs = expand(suite)
    jobs = plan(specs, Store(store))
    counts = {s: sum(j.status == s for j in jobs) for s in STATUSES}
    log(f"suite {suite.name}: {len(specs)} runs of {len(jobs)} distinct configs in store {store}: "
        f"{counts['finished']} finished (reused), {counts['resumable']} to resume, "
        f"{counts['failed']} failed before (tried again), {counts['new']} new")
    if dry_run:
        rows = [[j.label, j.status, len(j.specs), j.key[:8], j.path] for j in jobs]
        log(markdown_table(rows, ["run", "status", "specs", "key", "run directory"]))
        return None
    todo = [] if report_only else [j for j in jobs if j.status != "finished"]
    t0 = time.perf_counter()
    execute(todo, runner, workers, retries, address, log)
    notes = []
    if todo:
        notes.append(f"This invocation ran {len(todo)} of them ({runner} runner) in {time.perf_counter() - t0:.0f} s.")
    path = write_report(suite, load_outcomes(jobs), Path(out), notes)
    log(f"report: {path}")
    return path
