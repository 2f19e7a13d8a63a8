"""Plain Markdown tables, and the table of shipped experts and demonstrations."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

from acganirl.envs import EVAL_SEED_OFFSET, evaluate, make_env
from acganirl.errors import UserError


def markdown_table(rows: Iterable[Sequence], header: Sequence[str]) -> str:
    rows = [[str(cell) for cell in row] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(line, rows)])


def shipped_table(data_dir: Path, evaluate_episodes: int = 5, evaluate_names: Sequence[str] = ()) -> str:
    """Every shipped set: demo returns from the manifest (re-checked against the file), and for
    ``evaluate_names`` a fresh deterministic evaluation of the expert's parameters."""
    from acganirl.shipped_data import load_expert, manifest_path, read_manifest, shipped

    manifest = read_manifest(manifest_path(data_dir))
    rows, notes = [], []
    for name, entry in manifest["sets"].items():
        train, heldout, _ = shipped(name, data_dir)
        returns = [*train.returns, *heldout.returns]
        mean = sum(returns) / len(returns)
        if abs(mean - entry["mean_return"]) > 1e-3 * max(1.0, abs(mean)):
            raise UserError(f"{name}: file mean return {mean} differs from the manifest's {entry['mean_return']}")
        evaluated = "-"
        if name in evaluate_names:
            policy, _ = load_expert(Path(data_dir) / "experts" / entry["expert"], entry["env_id"])
            ev = evaluate(policy, make_env(entry["env_id"]), evaluate_episodes, EVAL_SEED_OFFSET)
            evaluated = f"{ev.mean:.1f} ± {ev.std:.1f} ({evaluate_episodes} ep.)"
            notes.append(f"{name}: expert evaluated now over {evaluate_episodes} episodes: {ev.mean:.1f} ± {ev.std:.1f}")
        training = entry["training"]
        rows.append([
            name, entry["level"], f"{entry['target']:g}", f"{entry['n_episodes']} ({train.n_episodes}/{heldout.n_episodes})",
            f"{entry['mean_return']:.1f} ± {entry['std_return']:.1f}", f"{min(returns):.1f} / {max(returns):.1f}",
            f"{sum(entry['lengths']) / len(entry['lengths']):.0f}", evaluated,
            f"{training['algorithm']} {training['interactions']:,}", f"{training['wall_time_s'] / 60:.1f}",
        ])
    header = ["set", "level", "target", "episodes (train/held-out)", "demo return", "min / max", "mean length",
              "expert eval return", "trained with (interactions)", "train minutes"]
    return "\n".join([*notes, "", markdown_table(rows, header)])
