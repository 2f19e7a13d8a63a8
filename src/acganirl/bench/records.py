"""What each run of a suite left behind, as tidy rows: one per run and row, one per evaluation, one per update call.

A run is ``finished`` (``summary.json``), ``failed`` (``error.json``: its last attempt's
error) or ``not run`` (resumable or new: an invocation stopped before it, or ``--report-only``;
:func:`~acganirl.bench.status.run_status`).
The AC-GAN-IRL runs give two rows: ``ac-gan-irl`` (pi_k) and ``generator-only`` (the
generator's actor, from the same run).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

from acganirl.algorithms import GENERATOR, IRL_PHASE, VIRTUAL, algorithm, result_row
from acganirl.bench import aggregate
from acganirl.bench.jobs import Job, read_record
from acganirl.bench.runspec import RunSpec
from acganirl.bench.status import run_status
from acganirl.run_files import BENCH_ERROR, LOSSES, METRICS, SUMMARY
from acganirl.summary import RunSummary

RUN_FIELDS = ["env", "setting", "row", "algo", "seed", "status", "error", "attempts", "budget", "expert_return",
              "reached", "interactions_to_expert", "wall_s_to_expert", "interactions_to_expert_irl_phase", "metric1",
              "metric1_irl_phase",
              "final_return", "best_return", "interactions_total", "interactions_generator", "interactions_virtual",
              "interactions_irl", "wall_time_s", "attempts_wall_time_s", "peak_rss_mb", "key", "run_dir"]
ID_FIELDS = ["env", "setting", "row", "algo", "seed", "key"]


@dataclass
class Outcome:
    """One spec of a suite and what its run directory holds."""

    spec: RunSpec
    path: Path
    status: str
    """finished, failed or not run."""
    summary: RunSummary | None = None
    error: str | None = None
    attempts: list[dict] = field(default_factory=list)
    evaluations: list[dict] = field(default_factory=list)
    """Rows of the run's ``metrics.csv`` (every evaluation of every phase)."""

    def phase_evaluations(self, phase: str) -> list[tuple[float, float]]:
        """(interactions, evaluation return) of each evaluation of ``phase``."""
        return [(float(r["interactions"]), float(r["eval_return_mean"]))
                for r in self.evaluations if r["phase"] == phase]

    def losses(self, phase: str) -> list[dict]:
        """Every update call's losses of a learner phase (its ``losses.csv``)."""
        return read_csv(self.path / phase / LOSSES)


