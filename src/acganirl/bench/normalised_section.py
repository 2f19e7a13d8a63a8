"""The few-demo protocol's section: normalised returns per run, and their interquartile mean over tasks.

* The **normalised return** of an evaluation is (R - R_random) / (R_expert - R_random)
  (:func:`~acganirl.normalise.normalised_return`): R_random is the uniform-random policy's return on the
  task (the manifest's), R_expert the run's expert return (``summary.json``); 0 is the random policy, 1 the
  expert. R / R_expert, IQ-Learn's normalisation, is given beside the final score.
* A row's **curve** is every evaluation of the policy a user of the row has, over every phase
  (:func:`row_curve`): AC-GAN-IRL's is its generator's actor's evaluations, then pi_k's.
* **Final**: the mean normalised return of the curve's last :data:`LAST_EVALUATIONS` evaluations (all of
  them when it has fewer); **best**: its largest; **area**: its trapezoidal integral over interactions from
  the first evaluation to the last, divided by that span (one evaluation: its value); **interactions to
  0.9**: the run's counter at the first evaluation reaching :data:`THRESHOLD`. Unlike metric 1 this counts
  the generator's evaluations in AC-GAN-IRL's row. Its median over seeds ranks a run that never reached
  0.9 above every count.
* Over the tasks of a setting, per row: the **IQM** (the mean of the middle 50% of the final scores of
  every run on every task, rliable's ``aggregate_iqm``) and the **mean** (over tasks of each task's mean),
  with 95% **stratified bootstrap** intervals: each task's runs resampled with replacement,
  :data:`BOOTSTRAP_REPS` times from :data:`BOOTSTRAP_SEED`, percentile intervals (rliable's
  ``get_interval_estimates``). rliable needs as many runs on every task: the seeds finished on every
  task of the row enter; a task without a finished run is left out.

::

    OUT/
      normalised.csv                   one line per finished run and row: its scores, R_random and R_expert
      normalised_aggregate.csv         per setting, row and aggregate: point, interval, runs per task, tasks
      figures/normalised-SETTING.png   per env each row's mean normalised curve and min-max band; the IQMs
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from rliable import library as rly, metrics  # noqa: E402

from acganirl.algorithms import ROW_ALGORITHM, algorithm  # noqa: E402
from acganirl.bench.aggregate import ROWS  # noqa: E402
from acganirl.bench.figures import ROW_STYLE, _save  # noqa: E402
from acganirl.bench.records import Outcome, phase_of, rows_of, write_csv  # noqa: E402
from acganirl.bench.suites import Suite  # noqa: E402
from acganirl.errors import UserError  # noqa: E402
from acganirl.normalise import LAST_EVALUATIONS, expert_ratio, normalised_return, random_return  # noqa: E402
from acganirl.plots import interactions_axis, n_seeds  # noqa: E402
from acganirl.tables import markdown_table  # noqa: E402

THRESHOLD = 0.9
BOOTSTRAP_REPS = 2_000
BOOTSTRAP_SEED = 0
"""Seed of numpy's global RNG for each row's bootstrap (rliable draws from it); its state is restored after."""
CONFIDENCE = 0.95
AGGREGATES = {"IQM": metrics.aggregate_iqm, "mean": metrics.aggregate_mean}
TITLE = "Normalised returns (few-demo protocol)"
RUN_FIELDS = ["env", "setting", "row", "algo", "seed", "final", "final_expert_ratio", "area", "best",
              "interactions_to_90", "random_return", "expert_return"]
AGGREGATE_FIELDS = ["setting", "row", "metric", "point", "ci_low", "ci_high", "runs_per_task", "tasks"]
TABLE_HEADER = ["row", "runs finished", "final (normalised)", "final (R / R_expert)", "area", "best",
                "interactions to 0.9", "final per seed"]
READING = (f"Normalised return: (R - R_random) / (R_expert - R_random), 0 the uniform-random policy, 1 the expert. "
           f"Final: the mean of a row's last {LAST_EVALUATIONS} evaluations; area: the mean of its curve over "
           f"interactions from its first evaluation to its last; best: its best evaluation; interactions to "
           f"{THRESHOLD:g}: the run's counter at its first evaluation reaching {THRESHOLD:g}, the median over seeds "
           f"(a run that never reached it ranked above every count). AC-GAN-IRL's curve is its generator's actor "
           f"until the IRL phase, then pi_k. Spreads are the std over seeds. Over tasks: the interquartile mean "
           f"(IQM) and the mean of the final scores, with {CONFIDENCE:.0%} stratified bootstrap intervals "
           f"(rliable, {BOOTSTRAP_REPS:,} resamples of each task's runs).")


@dataclass(frozen=True)
class CurveScores:
    """One run's scores of a row (module docstring)."""

    final: float
    best: float
    area: float
    interactions_to_90: int | None
    final_expert_ratio: float


