"""A suite's results directory: ``report.md`` with its figures, and the tidy CSVs behind it.

::

    OUT/
      report.md          per-env tables (the paper's Tables 2-4), Table 6, Table 5, Figure 3, virtual sample
                         quality, failures, every run
      runs.csv           one row per (run, report row): status, error, metric 1, returns, wall time, peak memory
      evaluations.csv    every evaluation of every run (true-reward returns and the losses at that point)
      losses.csv         every update call's losses of every run
      suite.json         the suite as data
      figures/*.png
      sample_quality.csv, sample-quality/ENV[-SETTING]/   D_vir against held-out demonstrations
                         (:mod:`acganirl.bench.sample_quality_section`)
      normalised.csv, normalised_aggregate.csv   a suite with ``normalised`` (few-demo): normalised scores
                         and their IQMs over tasks (:mod:`acganirl.bench.normalised_section`)
      retrains.csv       a suite with retrain stages: each run's reward retrained from scratch, per stage
                         (:mod:`acganirl.bench.retrain_section`)
      runs/              a link to each run's directory in the store

Which sections a suite gets follows from its settings: the learning-rate section (Table 5,
Figure 3 middle and right) over the settings that include AC-GAN-IRL, when there are two or
more, and a comparison (Tables 2-4 and 6, Figure 3 left) for every other setting and every
setting shared by more than one algorithm.
Definitions of every number: :mod:`acganirl.bench.aggregate`.
"""

from __future__ import annotations

import datetime as dt
import json
import os
from pathlib import Path

import numpy as np

from acganirl.algorithms import AC_GAN_IRL, GENERATOR, GENERATOR_ALGOS, IRL_ALGOS
from acganirl.bench import aggregate
from acganirl.bench.figures import plot_losses, plot_returns
from acganirl.bench.records import (ID_FIELDS, RUN_FIELDS, Outcome, evaluation_rows, loss_rows, phase_of, run_rows,
                                    write_csv)
from acganirl.bench.normalised_section import normalised_section
from acganirl.bench.retrain_section import retrain_section
from acganirl.bench.retrain_stage import RetrainJob
from acganirl.bench.sample_quality_section import sample_quality_section
from acganirl.bench.suites import Suite, suite_to_dict
from acganirl.tables import markdown_table

BASELINES = tuple(a for a in IRL_ALGOS if a != AC_GAN_IRL.name)
"""Table 6 sets AC-GAN-IRL against the other IRL algorithms."""

DEFINITIONS = """Metric 1: interactions (the run's counter, every phase) at the first evaluation of the row's policy
that reaches the expert's return (the training demonstrations' mean); a run that never does is entered at its budget and
counted as unreached. "IRL phase alone" counts from the start of the MaxEnt IRL phase. Metric 2 at a budget: the
evaluation return of the row's policy at its latest evaluation at or before that many interactions ("-": the row's
policy had no evaluation yet; AC-GAN-IRL's pi_k starts after its generator and D_vir). Spreads are the std over seeds.
Reduction: 1 - mean(AC-GAN-IRL's metric 1) / mean(the baseline's), with a 95% percentile bootstrap interval over
seeds ({samples} resamples); unreached runs enter at their budget, which understates the interactions they would have
needed. Convergence: interactions until the generator's return first reaches {converged:.0%} of the way from its
first evaluation to its final return (the mean of the evaluations in the last {last:.0%} of its phase); stability: the
std of a loss over the update calls in the last {last:.0%} of the phase (at least its last {calls})."""


def write_report(suite: Suite, outcomes: list[Outcome], out: Path, notes: list[str],
                 retrains: list[RetrainJob]) -> Path:
    """Write the results directory ``out`` (module docstring); the path of its ``report.md``. ``retrains``: the
    suite's retrain jobs of every stage (:func:`.retrain_stage.stage_jobs`; none for a suite without a stage)."""
    out.mkdir(parents=True, exist_ok=True)
    link_runs(outcomes, out / "runs")
    (out / "suite.json").write_text(json.dumps(suite_to_dict(suite), indent=2) + "\n")
    runs = run_rows(outcomes)
    write_csv(out / "runs.csv", runs, RUN_FIELDS)
    write_csv(out / "evaluations.csv", evaluation_rows(outcomes), [*ID_FIELDS, "phase"])
    write_csv(out / "losses.csv", loss_rows(outcomes), [*ID_FIELDS, "phase"])
    parts = [header(suite, outcomes, notes)]
    lr, comparison = section_settings(suite)
    for env_id in suite.envs:
        for setting in comparison:
            parts.append(comparison_section(suite, env_id, setting, _select(outcomes, env_id, setting), out))
    if comparison:
        parts.append(reduction_section(suite, outcomes, comparison))
    if lr:
        parts.append(learning_rate_section(suite, outcomes, lr, out))
    if suite.normalised:
        parts.append(normalised_section(suite, outcomes, out))
    parts.append(retrain_section(suite, list(retrains), outcomes, out))
    samples = sample_quality_section(suite, outcomes, out)
    parts.append(samples.text)
    parts.append(failures_section(outcomes))
    parts.append(runs_section(runs, out))
    if samples.text:
        parts.append(f"---\n\nThe virtual-sample-quality section took {samples.seconds:.0f} s "
                     f"({samples.runs} runs measured).")
    path = out / "report.md"
    path.write_text("\n\n".join(p for p in parts if p) + "\n")
    return path


