"""A suite end to end: expand its grid, find each config's run in the store, run what is not finished, report.

A run already in the store with the same key is reused (finished), resumed from its
checkpoints (unfinished), or tried again (its last attempt failed); specs of the suite
that resolve to the same config share one run. A new AC-GAN-IRL run whose generator
settings match a finished run's starts from a copy of that run's generator phase and D_vir
(:mod:`.generator_reuse`); new runs that share generator settings with an earlier new run of
the same invocation wait for it, so that the phase is made once. A suite with a ``retrain`` field
then retrains each finished run's learned reward from scratch (:mod:`.retrain_stage`), reusing,
resuming or extending the retrains already in the runs' folders.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

from acganirl.bench.generator_reuse import generator_key, generator_phases, start_from_generator_phase
from acganirl.bench.jobs import Job, claim, read_record
from acganirl.bench.keys import Store, key_of_run_dir
from acganirl.bench.records import load_outcomes
from acganirl.bench.report import write_report
from acganirl.bench.retrain_stage import selected_specs, stage_jobs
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


def waves(jobs: list[Job], available: set[str]) -> tuple[list[Job], list[Job]]:
    """The jobs to run first, and the new ones that wait for an earlier unfinished job of the same generator
    settings (none waits for settings whose finished phase is ``available`` already)."""
    first, second, coming = [], [], set()
    for job in jobs:
        key = generator_key(job.config)
        waits = job.status == "new" and key in coming
        (second if waits else first).append(job)
        if key is not None and key not in available:
            coming.add(key)
    return first, second


def phase_source(job: Job, phases: dict[str, Path]) -> Path | None:
    """The run whose finished generator phase a new job starts from (``phases``:
    :func:`~.generator_reuse.generator_phases` of the store), or None."""
    return phases.get(generator_key(job.config)) if job.status == "new" else None


def reuse_generator_phases(jobs: list[Job], phases: dict[str, Path], log=print) -> None:
    """Start each new AC-GAN-IRL job from the finished generator phase of its generator settings (under the
    job's claim, so that a second bench process never copies into a run this one started)."""
    for job in jobs:
        if phase_source(job, phases) is None or (held := claim(job, log)) is None:
            continue
        try:
            if (source := phase_source(job, phases)) is not None:  # still new now that it is claimed
                copy_generator_phase(job, source, log)
        finally:
            held.release()


def copy_generator_phase(job: Job, source: Path, log) -> None:
    """Start ``job``'s run from the generator phase of ``source``."""
    try:
        start_from_generator_phase(job.specs[0].config, job.path, source)
    except (OSError, ValueError, UserError) as exc:  # the run makes its own phase instead
        shutil.rmtree(job.path, ignore_errors=True)
        log(f"  {job.label}: not started from {source.name} ({exc}); it makes its own generator phase")
        return
    log(f"  {job.label}: its generator phase and D_vir are copied from {source.name}")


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
    index = Store(store)
    jobs = plan(specs, index)
    phases = generator_phases(index.by_key.values())
    counts = {s: sum(j.status == s for j in jobs) for s in STATUSES}
    log(f"suite {suite.name}: {len(specs)} runs of {len(jobs)} distinct configs in store {store}: "
        f"{counts['finished']} finished (reused), {counts['resumable']} to resume, "
        f"{counts['failed']} failed before (tried again), {counts['new']} new")
    retrains = stage_jobs(jobs, suite.retrains)
    for stage in suite.retrains:
        mine = [r for r in retrains if r.stage == stage]
        waiting = sum(j.status != "finished" and bool(selected_specs(j, stage)) for j in jobs)
        log(f"retrain stage {stage.folder}: "
            f"{_count(len(mine), 'retrain')} of finished runs ({sum(r.status == 'finished' for r in mine)} finished); "
            f"{waiting} selected runs not finished yet")
    if dry_run:
        rows = [[j.label, j.status, len(j.specs), j.key[:8], j.path, getattr(phase_source(j, phases), "name", "-")]
                for j in [*jobs, *retrains]]
        log(markdown_table(rows, ["run", "status", "specs", "key", "run directory", "generator phase from"]))
        return None
    todo = [] if report_only else [j for j in jobs if j.status != "finished"]
    t0 = time.perf_counter()
    first, second = waves(todo, set(phases))
    reuse_generator_phases(first, phases, log)
    execute(first, runner, workers, retries, address, log)
    if second:  # their phases are made now: look again
        reuse_generator_phases(second, generator_phases(Store(store).by_key.values()), log)
        execute(second, runner, workers, retries, address, log)
    retrain_todo = []
    if suite.retrains:  # after every run: the runs finished by now have their retrains
        retrains = stage_jobs(jobs, suite.retrains)
        retrain_todo = [] if report_only else [r for r in retrains if r.status != "finished"]
        execute(retrain_todo, runner, workers, retries, address, log)
    notes = []
    if todo or retrain_todo:
        ran = f"{len(todo)} of them" + (f" and {_count(len(retrain_todo), 'retrain')}" if retrain_todo else "")
        notes.append(f"This invocation ran {ran} ({runner} runner) in {time.perf_counter() - t0:.0f} s.")
    path = write_report(suite, load_outcomes(jobs), Path(out), notes, retrains)
    log(f"report: {path}")
    return path


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"