@dataclass(frozen=True)
class ScoredRun:
    """A finished run's row, its curve and scores."""

    outcome: Outcome
    row: str
    curve: list[tuple[float, float]]
    """(interactions, raw evaluation return)."""
    random_return: float
    scores: CurveScores

    @property
    def expert_return(self) -> float:
        return self.outcome.summary.expert_return

    def normalised_curve(self) -> list[tuple[float, float]]:
        values = normalised_return([r for _, r in self.curve], self.random_return, self.expert_return)
        return [(x, float(v)) for (x, _), v in zip(self.curve, values)]

    def csv_row(self) -> dict:
        s = self.outcome.spec
        return {"env": s.env_id, "setting": s.setting, "row": self.row, "algo": s.algo, "seed": s.seed,
                "final": self.scores.final, "final_expert_ratio": self.scores.final_expert_ratio,
                "area": self.scores.area, "best": self.scores.best,
                "interactions_to_90": "" if self.scores.interactions_to_90 is None else self.scores.interactions_to_90,
                "random_return": self.random_return, "expert_return": self.expert_return}


@dataclass(frozen=True)
class Aggregate:
    """A row's final scores over the tasks of a setting."""

    row: str
    tasks: tuple[str, ...]
    seeds: tuple[int, ...]
    """The seeds finished on every task: the runs per task that enter."""
    left_out: tuple[str, ...]
    """Tasks with runs of the row but none finished."""
    estimates: dict[str, tuple[float, float | None, float | None]]
    """Aggregate name -> (point, interval low, high); empty below two tasks or without a common seed; with one
    common seed the point alone (low and high None): resampling one run per task gives a zero-width interval."""


def curve_scores(points: list[tuple[float, float]], random_return: float, expert_return: float,
                 threshold: float = THRESHOLD, last: int = LAST_EVALUATIONS) -> CurveScores:
    """The scores of a curve of (interactions, raw evaluation return), in order (module docstring)."""
    if not points:
        raise ValueError("a curve needs at least one evaluation")
    x = np.array([p[0] for p in points], float)
    raw = np.array([p[1] for p in points], float)
    score = normalised_return(raw, random_return, expert_return)
    reached = np.flatnonzero(score >= threshold)
    return CurveScores(final=float(score[-last:].mean()), best=float(score.max()), area=_mean_over_span(x, score),
                       interactions_to_90=int(x[reached[0]]) if reached.size else None,
                       final_expert_ratio=float(expert_ratio(raw[-last:], expert_return).mean()))


def _mean_over_span(x: np.ndarray, y: np.ndarray) -> float:
    span = x[-1] - x[0]
    return float(np.trapezoid(y, x) / span) if span > 0 else float(y.mean())


def row_curve(outcome: Outcome, row: str) -> list[tuple[float, float]]:
    """(interactions, evaluation return) of the row's policy over every interaction of every phase.

    The algorithm's own row is the policy its run hands over at each moment, so it takes every phase's
    evaluations in order (AC-GAN-IRL: the generator's actor, then pi_k); a row read from another
    algorithm's run (generator-only) takes its own phase's.
    """
    algo = algorithm(outcome.spec.algo)
    phases = algo.phases if row == algo.rows[0].name else (phase_of(row),)
    return [point for phase in phases for point in outcome.phase_evaluations(phase)]