def section_settings(suite: Suite) -> tuple[list[str], list[str]]:
    """(settings of the learning-rate section, settings with a comparison section; module docstring)."""
    with_generator = [s.name for s in suite.settings
                      if any(a in suite.algos and s.applies_to(a) for a in GENERATOR_ALGOS)]
    lr = with_generator if len(with_generator) >= 2 else []
    comparison = [s.name for s in suite.settings
                  if sum(s.applies_to(a) for a in suite.algos) > 1 or s.name not in lr]
    return lr, comparison


def _select(outcomes, env_id: str, setting: str, algo: str | None = None) -> list[Outcome]:
    return [o for o in outcomes if o.spec.env_id == env_id and o.spec.setting == setting
            and (algo is None or o.spec.algo == algo)]


def link_runs(outcomes: list[Outcome], folder: Path) -> None:
    """``OUT/runs/<name>``: a relative link to each run's directory in the store."""
    folder.mkdir(parents=True, exist_ok=True)
    for o in outcomes:
        link = folder / o.path.name
        if link.is_symlink() or link.exists():
            if link.resolve() == o.path.resolve():
                continue
            link.unlink()
        os.symlink(os.path.relpath(o.path.resolve(), folder.resolve()), link, target_is_directory=True)


def header(suite: Suite, outcomes: list[Outcome], notes) -> str:
    status = {s: sum(o.status == s for o in outcomes) for s in ("finished", "failed", "not run")}
    budgets = []
    for env_id in suite.envs:
        specs = [o.spec for o in outcomes if o.spec.env_id == env_id]
        if not specs:  # every setting leaves this env out
            continue
        done = [o.summary for o in outcomes if o.spec.env_id == env_id and o.summary is not None]
        first = next((s.config for s in specs if s.algo in GENERATOR_ALGOS), specs[0].config)
        expert = f"{done[0].expert_return:.1f}" if done else "-"
        budgets.append([env_id, f"{first.total_steps:,}", f"{first.generator_steps:,}", f"{first.virtual_steps:,}",
                        expert])
    lines = [f"# Benchmark report: suite `{suite.name}`", "", suite.description, "",
             f"Preset `{suite.preset}`; seeds {', '.join(map(str, suite.seeds))}; settings "
             f"{', '.join(f'`{s.name}`' for s in suite.settings)}. Runs: {status['finished']} finished, "
             f"{status['failed']} failed, {status['not run']} not run. Written "
             f"{dt.datetime.now(dt.timezone.utc).isoformat(timespec='seconds')}.", *notes, "",
             markdown_table(budgets, ["env", "budget (interactions, all phases)", "AC-GAN-IRL generator",
                                      "D_vir (transitions)", "expert return (metric 1 target)"]),
             "", DEFINITIONS.format(samples=aggregate.BOOTSTRAP_SAMPLES, converged=aggregate.CONVERGED_SHARE,
                                    last=aggregate.LAST_SHARE, calls=aggregate.MIN_STABILITY_CALLS).replace("\n", " ")]
    return "\n".join(lines)


