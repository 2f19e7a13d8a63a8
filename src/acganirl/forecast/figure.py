"""Figure 5: rows of scene input, learned reward map, predicted trajectories against the ground truth.

Every panel is drawn in the target's frame with "ahead" (x) up and the target's right
(-y) to the right, so the picture reads like a driver's view from above.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _view(points):
    """Target-frame points [..., 2] -> plot coordinates (right, ahead)."""
    points = np.asarray(points)
    return -points[..., 1], points[..., 0]


def _raster_image(layer, extent):
    x_min, x_max, y_min, y_max = extent
    return layer[:, ::-1], (-y_max, -y_min, x_min, x_max)


def plot_figure5(path: Path, scenes, index, grid, goal_maps, predictions, titles, k: int = 5) -> None:
    """One row per scene ``index``: input, goal reward, K predictions vs truth; written to ``path`` (PNG)."""
    rows = len(index)
    fig, axes = plt.subplots(rows, 3, figsize=(11, 3.6 * rows), squeeze=False)
    x_min, x_max, y_min, y_max = grid.extent
    view_extent = (-y_max, -y_min, x_min, x_max)
    for row, i in enumerate(index):
        ax_in, ax_reward, ax_pred = axes[row]
        for ax in (ax_in, ax_pred):
            if scenes.raster is not None:
                image, extent = _raster_image(scenes.raster[i, 0], scenes.raster_extent)
                ax.imshow(image, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=2.5, alpha=0.8)
            others = scenes.others[i]
            for track in others:
                ok = np.isfinite(track).all(-1)
                if ok.any():
                    ax.plot(*_view(track[ok]), color="tab:orange", lw=1.2)
                    ax.plot(*_view(track[ok][-1:]), "s", color="tab:orange", ms=4)
            ax.plot(*_view(scenes.past[i]), color="tab:blue", lw=2, marker="o", ms=3, label="target past")
            ax.set_xlim(view_extent[0], view_extent[1])
            ax.set_ylim(view_extent[2], view_extent[3])
            ax.set_aspect("equal")
        ax_in.set_title(f"{titles[row]}: scene input", fontsize=9)
        image = goal_maps[i][:, ::-1]
        shown = ax_reward.imshow(image, origin="lower", extent=view_extent, cmap="viridis")
        fig.colorbar(shown, ax=ax_reward, fraction=0.046, pad=0.04)
        ax_reward.plot(*_view(scenes.future[i]), color="white", lw=1.5, ls="--", label="ground truth")
        ax_reward.set_title("learned goal reward", fontsize=9)
        ax_reward.set_aspect("equal")
        for j, trajectory in enumerate(predictions[i][:k]):
            ax_pred.plot(*_view(trajectory), color=plt.cm.autumn(j / max(k - 1, 1)), lw=1.5,
                         label="predictions" if j == 0 else None)
        ax_pred.plot(*_view(scenes.future[i]), color="tab:green", lw=2.5, label="ground truth")
        ax_pred.set_title(f"{k} predicted trajectories", fontsize=9)
        for ax in axes[row]:
            ax.set_xlabel("right (m)", fontsize=8)
            ax.set_ylabel("ahead (m)", fontsize=8)
            ax.tick_params(labelsize=7)
    axes[0, 2].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
