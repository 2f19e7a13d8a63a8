"""The retrain stage's section of a suite's report: how far a fresh policy gets on each run's frozen r_phi.

One table per retrain stage, one line per retrain job (:mod:`acganirl.bench.retrain_stage`): its status, its final
and best true-reward returns (final: the mean of its last
:data:`~acganirl.normalise.LAST_EVALUATIONS` evaluations, as the normalised section's), both
normalised where the task's R_random is known, beside the final of the run's own pi_k on the same reward; and the
retrain's reward check (``reward_check.json``): r_phi per step on its latest
transitions against the demonstrations', and whether r_phi overrates what the retrain found.

::

    OUT/retrains.csv   one line per retrain: these cells and the raw returns
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from acganirl.algorithms import IRL_PHASE
from acganirl.bench.normalised_section import curve_scores, random_returns
from acganirl.bench.records import Outcome, read_csv, write_csv
from acganirl.bench.retrain_stage import RetrainJob
from acganirl.bench.suites import Retrain, Suite
from acganirl.normalise import LAST_EVALUATIONS
from acganirl.retrain_record import OVERRATED_MARGIN, overrates
from acganirl.run_files import BENCH_ERROR, METRICS, RESULT, REWARD_CHECK
from acganirl.tables import markdown_table

WHOSE = {"policy": "the run's pi_k settings", "generator": "the run's AC generator settings",
         "expert": "the env's expert recipe (what learns it from scratch on the true reward)"}
FIELDS = ["env", "setting", "algo", "seed", "retrain_seed", "learner", "demo_share", "status", "error", "budget",
          "interactions", "final_return", "best_return", "final", "best", "run_final", "r_phi_retrain",
          "r_phi_demonstrations", "true_reward_retrain", "true_reward_demonstrations", "overrated", "wall_time_s",
          "retrain_dir"]


def retrain_rows(retrains: list[RetrainJob], outcomes: list[Outcome]) -> list[dict]:
    """One row per retrain job (module docstring)."""
    runs = {o.path: o for o in outcomes}
    randoms, _ = random_returns(sorted({j.specs[0].env_id for j in retrains}))
    rows = []
    for job in retrains:
        spec, run = job.specs[0], runs.get(job.path.parent)
        status = job.status
        row = {"env": spec.env_id, "setting": spec.setting, "algo": spec.algo, "seed": spec.seed,
               "retrain_seed": job.stage.seed, "learner": job.stage.learner, "demo_share": job.stage.demo_share,
               "status": status, "budget": job.stage.steps, "retrain_dir": str(job.path)}
        if status == "failed":
            row["error"] = _read_json(job.path / BENCH_ERROR).get("error", "(error.json unreadable)")
        returns = [(float(r["interactions"]), float(r["eval_return_mean"])) for r in read_csv(job.path / METRICS)]
        random = randoms.get(spec.env_id)
        expert = run.summary.expert_return if run is not None and run.summary is not None else None
        if returns:
            values = np.array([v for _, v in returns])
            row.update(interactions=int(returns[-1][0]), final_return=float(values[-LAST_EVALUATIONS:].mean()),
                       best_return=float(values.max()))
            if random is not None and expert is not None:
                scores = curve_scores(returns, random, expert)
                row.update(final=scores.final, best=scores.best)
        own = run.phase_evaluations(IRL_PHASE) if run is not None else []
        if own and random is not None and expert is not None:
            row["run_final"] = curve_scores(own, random, expert).final
        row.update(_check_cells(job.path / REWARD_CHECK))
        result = _read_json(job.path / RESULT)
        row.update({k: result[k] for k in ("budget", "wall_time_s") if k in result})  # a larger budget made before
        rows.append(row)
    return rows


def retrain_section(suite: Suite, retrains: list[RetrainJob], outcomes: list[Outcome], out: Path) -> str:
    """The section's Markdown, one table per stage of ``suite.retrains``; writes ``OUT/retrains.csv``. Empty for a
    suite without a retrain stage."""
    if not suite.retrains:
        return ""
    rows = retrain_rows(retrains, outcomes)
    write_csv(out / "retrains.csv", rows, FIELDS)
    lines = ["## The learned reward, retrained from scratch", "",
             "Each selected finished run's r_phi, frozen, trained on by a fresh policy (`acganirl retrain`), once per "
             "stage below, each stage in its own folder of the run; one made before with a larger budget counts at "
             f"its own. Final: the mean of its last {LAST_EVALUATIONS} true-reward evaluations; normalised, "
             "(R - R_random) / (R_expert - R_random), where the task's R_random is known; the run's pi_k: its own "
             "final on the same scale. r_phi per step: on the retrain's latest transitions / on the demonstrations; "
             "overrated: r_phi pays what the retrain found more than the demonstrations for less true reward (by more "
             f"than {OVERRATED_MARGIN:.0%} of theirs). `retrains.csv` has every cell."]
    for stage in suite.retrains:
        lines += ["", *_stage_lines(stage, [row for job, row in zip(retrains, rows) if job.stage == stage])]
    return "\n".join(lines)


def _stage_lines(r: Retrain, rows: list[dict]) -> list[str]:
    which = ""
    if r.algos or r.envs or r.settings:
        which = " (" + "; ".join(x for x in (r.algos and f"algorithms {', '.join(r.algos)}",
                                            r.envs and f"envs {', '.join(r.envs)}",
                                            r.settings and f"settings {', '.join(r.settings)}") if x) + ")"
    share_flag = f" --demo-share {r.demo_share:g}" if r.demo_share else ""
    share_words = f", {r.demo_share:g} of every policy batch from the run's training demonstrations" if r.demo_share else ""
    lines = [f"### `{r.folder}`: {WHOSE[r.learner]}{share_words}", "",
             f"Each finished run's{which} reward, by a fresh policy with {WHOSE[r.learner]} and seed {r.seed}, for "
             f"{r.steps:,} interactions (`acganirl retrain RUN --steps {r.steps} --seed {r.seed}"
             f"{'' if r.learner == 'policy' else f' --learner {r.learner}'}{share_flag}`{share_words}; its folder is "
             f"the run's `{r.folder}`)."]
    if not rows:
        return lines + ["", "No run of an algorithm that learns a reward has finished yet."]
    table = [[x["env"], x["setting"], x["algo"], x["seed"], _status(x), _cell(x.get("final_return"), ".1f"),
              _cell(x.get("best_return"), ".1f"), _cell(x.get("final"), ".2f"), _cell(x.get("best"), ".2f"),
              _cell(x.get("run_final"), ".2f"), _rphi_cell(x), _cell(x.get("overrated"))] for x in rows]
    return lines + ["", markdown_table(table, ["env", "setting", "algo", "seed", "status", "final return",
                                               "best return", "final (normalised)", "best (normalised)",
                                               "the run's pi_k, final", "r_phi per step: retrain / demonstrations",
                                               "overrated"])]


def _check_cells(path: Path) -> dict:
    check = _read_json(path)
    try:
        mine, demo = check["retrain_latest"], check["demonstrations"]
        return {"r_phi_retrain": mine["r_phi"], "r_phi_demonstrations": demo["r_phi"],
                "true_reward_retrain": mine["true_reward"], "true_reward_demonstrations": demo["true_reward"],
                "overrated": overrates(demo, mine)}  # from the numbers: files written before the margin agree
    except (KeyError, TypeError):  # no check (skipped, not written yet, or unreadable)
        return {}


def _read_json(path: Path) -> dict:
    """A retrain's JSON file, or {} where it is missing or unreadable: one bad file never stops the report."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _status(row: dict) -> str:
    if row["status"] == "finished" and row.get("interactions"):
        return f"finished, {row['interactions']:,}"
    if row["status"] == "failed":
        return f"failed: {row.get('error', '')}"
    return f"{row['status']}, at {row['interactions']:,}" if row.get("interactions") else row["status"]


def _rphi_cell(row: dict) -> str:
    if row.get("r_phi_retrain") is None:
        return "-"
    return f"{row['r_phi_retrain']:.2f} / {row['r_phi_demonstrations']:.2f}"


def _cell(value, fmt: str = "") -> str:
    if value is None or value == "":
        return "-"
    return "yes" if value is True else "no" if value is False else format(value, fmt)
