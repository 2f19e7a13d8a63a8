"""The ``samples`` report: each run's D_vir, and its training demonstrations, against the held-out experts.

For every run two sets of (s, a) pairs are compared with the run's held-out expert
pairs, all standardised by the held-out pairs' mean and std:

- ``training demos``, the reference: other episodes of the same expert, as close
  as a set of samples can be expected to come;
- ``D_vir``, the run's virtual expert samples.

The MMD's kernel bandwidth is the median distance between held-out pairs, so every
row of one demonstration set shares one kernel and its MMD values compare across
rows and algorithms. The reference row depends only on the demonstrations, and is
computed once for the runs that share them.
"""

from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acganirl.sample_quality.run_sets import RunSets
from acganirl.sample_quality.two_sample import (DEFAULT_MAX_SIZE, Standardiser, classifier_accuracy,
                                                mean_nearest_distance, median_distance, mmd_test, subsample)
from acganirl.tables import markdown_table


@dataclass(frozen=True)
class SampleRow:
    """One set of pairs against one run's held-out expert pairs."""

    run_dir: str
    run: str
    set: str
    pairs: int
    mmd2: float
    mmd_p_value: float
    mmd_bandwidth: float
    classifier_accuracy: float
    nearest_expert_distance: float
    return_mean: float | None
    return_std: float | None
    return_episodes: int
    heldout_return_mean: float
    heldout_return_std: float
    heldout_episodes: int


def compare(rows: np.ndarray, heldout: np.ndarray, bandwidth: float, permutations: int, max_pairs: int,
            seed: int) -> dict:
    """The three statistics of standardised ``rows`` against standardised held-out pairs."""
    mmd = mmd_test(rows, heldout, bandwidth=bandwidth, permutations=permutations, seed=seed, max_size=max_pairs)
    query = subsample(rows, max_pairs, np.random.default_rng([seed, 1]))
    return {"mmd2": mmd.mmd2, "mmd_p_value": mmd.p_value, "mmd_bandwidth": mmd.bandwidth,
            "classifier_accuracy": classifier_accuracy(rows, heldout, seed=seed, max_size=max_pairs),
            "nearest_expert_distance": mean_nearest_distance(query, heldout)}


def sample_rows(runs: list[RunSets], permutations: int = 200, max_pairs: int = DEFAULT_MAX_SIZE,
                seed: int = 0) -> list[SampleRow]:
    """Two rows per run: its training demonstrations (the reference), then D_vir."""
    references: dict[tuple, dict] = {}
    rows = []
    for run in runs:
        heldout_raw = run.heldout_features
        standardise = Standardiser.fit(heldout_raw)
        heldout = standardise(heldout_raw)
        bandwidth = median_distance(subsample(heldout, max_pairs, np.random.default_rng([seed, 2])))
        key = (run.config.env_id, run.split["demos"], tuple(run.split["train"]), tuple(run.split["heldout"]))
        if key not in references:
            references[key] = compare(standardise(run.training_features), heldout, bandwidth, permutations, max_pairs,
                                      seed)
        expert_returns = run.heldout.returns
        common = {"run_dir": str(run.run_dir), "run": run.label, "heldout_return_mean": float(expert_returns.mean()),
                  "heldout_return_std": float(expert_returns.std()), "heldout_episodes": run.heldout.n_episodes}
        rows.append(SampleRow(set="training demos", pairs=run.training.n_transitions, **references[key],
                              **_returns(run.training.returns), **common))
        rows.append(SampleRow(set="D_vir", pairs=len(run.virtual),
                              **compare(standardise(run.virtual), heldout, bandwidth, permutations, max_pairs, seed),
                              **_returns(run.virtual_returns), **common))
    return rows


def _returns(returns: np.ndarray | None) -> dict:
    if returns is None or len(returns) == 0:
        return {"return_mean": None, "return_std": None, "return_episodes": 0}
    return {"return_mean": float(np.mean(returns)), "return_std": float(np.std(returns)),
            "return_episodes": len(returns)}


MARKDOWN_HEADER = ["run", "set", "pairs", "MMD²", "MMD p", "classifier accuracy", "nearest-expert distance",
                   "true return", "held-out expert return"]