def normalised_section(suite: Suite, outcomes: list[Outcome], out: Path) -> str:
    """The section's Markdown ("" without a finished outcome) and its files under ``out`` (module docstring)."""
    finished = [o for o in outcomes if o.summary is not None]
    if not finished:
        return ""
    randoms, unmeasured = random_returns(dict.fromkeys(o.spec.env_id for o in finished))
    scored = score_runs(finished, randoms)
    write_csv(out / "normalised.csv", [s.csv_row() for s in scored], RUN_FIELDS)
    parts = [f"## {TITLE}", "", READING]
    if unmeasured:
        parts += ["", "Left out (no R_random): " + "; ".join(unmeasured.values())]
    tidy = []
    for setting in suite.settings:
        runs = [o for o in outcomes if o.spec.setting == setting.name]
        if runs:
            text, rows = setting_part(suite, setting.name, runs,
                                      [s for s in scored if s.outcome.spec.setting == setting.name], randoms, out)
            parts += ["", text]
            tidy += rows
    write_csv(out / "normalised_aggregate.csv", tidy, AGGREGATE_FIELDS)
    return "\n".join(parts)


def setting_part(suite: Suite, setting: str, runs: list[Outcome], scored: list[ScoredRun],
                 randoms: dict[str, float], out: Path) -> tuple[str, list[dict]]:
    """A setting's per-env tables, its aggregate over tasks and its figure; the aggregate's CSV rows."""
    envs = [e for e in suite.envs if any(o.spec.env_id == e for o in runs)]
    parts = [env_table(env_id, setting, [o for o in runs if o.spec.env_id == env_id],
                       [s for s in scored if s.outcome.spec.env_id == env_id], randoms.get(env_id))
             for env_id in envs]
    aggregates = [aggregate_row(row, envs, [o for o in runs if row in rows_of(o)], scored)
                  for row in ROWS if any(row in rows_of(o) for o in runs)]
    parts.append(aggregate_text(setting, aggregates))
    if scored:
        figure = plot_setting(setting, envs, scored, aggregates, out / "figures" / f"normalised-{_slug(setting)}.png")
        parts.append(f"![Normalised returns, {setting}](figures/{figure.name})")
    rows = [{"setting": setting, "row": a.row, "metric": metric, "point": point, "ci_low": low, "ci_high": high,
             "runs_per_task": len(a.seeds), "tasks": ";".join(a.tasks)}
            for a in aggregates for metric, (point, low, high) in a.estimates.items()]
    return "\n\n".join(parts), rows


def random_returns(envs) -> tuple[dict[str, float], dict[str, str]]:
    """(env -> R_random, env -> why it has none) of each env."""
    found, missing = {}, {}
    for env_id in envs:
        try:
            found[env_id] = random_return(env_id)
        except UserError as exc:
            missing[env_id] = str(exc)
    return found, missing


def score_runs(finished: list[Outcome], randoms: dict[str, float]) -> list[ScoredRun]:
    """Every row of every finished run on an env with R_random, that has an evaluation."""
    scored = []
    for o in finished:
        if o.spec.env_id not in randoms:
            continue
        for row in rows_of(o):
            curve = row_curve(o, row)
            if curve:
                scores = curve_scores(curve, randoms[o.spec.env_id], o.summary.expert_return)
                scored.append(ScoredRun(o, row, curve, randoms[o.spec.env_id], scores))
    return scored


# --- per env ---------------------------------------------------------------------------------------
def env_table(env_id: str, setting: str, runs: list[Outcome], scored: list[ScoredRun],
              random: float | None) -> str:
    table = []
    for row in ROWS:
        row_runs = [o for o in runs if row in rows_of(o)]
        if row_runs:
            table.append(row_cells(row, len(row_runs), [s for s in scored if s.row == row]))
    experts = sorted({s.expert_return for s in scored})
    caption = (f"R_random {random:.1f}" if random is not None else "R_random not recorded") + (
        f"; R_expert {' / '.join(f'{e:.1f}' for e in experts)}." if experts else ".")
    return "\n".join([f"### {env_id}, setting `{setting}`: normalised returns", "", caption, "",
                      markdown_table(table, TABLE_HEADER)])


def row_cells(row: str, n_runs: int, scored: list[ScoredRun]) -> list[str]:
    if not scored:
        return [row, f"0/{n_runs}", *["-"] * (len(TABLE_HEADER) - 2)]
    scores = [s.scores for s in scored]
    reached = [x for x in (c.interactions_to_90 for c in scores) if x is not None]
    return [row, f"{len(scored)}/{n_runs}", _mean_std([c.final for c in scores]),
            _mean_std([c.final_expert_ratio for c in scores]), _mean_std([c.area for c in scores]),
            _mean_std([c.best for c in scores]),
            f"{median_interactions([c.interactions_to_90 for c in scores])} ({len(reached)} of {len(scores)} reached)",
            ", ".join(f"s{s.outcome.spec.seed} {s.scores.final:.2f}" for s in scored)]