def read_csv(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def load_outcomes(jobs: list[Job]) -> list[Outcome]:
    """One outcome per spec of each job, from what its run directory holds."""
    outcomes = []
    for job in jobs:
        attempts = read_record(job.path).get("attempts", [])
        status = run_status(job.path)
        for spec in job.specs:
            if status == "finished":
                outcomes.append(Outcome(spec, job.path, "finished", RunSummary.load(job.path / SUMMARY),
                                        attempts=attempts, evaluations=read_csv(job.path / METRICS)))
            elif status == "failed":
                error = json.loads((job.path / BENCH_ERROR).read_text())["error"]
                outcomes.append(Outcome(spec, job.path, "failed", error=error, attempts=attempts))
            else:
                outcomes.append(Outcome(spec, job.path, "not run", attempts=attempts))
    return outcomes


def rows_of(outcome: Outcome) -> list[str]:
    """The report rows an outcome's run gives."""
    return [row.name for row in algorithm(outcome.spec.algo).rows]


def phase_of(row: str) -> str:
    """The ``metrics.csv`` phase whose evaluations are the row's policy."""
    return result_row(row).phase


def run_rows(outcomes: list[Outcome]) -> list[dict]:
    """One row per (run, report row): status, error, metric 1 (as reached and as entered), returns, cost."""
    rows = []
    for o in outcomes:
        for row in rows_of(o):
            s = o.spec
            walls = [a["wall_time_s"] for a in o.attempts if a.get("wall_time_s") is not None]
            peaks = [a["peak_rss_mb"] for a in o.attempts if a.get("peak_rss_mb") is not None]
            out = {"env": s.env_id, "setting": s.setting, "row": row, "algo": s.algo, "seed": s.seed,
                   "status": o.status, "error": o.error or "", "attempts": len(o.attempts), "key": s.key,
                   "run_dir": str(o.path),
                   "attempts_wall_time_s": sum(walls) if walls else "", "peak_rss_mb": max(peaks) if peaks else ""}
            if o.summary is not None:
                out.update(summary_cells(o.summary, row))
                out["wall_s_to_expert"] = wall_to_expert(o, row)
            rows.append(out)
    return rows


def wall_to_expert(outcome: Outcome, row: str) -> float | str:
    """Seconds of the run's wall clock (every phase and evaluation before it, from ``metrics.csv``) at the
    evaluation that gave the row its metric 1; BC, which needs no interactions, takes its whole run. ``""``
    where the row never reached the expert or the run's ``metrics.csv`` predates the wall-clock column."""
    _, key = aggregate.row_source(row)
    reached = getattr(outcome.summary, key).interactions_to_expert
    if reached is None:
        return ""
    if not algorithm(outcome.spec.algo).interacts:
        return outcome.summary.wall_time_s
    phase = phase_of(row)
    first = next((r for r in outcome.evaluations if r["phase"] == phase and float(r["interactions"]) >= reached), None)
    return float(first["wall_time_s"]) if first is not None and first.get("wall_time_s") not in ("", None) else ""


def summary_cells(summary: RunSummary, row: str) -> dict:
    """A run's cells of ``runs.csv`` for one report row."""
    _, key = aggregate.row_source(row)
    part = getattr(summary, key)
    cells = {"budget": aggregate.unreached_budget(summary, key), "expert_return": summary.expert_return,
             "reached": part.reached_expert, "interactions_to_expert": part.interactions_to_expert,
             "metric1": aggregate.metric1_entered(summary, key)[0], "final_return": part.final_return,
             "best_return": part.best_return, "interactions_total": summary.total_interactions,
             "interactions_generator": summary.interactions(GENERATOR),
             "interactions_virtual": summary.interactions(VIRTUAL),
             "interactions_irl": summary.interactions(IRL_PHASE), "wall_time_s": summary.wall_time_s}
    if row in aggregate.IRL_ROWS:
        cells["interactions_to_expert_irl_phase"] = part.interactions_to_expert_irl_phase
        cells["metric1_irl_phase"] = aggregate.metric1_entered(summary, key, irl_phase=True)[0]
    return {k: ("" if v is None else v) for k, v in cells.items()}


def evaluation_rows(outcomes: list[Outcome]) -> list[dict]:
    """Every evaluation of every finished run, with the report row its phase belongs to."""
    rows = []
    for o in outcomes:
        algo = algorithm(o.spec.algo)
        for r in o.evaluations:
            row = algo.row_of_phase(r["phase"]).name
            rows.append({**_ids(o, row), "phase": r["phase"], **{k: v for k, v in r.items() if k != "phase"}})
    return rows


def loss_rows(outcomes: list[Outcome]) -> list[dict]:
    """Every update call's losses (per phase ``losses.csv``) of every finished run."""
    rows = []
    for o in outcomes:
        if o.status != "finished":
            continue
        algo = algorithm(o.spec.algo)
        for phase in algo.learner_phases:
            row = algo.row_of_phase(phase).name
            rows += [{**_ids(o, row), "phase": phase, **r} for r in o.losses(phase)]
    return rows


def _ids(o: Outcome, row: str) -> dict:
    return {"env": o.spec.env_id, "setting": o.spec.setting, "row": row, "algo": o.spec.algo, "seed": o.spec.seed,
            "key": o.spec.key}


def write_csv(path: Path, rows: list[dict], fields: list[str] | None = None) -> Path:
    """A CSV with ``fields`` first, then any other column some row has."""
    fields = list(fields or [])
    for row in rows:
        fields += [k for k in row if k not in fields]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fields, restval="")
        writer.writeheader()
        writer.writerows(rows)
    return path
