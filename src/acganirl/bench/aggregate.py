"""Numbers over seeds: metric 1 and 2 per row, the relative reduction with its bootstrap interval,
convergence and stability of a learning run.

* **Metric 1** of a run is the interaction count (on the run's counter) at the first evaluation
  of the row's policy that reaches the expert's return; a run that never does is entered at its
  budget (the interactions it had: the whole run's, the IRL phase's for "IRL phase alone", the
  generator's for the generator-only row), and counted as unreached.
* **Metric 2 at a budget x** is the evaluation return of the row's policy at its latest
  evaluation at or before x interactions.
* **Relative reduction** of AC-GAN-IRL against a baseline: ``1 - mean(m1_ours) / mean(m1_theirs)``
  over seeds; its interval is the percentile bootstrap (:data:`BOOTSTRAP_SAMPLES` resamples of
  each algorithm's seeds, independently).
* **Convergence** of a learning curve: the interactions of the first evaluation reaching 90%
  (:data:`CONVERGED_SHARE`) of the way from the first evaluation's return to the final return,
  the mean over the evaluations of the last 20% (:data:`LAST_SHARE`) of the phase.
* **Stability** of a loss: its standard deviation over the update calls of the last 20% of the phase
  (at least its last 3 calls).

The five rows (:data:`acganirl.algorithms.ROWS`) are AC-GAN-IRL, GAN-IRL, IRL and behaviour cloning
(each its runs' sampling policy pi_k, or the cloned policy), and generator-only: the AC-GAN-IRL runs'
generator actor.
"""

from __future__ import annotations

import numpy as np

from acganirl.algorithms import GENERATOR, IRL_PHASE, ROW_ALGORITHM, ROWS as RESULT_ROWS, algorithm, result_row
from acganirl.summary import RunSummary

ROWS = tuple(row.name for row in RESULT_ROWS)
IRL_ROWS = tuple(row.name for row in RESULT_ROWS if row.in_irl_phase)
"""The rows whose policy is pi_k of an IRL phase: metric 1 is also counted from the phase's start."""
BOOTSTRAP_SAMPLES = 10_000
CONVERGED_SHARE = 0.9
LAST_SHARE = 0.2
MIN_STABILITY_CALLS = 3


def row_source(row: str) -> tuple[str, str]:
    """(algorithm whose runs give the row, part of ``summary.json``)."""
    return ROW_ALGORITHM[row].name, result_row(row).part


def unreached_budget(summary: RunSummary, key: str, irl_phase: bool = False) -> int:
    """What an unreached run is entered at for metric 1: the interactions it had."""
    if key != "policy":
        return summary.interactions(GENERATOR, missing=summary.budget)
    return summary.interactions(IRL_PHASE) if irl_phase else summary.budget


def metric1_entered(summary: RunSummary, key: str, irl_phase: bool = False) -> tuple[float, bool]:
    """(metric 1 as entered, reached) of one run; unreached runs entered at :func:`unreached_budget`."""
    part = getattr(summary, key)
    metric = part.interactions_to_expert_irl_phase if irl_phase else part.interactions_to_expert
    if part.reached_expert and metric is not None:
        return float(metric), True
    return float(unreached_budget(summary, key, irl_phase)), bool(part.reached_expert)


def mean_std(values) -> str:
    """``mean +- std`` over seeds (population std), no decimals."""
    return f"{np.mean(values):.0f} +- {np.std(values):.0f}"


def row_cells(summaries: list[RunSummary | dict], key: str, irl_phase: bool = False) -> tuple[str, str, str, str]:
    """metric 1 (mean +- std over seeds, unreached entered at the budget), reached/seeds, metric 2 (final
    return), wall time in minutes. ``summaries`` may also be ``summary.json``'s dicts, as scripts read them."""
    summaries = [s if isinstance(s, RunSummary) else RunSummary.from_dict(s) for s in summaries]
    with_part = [s for s in summaries if getattr(s, key) is not None]
    if not with_part:
        return "-", "-", "-", "-"
    parts = [getattr(s, key) for s in with_part]
    reached = [p.reached_expert for p in parts]
    m1 = [metric1_entered(s, key, irl_phase)[0] for s in with_part]
    finals = [p.final_return for p in parts]
    walls = [s.wall_time_s for s in summaries]
    if not algorithm(summaries[0].algo).interacts and key == "policy":  # reached or not, nothing to count
        below = len(reached) - sum(reached)
        m1_text = "0" if all(reached) else f"not reached ({below} of {len(reached)} below the expert)"
    else:
        m1_text = mean_std(m1) + ("" if all(reached) else " (unreached runs entered at their budget)")
    return m1_text, f"{sum(reached)}/{len(parts)}", mean_std(finals), f"{np.mean(walls) / 60:.1f}"


def return_at(evaluations: list[tuple[float, float]], budget: float) -> float | None:
    """Metric 2 at ``budget``: the return of the latest evaluation (interactions, return) at or before it."""
    before = [ret for x, ret in evaluations if x <= budget]
    return before[-1] if before else None


def relative_reduction(ours, theirs, samples: int = BOOTSTRAP_SAMPLES, level: float = 0.95,
                       seed: int = 0) -> tuple[float, float | None, float | None]:
    """``1 - mean(ours) / mean(theirs)`` and its percentile bootstrap interval (None with fewer than 2 seeds a side)."""
    ours, theirs = np.asarray(ours, float), np.asarray(theirs, float)
    point = 1.0 - ours.mean() / theirs.mean()
    if len(ours) < 2 or len(theirs) < 2:
        return float(point), None, None
    rng = np.random.default_rng(seed)
    a = ours[rng.integers(0, len(ours), (samples, len(ours)))].mean(axis=1)
    b = theirs[rng.integers(0, len(theirs), (samples, len(theirs)))].mean(axis=1)
    boot = 1.0 - a / b
    lo, hi = np.quantile(boot, [(1 - level) / 2, (1 + level) / 2])
    return float(point), float(lo), float(hi)


def final_return(evaluations: list[tuple[float, float]], start: float, end: float) -> float:
    """Mean return of the evaluations in the last :data:`LAST_SHARE` of [start, end] (at least the last one)."""
    cut = end - LAST_SHARE * (end - start)
    last = [ret for x, ret in evaluations if x >= cut] or [evaluations[-1][1]]
    return float(np.mean(last))


def convergence(evaluations: list[tuple[float, float]], start: float, end: float) -> float | None:
    """Interactions until the return first reaches :data:`CONVERGED_SHARE` of the way from the first
    evaluation to the final return; None if the final return is not above the first (no gain)."""
    if not evaluations:
        return None
    first, final = evaluations[0][1], final_return(evaluations, start, end)
    if final <= first:
        return None
    target = first + CONVERGED_SHARE * (final - first)
    return next(float(x) for x, ret in evaluations if ret >= target)


def stability(losses: list[tuple[float, float]], start: float, end: float) -> float | None:
    """Standard deviation of a loss over the update calls in the last :data:`LAST_SHARE` of [start, end]
    (at least the last :data:`MIN_STABILITY_CALLS` calls)."""
    finite = [(x, value) for x, value in losses if np.isfinite(value)]
    cut = end - LAST_SHARE * (end - start)
    last = [value for x, value in finite if x >= cut]
    if len(last) < MIN_STABILITY_CALLS:
        last = [value for _, value in finite[-MIN_STABILITY_CALLS:]]
    return float(np.std(last)) if len(last) >= 2 else None