def median_interactions(values: list[int | None]) -> str:
    """The median over seeds, a run that never reached the threshold ranked above every count."""
    median = np.median([math.inf if v is None else v for v in values])
    return f"{median:,.0f}" if np.isfinite(median) else "median unreached"


def _mean_std(values) -> str:
    return f"{np.mean(values):.2f} ± {np.std(values):.2f}"


# --- over tasks ------------------------------------------------------------------------------------
def aggregate_row(row: str, envs: list[str], runs: list[Outcome], scored: list[ScoredRun]) -> Aggregate:
    """The row's IQM and mean over the setting's ``envs`` (``runs``: the setting's of the row; ``scored``: the
    setting's)."""
    finals = {(s.outcome.spec.env_id, s.outcome.spec.seed): s.scores.final for s in scored if s.row == row}
    with_runs = [e for e in envs if any(o.spec.env_id == e for o in runs)]
    tasks = tuple(e for e in with_runs if any(env == e for env, _ in finals))
    left_out = tuple(e for e in with_runs if e not in tasks)
    seeds = _common_seeds(finals, tasks)
    estimates = {}
    if len(tasks) >= 2 and seeds:
        scores = np.array([[finals[(e, seed)] for e in tasks] for seed in seeds])
        estimates = (interval_estimates(scores) if len(seeds) >= 2
                     else {name: (float(fn(scores)), None, None) for name, fn in AGGREGATES.items()})
    return Aggregate(row, tasks, seeds, left_out, estimates)


def _common_seeds(finals: dict[tuple[str, int], float], tasks: tuple[str, ...]) -> tuple[int, ...]:
    seeds = [{seed for env, seed in finals if env == task} for task in tasks]
    return tuple(sorted(set.intersection(*seeds))) if seeds else ()


def interval_estimates(scores: np.ndarray, reps: int = BOOTSTRAP_REPS) -> dict[str, tuple[float, float, float]]:
    """Each of :data:`AGGREGATES` of a (runs, tasks) score matrix and its stratified bootstrap interval."""
    def aggregates(x):
        return np.array([fn(x) for fn in AGGREGATES.values()])

    with _numpy_global_seed(BOOTSTRAP_SEED):
        points, intervals = rly.get_interval_estimates({"row": scores}, aggregates, reps=reps,
                                                       confidence_interval_size=CONFIDENCE)
    return {name: (float(points["row"][i]), float(intervals["row"][0, i]), float(intervals["row"][1, i]))
            for i, name in enumerate(AGGREGATES)}