def markdown(rows: list[SampleRow]) -> str:
    def ret(mean, std, n):
        return "-" if mean is None else f"{mean:.1f} ± {std:.1f} ({n} ep.)"

    return markdown_table([[r.run, r.set, r.pairs, f"{r.mmd2:.4f}", f"{r.mmd_p_value:.3f}",
                            f"{r.classifier_accuracy:.3f}", f"{r.nearest_expert_distance:.3f}",
                            ret(r.return_mean, r.return_std, r.return_episodes),
                            ret(r.heldout_return_mean, r.heldout_return_std, r.heldout_episodes)] for r in rows],
                          MARKDOWN_HEADER)


def write_csv(rows: list[SampleRow], path: Path) -> Path:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, [field.name for field in dataclasses.fields(SampleRow)])
        writer.writeheader()
        writer.writerows(dataclasses.asdict(r) for r in rows)
    return path


@dataclass(frozen=True)
class Projection:
    """One run's panel of the figure: its sets of pairs on the first two principal axes of its expert pairs."""

    label: str
    explained: tuple[float, float]
    """The share of the expert pairs' variance on each axis."""
    points: dict[str, np.ndarray]
    """Set name ("training demos", "held-out demos", "D_vir") -> an (n, 2) array."""


PROJECTED_SETS = ("training demos", "held-out demos", "D_vir")


def project(run: RunSets, max_points: int = 1_500, seed: int = 0) -> Projection:
    """At most ``max_points`` pairs of each set on the first two principal axes of the expert pairs.

    The axes are fitted on the standardised training and held-out pairs together (standardised by the
    held-out statistics, as in the table); D_vir is projected onto them.
    """
    rng = np.random.default_rng(seed)
    standardise = Standardiser.fit(run.heldout_features)
    sets = dict(zip(PROJECTED_SETS, (standardise(run.training_features), standardise(run.heldout_features),
                                     standardise(run.virtual))))
    experts = np.concatenate([sets["training demos"], sets["held-out demos"]])
    center = experts.mean(0)
    _, singular, axes_t = np.linalg.svd(experts - center, full_matrices=False)
    explained = singular ** 2 / np.sum(singular ** 2)
    points = {name: (subsample(rows, max_points, rng) - center) @ axes_t[:2].T  # [s, a] has at least 2 dimensions
              for name, rows in sets.items()}
    return Projection(run.label, (float(explained[0]), float(explained[1])), points)


def plot_projections(projections: list[Projection], path: Path) -> Path:
    """One panel per run: its training, held-out and virtual pairs (:func:`project`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = min(3, len(projections))
    lines = -(-len(projections) // columns)
    fig, axes = plt.subplots(lines, columns, figsize=(4.2 * columns, 3.8 * lines), dpi=120, squeeze=False)
    for ax, projection in zip(axes.flat, projections):
        for name, color in zip(PROJECTED_SETS, ("tab:blue", "black", "tab:orange")):
            shown = projection.points[name]
            ax.scatter(shown[:, 0], shown[:, 1], s=4, alpha=0.35, color=color, linewidths=0, label=name)
        ax.set_title(projection.label, fontsize=9)
        ax.set_xlabel(f"PC 1 of the expert pairs ({projection.explained[0]:.0%} of their variance)", fontsize=8)
        ax.set_ylabel(f"PC 2 ({projection.explained[1]:.0%})", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        for handle in ax.legend(fontsize=7, markerscale=3, loc="best").legend_handles:
            handle.set_alpha(1.0)
    for ax in list(axes.flat)[len(projections):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_tables(rows: list[SampleRow], out_dir: Path) -> dict[str, Path]:
    """``sample_quality.md`` and ``.csv`` in ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "sample_quality.md").write_text(markdown(rows) + "\n")
    return {"markdown": out_dir / "sample_quality.md", "csv": write_csv(rows, out_dir / "sample_quality.csv")}


def write_report(runs: list[RunSets], rows: list[SampleRow], out_dir: Path, seed: int = 0) -> dict[str, Path]:
    """``sample_quality.md``, ``.csv`` and ``.png`` in ``out_dir``."""
    paths = write_tables(rows, out_dir)
    paths["figure"] = plot_projections([project(run, seed=seed) for run in runs], Path(out_dir) / "sample_quality.png")
    return paths