# --- Tables 2-4 and Figure 3 left ----------------------------------------------------------------
def comparison_section(suite: Suite, env_id: str, setting: str, outcomes: list[Outcome], out: Path) -> str:
    if not outcomes:
        return ""
    budget = outcomes[0].spec.config.total_steps
    at = [round(f * budget) for f in suite.metric2_at]
    header_cells = ["row", "metric 1: interactions to expert", "IRL phase alone", "reached",
                    *[f"metric 2 at {x:,}" for x in at], "wall min", "peak MB", "failed or not run"]
    table, curves = [], {}
    for row in aggregate.ROWS:
        algo, key = aggregate.row_source(row)
        runs = [o for o in outcomes if o.spec.algo == algo]
        if not runs:
            continue
        done = [o for o in runs if o.summary is not None]
        curves[row] = [o.phase_evaluations(phase_of(row)) for o in done]
        summaries = [o.summary for o in done]
        m1, reached, _, wall = aggregate.row_cells(summaries, key) if done else ("-",) * 4
        irl = aggregate.row_cells(summaries, key, irl_phase=True)[0] if done and row in aggregate.IRL_ROWS else "-"
        metric2 = [_metric2_cell(curves[row], x, len(runs)) for x in at]
        peaks = [max(a["peak_rss_mb"] for a in o.attempts if a.get("peak_rss_mb")) for o in done
                 if any(a.get("peak_rss_mb") for a in o.attempts)]
        if key != "policy":  # another row's run: its cost is that row's
            wall, peaks = "-", []
        table.append([row, m1, irl, reached, *metric2, wall, f"{max(peaks):.0f}" if peaks else "-",
                      _failed_cell(runs)])
    expert = next((o.summary.expert_return for o in outcomes if o.summary), None)
    starts = [o.summary.irl_start for o in outcomes if o.summary and o.spec.algo in GENERATOR_ALGOS]
    title = f"## {env_id}, setting `{setting}`"
    caption = (f"Budget {budget:,} interactions per run; expert return {expert:.1f}." if expert is not None
               else f"Budget {budget:,} interactions per run.")
    parts = [title, "", caption, "", markdown_table(table, header_cells)]
    if any(c for runs in curves.values() for c in runs):
        figure = out / "figures" / f"returns-{_slug(env_id)}-{_slug(setting)}.png"
        title = f"{env_id} ({setting})\nmean over seeds, 2.5-97.5% bootstrap band of the mean"
        plot_returns(curves, figure, title, expert, float(np.mean(starts)) if starts else None)
        parts += ["", f"![Figure 3 left, {env_id}](figures/{figure.name})"]
    return "\n".join(parts)


def _metric2_cell(curves: list[list[tuple[float, float]]], x: float, n_runs: int) -> str:
    values = [v for v in (aggregate.return_at(c, x) for c in curves) if v is not None]
    if not values:
        return "-"
    return aggregate.mean_std(values) + (f" ({len(values)} of {n_runs})" if len(values) < n_runs else "")


def _failed_cell(runs: list[Outcome]) -> str:
    bad = [o for o in runs if o.summary is None]
    if not bad:
        return "-"
    return "; ".join(f"s{o.spec.seed}: {o.error or 'not run'}"[:160] for o in bad)


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-." else "_" for c in text)


# --- Table 6 --------------------------------------------------------------------------------------
def reduction_section(suite: Suite, outcomes: list[Outcome], settings: list[str]) -> str:
    table = []
    for env_id in suite.envs:
        for setting in settings:
            ours = [o.summary for o in _select(outcomes, env_id, setting, AC_GAN_IRL.name) if o.summary]
            if not ours:
                continue
            for baseline in BASELINES:
                theirs = [o.summary for o in _select(outcomes, env_id, setting, baseline) if o.summary]
                if not theirs:
                    continue
                cells = [env_id, setting, baseline]
                for irl_phase in (False, True):
                    a = [aggregate.metric1_entered(s, "policy", irl_phase) for s in ours]
                    b = [aggregate.metric1_entered(s, "policy", irl_phase) for s in theirs]
                    if not any(reached for _, reached in a + b):
                        cells.append("neither reached the expert")
                        continue
                    censored = "" if all(reached for _, reached in a + b) else " *"
                    reduction = aggregate.relative_reduction([m for m, _ in a], [m for m, _ in b])
                    cells.append(_reduction_text(*reduction) + censored)
                reached = lambda ss: f"{sum(s.policy.reached_expert for s in ss)}/{len(ss)}"  # noqa: E731
                table.append([*cells, reached(ours), reached(theirs)])
    if not table:
        return ""
    header_cells = ["env", "setting", "baseline", "reduction in total interactions [95% CI]",
                    "reduction in IRL-phase interactions [95% CI]", "AC-GAN-IRL reached", "baseline reached"]
    return "\n".join(["## Table 6: AC-GAN-IRL's reduction in interactions to the expert", "",
                      "Positive: AC-GAN-IRL needs fewer interactions (metric 1) than the baseline; the total includes "
                      "its generator's and D_vir's interactions. *: some runs did not reach the expert and are entered "
                      "at their budget.", "", markdown_table(table, header_cells)])


def _reduction_text(point: float, lo: float | None, hi: float | None) -> str:
    interval = f" [{lo:+.0%}, {hi:+.0%}]" if lo is not None else " (one seed: no interval)"
    return f"{point:+.0%}{interval}"


