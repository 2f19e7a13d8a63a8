"""Figures a run directory carries: the learning curve of every phase on the true reward."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

from acganirl.algorithms import GENERATOR, IRL_PHASE  # noqa: E402

PHASE_STYLE = {GENERATOR: ("tab:orange", "generator's actor mu_theta (adversarial phase)"),
               IRL_PHASE: ("tab:blue", "sampling policy pi_k (MaxEnt IRL phase)")}


def interactions_axis(ax, label: str = "environment interactions (all phases)") -> None:
    """An x axis of interactions, its ticks in thousands (``150k``) so that small panels stay legible."""
    ax.set_xlabel(label)
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x else "0"))


def n_seeds(n: int) -> str:
    """``N seeds``, ``1 seed``."""
    return f"{n} seed{'' if n == 1 else 's'}"


def plot_learning_curve(metrics_csv: Path, out_png: Path, title: str, expert_return: float | None = None) -> Path:
    """Deterministic evaluation return vs the run's interactions, one line per phase."""
    with open(metrics_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for phase, (color, label) in PHASE_STYLE.items():
        part = [r for r in rows if r["phase"] == phase]
        if not part:
            continue
        x = [float(r["interactions"]) for r in part]
        y = [float(r["eval_return_mean"]) for r in part]
        ax.plot(x, y, color=color, marker="o", markersize=2.5, linewidth=1.2, label=label)
        if phase == IRL_PHASE and part:
            start = float(part[0]["interactions"]) - float(part[0]["phase_interactions"])
            if start > 0:
                ax.axvline(start, color="grey", linestyle=":", linewidth=1, label="IRL phase starts")
    if expert_return is not None:
        ax.axhline(expert_return, color="black", linestyle="--", linewidth=1, label=f"expert return {expert_return:.0f}")
    interactions_axis(ax)
    ax.set_ylabel("true-reward evaluation return")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(out_png)
    plt.close(fig)
    return out_png
