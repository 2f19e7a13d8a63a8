"""What each run of a suite left behind, as tidy rows: one per run and row, one per evaluation, one per update call.

A run is ``finished`` (``summary.json``), ``failed`` (``error.json``: its last attempt's
error) or ``not run`` (nothing yet: an invocation stopped before it, or ``--report-only``).
The AC-GAN-IRL runs give two rows: ``ac-gan-irl`` (pi_k) and ``generator-only`` (the
generator's actor, from the same run).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

from acganirl.bench import aggregate
from acganirl.bench.runner import ERROR, Job, read_record
from acganirl.bench.runspec import RunSpec

RUN_FIELDS = ["env", "setting", "row", "algo", "seed", "status", "error", "attempts", "budget", "expert_return",
              "reached", "interactions_to_expert", "interactions_to_expert_irl_phase", "metric1", "metric1_irl_phase",
              "final_return", "best_return", "interactions_total", "interactions_generator", "interactions_virtual",
              "interactions_irl", "wall_time_s", "attempts_wall_time_s", "peak_rss_mb", "key", "run_dir"]
ID_FIELDS = ["env", "setting", "row", "algo", "seed", "key"]


@dataclass
class Outcome:
    """One spec of a suite and what its run directory holds."""

    spec: RunSpec
    path: Path
    status: str
    summary: dict | None = None
    error: str | None = None
    attempts: list[dict] = field(default_factory=list)
    evaluations: list[dict] = field(default_factory=list)
    """Rows of the run's ``metrics.csv`` (every evaluation of every phase)."""

    def phase_evaluations(self, phase: str) -> list[tuple[float, float]]:
        return [(float(r["interactions"]), float(r["eval_return_mean"]))
                for r in self.evaluations if r["phase"] == phase]

    def losses(self, phase: str) -> list[dict]:
        return read_csv(self.path / phase / "losses.csv")


def read_csv(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def load_outcomes(jobs: list[Job]) -> list[Outcome]:
    outcomes = []
    for job in jobs:
        attempts = read_record(job.path).get("attempts", [])
        summary_file = job.path / "summary.json"
        for spec in job.specs:
            if summary_file.is_file() and (job.path / "metrics.csv").is_file():
                outcomes.append(Outcome(spec, job.path, "finished", json.loads(summary_file.read_text()),
                                        attempts=attempts, evaluations=read_csv(job.path / "metrics.csv")))
            elif (job.path / ERROR).is_file():
                error = json.loads((job.path / ERROR).read_text())["error"]
                outcomes.append(Outcome(spec, job.path, "failed", error=error, attempts=attempts))
            else:
                outcomes.append(Outcome(spec, job.path, "not run", attempts=attempts))
    return outcomes


def rows_of(outcome: Outcome) -> list[str]:
    return ["ac-gan-irl", "generator-only"] if outcome.spec.algo == "ac-gan-irl" else [outcome.spec.algo]


def phase_of(row: str) -> str:
    """The ``metrics.csv`` phase whose evaluations are the row's policy."""
    return {"generator-only": "generator", "bc": "bc"}.get(row, "irl")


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
            rows.append(out)
    return rows


def summary_cells(summary: dict, row: str) -> dict:
    _, key = aggregate.row_source(row)
    part = summary[key]
    n = summary["interactions"]
    cells = {"budget": aggregate.unreached_budget(summary, key), "expert_return": summary["expert_return"],
             "reached": part["reached_expert"], "interactions_to_expert": part.get("interactions_to_expert"),
             "metric1": aggregate.metric1_entered(summary, key)[0], "final_return": part["final_return"],
             "best_return": part["best_return"], "interactions_total": n["total"],
             "interactions_generator": n.get("generator", 0), "interactions_virtual": n.get("virtual", 0),
             "interactions_irl": n.get("irl", 0), "wall_time_s": summary["wall_time_s"]}
    if row in aggregate.IRL_ROWS:
        cells["interactions_to_expert_irl_phase"] = part.get("interactions_to_expert_irl_phase")
        cells["metric1_irl_phase"] = aggregate.metric1_entered(summary, key, irl_phase=True)[0]
    return {k: ("" if v is None else v) for k, v in cells.items()}


def evaluation_rows(outcomes: list[Outcome]) -> list[dict]:
    """Every evaluation of every finished run, with the report row its phase belongs to."""
    rows = []
    for o in outcomes:
        for r in o.evaluations:
            row = "generator-only" if r["phase"] == "generator" else o.spec.algo
            rows.append({**_ids(o, row), "phase": r["phase"], **{k: v for k, v in r.items() if k != "phase"}})
    return rows


def loss_rows(outcomes: list[Outcome]) -> list[dict]:
    """Every update call's losses (per phase ``losses.csv``) of every finished run."""
    rows = []
    for o in outcomes:
        if o.status != "finished":
            continue
        for phase in ("generator", "irl"):
            row = "generator-only" if phase == "generator" else o.spec.algo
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
