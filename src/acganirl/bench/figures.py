"""The report's figures: Figure 3 left (return vs interactions per row) and middle and right (the
generator's actor and critic losses per learning rate).

A row's curve is the mean over seeds of each run's latest value at or before each
interaction count (the union of the runs' evaluation points), with the 2.5-97.5 percentile
band of a bootstrap of the mean (the runs resampled with replacement, :data:`BAND_RESAMPLES`
times with a fixed RNG, one draw for the whole curve), drawn where n >= 2 runs have a value.
Unlike a t-interval over five seeds it stays within the values the runs took (a return band
never leaves the task's range); with so few seeds it is narrower than a 95% interval would be.
Critic losses, on a log axis, are averaged as log10 (a geometric mean and its band).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from acganirl.algorithms import AC_GAN_IRL, ROW_ALGORITHM  # noqa: E402
from acganirl.plots import interactions_axis, n_seeds  # noqa: E402

ROW_STYLE = {
    "ac-gan-irl": ("tab:blue", "-", "AC-GAN-IRL"),
    "gan-irl": ("tab:red", "-", "GAN-IRL"),
    "irl": ("tab:green", "-", "IRL"),
    "generator-only": ("tab:orange", "--", "generator only (AC-GAN-IRL's actor)"),
    "bc": ("tab:purple", ":", "behaviour cloning (no interactions)"),
}
"""Colours of the paper's Figure 3 (blue AC-GAN-IRL, red GAN-IRL, green IRL); others their own."""
BAND_RESAMPLES = 2_000
SETTING_COLOURS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02")


def mean_band(curves: list[list[tuple[float, float]]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, mean, low, high) over curves of (x, y), each held at its latest value (module docstring)."""
    curves = [c for c in curves if c]
    grid = np.array(sorted({x for c in curves for x, _ in c}), float)
    held = np.full((len(curves), len(grid)), np.nan)
    for i, curve in enumerate(curves):
        xs = np.array([x for x, _ in curve], float)
        ys = np.array([y for _, y in curve], float)
        index = np.searchsorted(xs, grid, side="right") - 1
        held[i, index >= 0] = ys[index[index >= 0]]
    mean = np.nanmean(held, axis=0)  # every grid point is some curve's own point: never all-NaN
    # Resample whole runs (one draw of seeds for every grid point), each resample's mean over the
    # runs it drew that have a value there.
    rng = np.random.default_rng(0)
    drawn = held[rng.integers(0, len(curves), size=(BAND_RESAMPLES, len(curves)))]  # (R, n, G)
    present = np.isfinite(drawn)
    counts = present.sum(axis=1)
    means = np.where(counts > 0, np.where(present, drawn, 0.0).sum(axis=1) / np.maximum(counts, 1), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a column no resample has a value in
        low, high = np.nanpercentile(means, [2.5, 97.5], axis=0)
    enough = np.sum(np.isfinite(held), axis=0) >= 2
    return grid, mean, np.where(enough, low, np.nan), np.where(enough, high, np.nan)


def plot_returns(curves: dict[str, list[list[tuple[float, float]]]], out: Path, title: str,
                 expert_return: float | None, irl_start: float | None = None) -> Path:
    """Figure 3 left: each row's mean true-reward evaluation return against the run's interactions."""
    fig, ax = plt.subplots(figsize=(6.4, 5.0), dpi=130)
    for row, (colour, style, label) in ROW_STYLE.items():
        runs = [c for c in curves.get(row, []) if c]
        if not runs:
            continue
        n = len(runs)
        if not ROW_ALGORITHM[row].interacts:  # one evaluation at no interactions: a level, not a curve
            value = float(np.mean([c[-1][1] for c in runs]))
            ax.axhline(value, color=colour, linestyle=style, linewidth=1.6, label=f"{label}, {n_seeds(n)}")
            continue
        x, mean, low, high = mean_band(runs)
        ax.plot(x, mean, color=colour, linestyle=style, linewidth=1.6, label=f"{label}, {n_seeds(n)}")
        ax.fill_between(x, low, high, color=colour, alpha=0.18, linewidth=0)
    if irl_start is not None and curves.get(AC_GAN_IRL.name):
        ax.axvline(irl_start, color="tab:blue", linestyle=":", linewidth=0.9, alpha=0.7,
                   label="AC-GAN-IRL's IRL phase starts")
    if expert_return is not None:
        ax.axhline(expert_return, color="black", linestyle="--", linewidth=1.0, label=f"expert {expert_return:.0f}")
    interactions_axis(ax)
    ax.set_ylabel("true-reward evaluation return")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    return _save(fig, out)


def plot_losses(panels: dict[str, dict[str, list[list[tuple[float, float]]]]], out: Path, title: str) -> Path:
    """Figure 3 middle and right, with the generator's return beside them: one line per setting (learning rate).

    ``panels`` maps a quantity ("return", "actor loss", "critic loss") to {setting: curves}.
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(4.3 * len(panels), 3.8), dpi=130, squeeze=False)
    for ax, (quantity, by_setting) in zip(axes[0], panels.items()):
        log = quantity == "critic loss" and _all_positive(by_setting)
        for colour, (setting, runs) in zip(SETTING_COLOURS, by_setting.items()):
            runs = [[(x, np.log10(y)) for x, y in c] if log else c for c in runs if c]
            if not runs:
                continue
            x, mean, low, high = mean_band(runs)
            if log:  # on a log axis: the geometric mean and the band of the mean of log10
                mean, low, high = 10 ** mean, 10 ** low, 10 ** high
            ax.plot(x, mean, color=colour, linewidth=1.4, label=f"{setting} ({n_seeds(len(runs))})")
            ax.fill_between(x, low, high, color=colour, alpha=0.18, linewidth=0)
        if log:
            ax.set_yscale("log")
        interactions_axis(ax, "generator interactions")
        ax.set_ylabel(quantity)
        ax.set_title(f"generator's {quantity}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best", framealpha=0.85)
    fig.suptitle(title, fontsize=11)
    return _save(fig, out)


def _all_positive(by_setting: dict) -> bool:
    values = [y for runs in by_setting.values() for c in runs for _, y in c]
    return bool(values) and min(values) > 0


def _save(fig, out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out
