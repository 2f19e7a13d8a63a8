"""The paper's Fig. 4 as one PNG: true reward, recovered reward, value at initialisation, value after training.

The value maps are the soft values V_0 of an L-cell horizon
(:func:`~acganirl.grid.soft_planning.soft_value_map`), the values that grid MaxEnt IRL
iterates, under the reward model's initial and final cell rewards. With the tabular
model's zero initial reward the first is log-count-of-paths shaped: lower along the
border, where a move is lost to the -1 bump. The demonstrations are drawn on the true
map (red, a cross at each start). Each panel has its own colour bar.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_figure4(out_png: Path, true_reward, recovered_reward, initial_value, final_value, title: str,
                 demonstrations=None) -> Path:
    """Four [N, N] maps side by side, row 0 at the top (:mod:`acganirl.grid.mdp`); ``demonstrations`` [n, L] states."""
    panels = [("true reward", true_reward, "gray"), ("recovered reward", recovered_reward, "viridis"),
              ("value at initialisation", initial_value, "magma"), ("value after training", final_value, "magma")]
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.2), dpi=110)
    for ax, (name, image, cmap) in zip(axes, panels):
        shown = ax.imshow(np.asarray(image), cmap=cmap, interpolation="nearest")
        fig.colorbar(shown, ax=ax, fraction=0.046, pad=0.04)
        ax.set_title(name)
        ax.set_xticks([])
        ax.set_yticks([])
    if demonstrations is not None:
        rows, cols = np.divmod(np.asarray(demonstrations), np.asarray(true_reward).shape[0])
        for r, c in zip(rows, cols):
            axes[0].plot(c, r, color="tab:red", linewidth=0.8, alpha=0.8)
        axes[0].scatter(cols[:, 0], rows[:, 0], s=18, c="tab:red", marker="x")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_png)
    plt.close(fig)
    return Path(out_png)