# --- Table 5 and Figure 3 middle and right ---------------------------------------------------------
def learning_rate_section(suite: Suite, outcomes: list[Outcome], settings: list[str], out: Path) -> str:
    table, figures = [], []
    for env_id in suite.envs:
        panels = {"return": {}, "actor loss": {}, "critic loss": {}}
        for setting in settings:
            runs = _select(outcomes, env_id, setting, AC_GAN_IRL.name)
            if not runs:  # the setting does not apply to this env
                continue
            done = [o for o in runs if o.summary is not None]
            converged, finals, actor, critic = [], [], [], []
            for o in done:
                end = float(o.summary.interactions(GENERATOR))
                evaluations = o.phase_evaluations(GENERATOR)
                losses = o.losses(GENERATOR)
                actor_curve = [(float(r["interactions"]), float(r["actor_loss"])) for r in losses]
                critic_curve = [(float(r["interactions"]), float(r["critic_loss"])) for r in losses]
                panels["return"].setdefault(setting, []).append(evaluations)
                panels["actor loss"].setdefault(setting, []).append(actor_curve)
                panels["critic loss"].setdefault(setting, []).append(critic_curve)
                if evaluations:
                    converged.append(aggregate.convergence(evaluations, 0.0, end))
                    finals.append(aggregate.final_return(evaluations, 0.0, end))
                actor.append(aggregate.stability(actor_curve, 0.0, end))
                critic.append(aggregate.stability(critic_curve, 0.0, end))
            gained = [c for c in converged if c is not None]
            convergence = aggregate.mean_std(gained) if gained else "-"
            if len(gained) < len(converged):
                convergence += f" ({len(converged) - len(gained)} of {len(converged)} without gain)"
            pik = f"{sum(o.summary.policy.reached_expert for o in done)}/{len(done)}" if done else "-"
            table.append([env_id, setting, f"{len(done)}/{len(runs)}", convergence,
                          aggregate.mean_std(finals) if finals else "-", _std_cell(actor), _std_cell(critic), pik,
                          _failed_cell(runs)])
        if any(panels["return"].values()):
            figure = out / "figures" / f"losses-{_slug(env_id)}.png"
            plot_losses(panels, figure,
                        f"{env_id}: AC-GAN-IRL's generator per setting (mean over seeds, 2.5-97.5% bootstrap band)")
            figures.append(f"![Figure 3 middle and right, {env_id}](figures/{figure.name})")
    header_cells = ["env", "setting", "finished", "convergence: interactions to 90% of final return",
                    "generator's final return", "stability: actor loss std", "stability: critic loss std",
                    "pi_k reached expert", "failed or not run"]
    return "\n".join(["## Table 5: AC-GAN-IRL's generator per setting (the lr suite: per learning rate)", "",
                      "Convergence and final return are the generator's actor's, evaluated on the true reward during "
                      "its adversarial phase; the losses are its actor's (-Q) and critic's (eq. 12) per update call.",
                      "",
                      markdown_table(table, header_cells), "", *figures])


def _std_cell(values) -> str:
    values = [v for v in values if v is not None]
    return f"{np.mean(values):.3g} +- {np.std(values):.2g}" if values else "-"


# --- failures and every run ------------------------------------------------------------------------
def failures_section(outcomes: list[Outcome]) -> str:
    bad = [o for o in outcomes if o.status != "finished"]
    if not bad:
        return "## Failed runs\n\nNone."
    rows = [[o.spec.label, o.status, len(o.attempts), o.error or "-", o.path] for o in bad]
    return "\n".join(["## Failed runs", "", "Each is in the tables above with its error; `error.json` in its run "
                      "directory has the traceback, `bench.json` every attempt. Running the suite again retries it, "
                      "resuming from its checkpoints.", "",
                      markdown_table(rows, ["run", "status", "attempts", "error", "run directory"])])


def runs_section(runs: list[dict], out: Path) -> str:
    rows = []
    for r in runs:
        if r["status"] == "finished":
            m1 = f"{r['interactions_to_expert']:,}" if r["reached"] else f"not reached (entered at {r['budget']:,})"
            final = f"{r['final_return']:.1f}"
        else:
            m1, final = r["status"], "-"
        wall = f"{r['wall_time_s']:.0f}" if r.get("wall_time_s") not in ("", None) else "-"
        to_expert = f"{r['wall_s_to_expert']:.0f}" if r.get("wall_s_to_expert") not in ("", None) else "-"
        peak = f"{r['peak_rss_mb']:.0f}" if r["peak_rss_mb"] != "" else "-"
        rows.append([r["env"], r["setting"], r["row"], r["seed"], m1, to_expert, final, wall, peak, r["attempts"],
                     f"runs/{Path(r['run_dir']).name}"])
    return "\n".join(["## Every run", "", "`runs.csv` has these and more columns; wall time is the run's own "
                      "(all its attempts); wall s to expert is the run's clock, every phase and evaluation before "
                      "it included, at the evaluation that gave metric 1 (BC: its whole run; \"-\": not reached); "
                      "peak memory is the largest resident set of an attempt's process (\"-\": made outside "
                      "bench).", "",
                      markdown_table(rows, ["env", "setting", "row", "seed", "metric 1", "wall s to expert",
                                            "final return", "wall s", "peak MB", "attempts", "run directory"])])