@contextmanager
def _numpy_global_seed(seed: int):
    """numpy's global RNG seeded with ``seed``, its earlier state restored after (rliable's resampling
    draws from it and ignores ``random_state``)."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def aggregate_text(setting: str, aggregates: list[Aggregate]) -> str:
    table = [[a.row, *(_interval(a.estimates.get(name)) for name in AGGREGATES), _runs_cell(a),
              ", ".join(a.tasks) or "-", ", ".join(a.left_out) or "-"] for a in aggregates]
    header = ["row", *(f"{name} [{CONFIDENCE:.0%} CI]" for name in AGGREGATES), "runs per task", "tasks",
              "left out (no finished run)"]
    return "\n".join([f"### Over tasks, setting `{setting}`: final normalised return", "",
                      "Each row's final scores on the tasks where it has a finished run, the seeds finished on all "
                      "of them entering (runs per task); with fewer than two tasks, or no such seed, only the "
                      "per-task tables above.", "", markdown_table(table, header)])


def _interval(estimate: tuple[float, float | None, float | None] | None) -> str:
    if estimate is None:
        return "-"
    if estimate[1] is None:
        return f"{estimate[0]:.2f} (one seed: no interval)"
    return f"{estimate[0]:.2f} [{estimate[1]:.2f}, {estimate[2]:.2f}]"


def _runs_cell(a: Aggregate) -> str:
    if len(a.tasks) < 2:
        return f"per task only ({len(a.tasks)} task{'' if len(a.tasks) == 1 else 's'})"
    if not a.seeds:
        return "no seed finished on every task"
    return f"{len(a.seeds)} (seeds {', '.join(map(str, a.seeds))})"


# --- figure ----------------------------------------------------------------------------------------
def plot_setting(setting: str, envs: list[str], scored: list[ScoredRun], aggregates: list[Aggregate],
                 out: Path) -> Path:
    """One panel per env (each row's mean normalised curve over seeds, min-max band), then the rows' IQMs."""
    envs = [e for e in envs if any(s.outcome.spec.env_id == e for s in scored)]
    estimated = [a for a in aggregates if a.estimates]
    panels = len(envs) + bool(estimated)
    cols = min(3, panels)
    rows = math.ceil(panels / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.9 * rows), dpi=130, squeeze=False)
    axes = axes.ravel()
    for ax, env_id in zip(axes, envs):
        curves = {}
        for s in scored:
            if s.outcome.spec.env_id == env_id:
                curves.setdefault(s.row, []).append(s.normalised_curve())
        plot_env_panel(ax, env_id, curves)
    if estimated:
        plot_iqm_panel(axes[len(envs)], estimated)
    for ax in axes[panels:]:
        ax.set_visible(False)
    fig.suptitle(f"Normalised returns, setting {setting}", fontsize=11)
    return _save(fig, out)


def mean_min_max(curves: list[list[tuple[float, float]]]) -> tuple[np.ndarray, ...]:
    """(x, mean, min, max) over curves, each interpolated onto the union of their interactions within its range."""
    grid = np.array(sorted({x for c in curves for x, _ in c}), float)
    values = np.array([np.interp(grid, [x for x, _ in c], [y for _, y in c], left=np.nan, right=np.nan)
                       for c in curves])
    return grid, np.nanmean(values, axis=0), np.nanmin(values, axis=0), np.nanmax(values, axis=0)


def plot_env_panel(ax, env_id: str, curves: dict[str, list[list[tuple[float, float]]]]) -> None:
    for row, (colour, style, label) in ROW_STYLE.items():
        runs = curves.get(row)
        if not runs:
            continue
        name = f"{label}, {n_seeds(len(runs))}"
        if not ROW_ALGORITHM[row].interacts:  # one evaluation at no interactions: a level, not a curve
            levels = [c[-1][1] for c in runs]
            ax.axhline(np.mean(levels), color=colour, linestyle=style, linewidth=1.4, label=name)
            ax.axhspan(min(levels), max(levels), color=colour, alpha=0.12, linewidth=0)
            continue
        x, mean, low, high = mean_min_max(runs)
        ax.plot(x, mean, color=colour, linestyle=style, linewidth=1.4, label=name)
        ax.fill_between(x, low, high, color=colour, alpha=0.15, linewidth=0)
    ax.axhline(THRESHOLD, color="grey", linestyle="--", linewidth=0.9, label=f"{THRESHOLD:g}")
    ax.axhline(1.0, color="black", linestyle="--", linewidth=0.9, label="expert (1.0)")
    interactions_axis(ax)
    ax.set_ylabel("normalised return")
    ax.set_title(f"{env_id}: mean over seeds, min-max band", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="best", framealpha=0.85)


def plot_iqm_panel(ax, aggregates: list[Aggregate]) -> None:
    y = np.arange(len(aggregates))
    points = np.array([a.estimates["IQM"][0] for a in aggregates])
    ax.barh(y, points, color=[ROW_STYLE[a.row][0] for a in aggregates], alpha=0.8)
    for i, (a, p) in enumerate(zip(aggregates, points)):
        if a.estimates["IQM"][1] is not None:  # one seed: no interval to draw
            ax.errorbar(p, i, xerr=[[p - a.estimates["IQM"][1]], [a.estimates["IQM"][2] - p]], color="black", capsize=3)
    ax.set_yticks(y, [f"{a.row} ({len(a.seeds)}x{len(a.tasks)}{'' if len(a.seeds) >= 2 else ', no CI'})"
                      for a in aggregates], fontsize=7)
    ax.invert_yaxis()
    ax.axvline(THRESHOLD, color="grey", linestyle="--", linewidth=0.9)
    ax.axvline(1.0, color="black", linestyle="--", linewidth=0.9)
    ax.set_xlabel("IQM of the final normalised return")
    ax.set_title(f"over tasks (runs x tasks): IQM, {CONFIDENCE:.0%} stratified bootstrap CI", fontsize=9)
    ax.grid(alpha=0.3, axis="x")


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-." else "_" for c in text)
