"""The ``acganirl`` command line.

Every command is a function with typed arguments (parsed by ``tyro``). Bad input
raises :class:`~acganirl.errors.UserError`, printed as one line
``acganirl: error: ...`` with exit code 2 and no traceback.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import tyro
from tyro.conf import Positional

from acganirl.config import TrainConfig
from acganirl.errors import UserError

DATA_DIR_HELP = "folder with demos/ and experts/ (default: the repository's data/)"


def demo(episodes: int = 5, data_dir: Path | None = None) -> None:
    """Evaluate the shipped InvertedPendulum-v5 expert and print the table of every shipped expert and demonstration set."""
    from acganirl.experts import DEFAULT_DATA_DIR
    from acganirl.tables import shipped_table

    data_dir = data_dir or DEFAULT_DATA_DIR
    print(shipped_table(data_dir, evaluate_episodes=episodes, evaluate_names=("InvertedPendulum-v5",)))


def expert(
    env: str,
    seed: int = 0,
    target: float | None = None,
    max_steps: int | None = None,
    data_dir: Path | None = None,
    run_dir: Path | None = None,
    resume: bool = False,
    progress: bool = True,
    level: tuple[str, ...] | None = None,
) -> None:
    """Train an expert on the true reward until it meets each level of its recipe; ship parameters and 40 demos.

    Args:
        env: Gymnasium id, e.g. Hopper-v5.
        seed: seed of training and of the demonstration episodes.
        target: target mean demonstration return for an env without a recipe (accepted when the mean reaches it).
        max_steps: interaction budget (default: the recipe's).
        data_dir: where demos/, experts/ and the manifest go (default: the repository's data/).
        run_dir: the training run's directory (default: runs/expert-ENV-sSEED).
        resume: continue the run in run_dir from its checkpoint.
        progress: show a progress bar.
        level: capture only these levels ("paper", "strong"); default: every level of the env's recipe.
    """
    from acganirl.experts import DEFAULT_DATA_DIR, train_expert

    run_dir = run_dir or Path("runs") / f"expert-{env}-s{seed}"
    entries = train_expert(env, seed=seed, target=target, data_dir=data_dir or DEFAULT_DATA_DIR,
                           run_dir=str(run_dir), max_steps=max_steps, progress=progress, resume=resume,
                           levels=level)
    for e in entries:
        print(f"{e['name']}: mean demo return {e['mean_return']:.1f} +- {e['std_return']:.1f} over {e['n_episodes']} "
              f"episodes, captured after {e['training']['interactions']} interactions")


def train(
    config: Annotated[TrainConfig, tyro.conf.OmitArgPrefixes],
    run_dir: Path | None = None,
    resume: Path | None = None,
) -> None:
    """Off-policy RL (DDPG, or TD3 with --td3) on the true reward of any continuous-control env.

    Args:
        config: the run's configuration.
        run_dir: where the run writes (default: runs/rl-ENV-sSEED).
        resume: a run directory to continue from its checkpoint (its own config is used).
    """
    from acganirl.rl.learner import Learner

    if resume is not None:
        learner = Learner.resume(str(resume))
    else:
        learner = Learner(config, run_dir=str(run_dir or Path("runs") / f"rl-{config.env_id}-s{config.seed}"))
    result = learner.run()
    print(f"{learner.config.env_id}: {result.interactions} interactions, final eval return "
          f"{result.final_eval_return:.1f}, best {result.best_eval_return:.1f}, {result.steps_per_s:.0f} steps/s; "
          f"run directory {learner.run_dir.path}")


def evaluate(expert_file: Positional[Path], episodes: int = 10, seed: int = 0) -> None:
    """Evaluate a saved expert file deterministically on its environment (not counted as interactions)."""
    from acganirl.envs import EVAL_SEED_OFFSET, evaluate as run_evaluation, make_env
    from acganirl.experts import load_expert

    policy, meta = load_expert(expert_file)
    ev = run_evaluation(policy, make_env(meta["env_id"]), episodes, seed + EVAL_SEED_OFFSET)
    print(f"{meta['env_id']}: return {ev.mean:.1f} +- {ev.std:.1f} over {episodes} episodes "
          f"(length {ev.lengths.mean():.0f})")


def demos_info(path: Positional[Path], env: str | None = None) -> None:
    """Validate a demonstration file and print its episodes' returns and lengths."""
    from acganirl.demos import load_demos
    from acganirl.envs import make_env

    demos = load_demos(path, env=make_env(env) if env else None)
    r = demos.returns
    print(f"{path}: {demos.env_id}, {demos.n_episodes} episodes, {demos.n_transitions} transitions, "
          f"return {r.mean():.1f} +- {r.std():.1f} (min {r.min():.1f}, max {r.max():.1f}), "
          f"length {demos.lengths.mean():.0f}")


def minari_export(path: Positional[Path], dataset_id: Positional[str], root: Path | None = None) -> None:
    """Write a demonstration file as a local Minari dataset (under ROOT, or Minari's default folder)."""
    from acganirl.demos import load_demos
    from acganirl.minari_io import to_minari

    location = to_minari(load_demos(path), dataset_id, root=root)
    print(f"wrote Minari dataset {dataset_id} to {location}")


def minari_import(dataset_id: Positional[str], out: Positional[Path], env: str | None = None, root: Path | None = None) -> None:
    """Read a local Minari dataset into a demonstration file."""
    from acganirl.minari_io import from_minari

    demos = from_minari(dataset_id, root=root, env_id=env)
    demos.save(out)
    print(f"wrote {demos.n_episodes} episodes ({demos.n_transitions} transitions) of {demos.env_id} to {out}")


COMMANDS = {
    "demo": demo,
    "expert": expert,
    "train": train,
    "evaluate": evaluate,
    "demos-info": demos_info,
    "minari-export": minari_export,
    "minari-import": minari_import,
}


def main(argv: list[str] | None = None) -> int:
    try:
        tyro.extras.subcommand_cli_from_dict(COMMANDS, args=argv, prog="acganirl")
    except UserError as exc:
        print(f"acganirl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("acganirl: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
