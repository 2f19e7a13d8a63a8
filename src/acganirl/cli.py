"""The ``acganirl`` command line.

Every command is a function with typed arguments (parsed by ``tyro``). Bad input
raises :class:`~acganirl.errors.UserError`, printed as one line
``acganirl: error: ...`` with exit code 2 and no traceback.
"""

from __future__ import annotations

import dataclasses

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import tyro
from tyro.conf import Positional

from acganirl.bench.command import bench
from acganirl.config import TrainConfig
from acganirl.errors import UserError
from acganirl.run_files import REWARD_CHECK

if TYPE_CHECKING:
    from acganirl.summary import RunSummary

DATA_DIR_HELP = "folder with demos/ and experts/ (default: the data/ folder of the installed acganirl package)"


def demo(run_dir: Path = Path("runs/demo"), steps: int = 40_000, seed: int = 0) -> None:
    """A short AC-GAN-IRL run on InvertedPendulum-v5 from the shipped demonstrations: metrics 1 and 2, a learning curve.

    The tuned preset with TD3 for both actor-critics, pi_k warm-started from the generator and reading r_phi's
    Polyak average (rate 0.1): with the preset's DDPG and a fresh pi_k the run ended at 62.6 after a best of
    1000.0 (BENCHMARKS.md, "make demo").

    Args:
        run_dir: where the run writes (replaced if it exists).
        steps: the run's interaction budget (15,000 of them for the AC generator, 2,000 for D_vir).
        seed: the run's seed.
    """
    from acganirl.pipeline import Pipeline
    from acganirl.presets import preset_config
    from acganirl.run_files import LEARNING_CURVE

    config = preset_config("tuned", algo="ac-gan-irl", env_id="InvertedPendulum-v5", seed=seed, total_steps=steps,
                           generator_steps=15_000, virtual_steps=2_000, warm_start=True)
    config = config.replace(maxent=dataclasses.replace(config.maxent, average=0.1))
    td3 = dataclasses.replace(config.generator.agent, td3=True)
    config = config.replace(generator=config.generator.replace(agent=td3), policy=config.policy.replace(agent=td3))
    pipeline = Pipeline(config, run_dir, overwrite=True)
    summary = pipeline.train()
    print(format_summary(summary, pipeline.run_dir.path))
    print(f"  learning curve: {pipeline.run_dir.path / LEARNING_CURVE}")


def shipped_sets(episodes: int = 5, data_dir: Path | None = None, measure_random: tuple[str, ...] = ()) -> None:
    """Evaluate the shipped InvertedPendulum-v5 expert and print the table of every shipped expert and demonstration set.

    Args:
        episodes: evaluation episodes of the InvertedPendulum-v5 expert.
        data_dir: folder with demos/ and experts/ (default: the data/ folder of the installed acganirl package).
        measure_random: first measure the uniform-random policy's return on these envs (100 episodes, fixed
            seeds) and record it in the manifest: R_random of the normalised return.
    """
    from acganirl.shipped_data import DEFAULT_DATA_DIR
    from acganirl.tables import shipped_table

    data_dir = data_dir or DEFAULT_DATA_DIR
    if measure_random:
        from acganirl.normalise import record_random_return

        for env_id in measure_random:
            record = record_random_return(env_id, data_dir)
            print(f"{env_id}: random policy {record['mean']:.1f} +- {record['std']:.1f} over {record['episodes']} episodes")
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
        data_dir: where demos/, experts/ and the manifest go (default: the data/ folder of the installed acganirl
            package, which in an editable install is the checkout's src/acganirl/data).
        run_dir: the training run's directory (default: runs/expert-ENV-sSEED).
        resume: continue the run in run_dir from its checkpoint; with max_steps above its budget, train on to it
            (levels the run shipped before are not shipped again).
        progress: show a progress bar.
        level: capture only these levels ("paper", "strong"); default: every level of the env's recipe.
    """
    from acganirl.experts import train_expert
    from acganirl.shipped_data import DEFAULT_DATA_DIR

    run_dir = run_dir or Path("runs") / f"expert-{env}-s{seed}"
    entries = train_expert(env, seed=seed, target=target, data_dir=data_dir or DEFAULT_DATA_DIR,
                           run_dir=str(run_dir), max_steps=max_steps, progress=progress, resume=resume,
                           levels=level)
    for e in entries:
        print(f"{e['name']}: mean demo return {e['mean_return']:.1f} +- {e['std_return']:.1f} over {e['n_episodes']} "
              f"episodes, captured after {e['training']['interactions']} interactions")


def rl(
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


TRAIN_USAGE = """AC-GAN-IRL, GAN-IRL, IRL or behaviour cloning on one env; writes a run directory with summary.json.

Besides the config flags below:
  --preset {{{presets}}}
                          the starting settings that the other flags change (default tuned; README, "Presets")
  --run-dir DIR           where the run writes (default runs/ALGO-ENV-sSEED)
  --resume DIR            continue the run in DIR from wherever it stopped (its own config is used);
                          with --steps N above its budget, extend the run to N interactions (its IRL phase
                          gets the extra ones; recorded in extensions.json)

Example: acganirl train --algo ac-gan-irl --env Hopper-v5 --preset tuned --steps 200000 --seed 0"""
"""The help's text; ``{presets}`` is filled with the names in :data:`acganirl.presets.PRESETS`."""


def train(argv: list[str]) -> None:
    """The train command. The preset is read first: it supplies the defaults of every other flag."""
    import argparse

    from acganirl.algorithms import ALGOS
    from acganirl.pipeline_config import PipelineConfig
    from acganirl.presets import PRESETS, preset_config

    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--preset", default="tuned")
    pre.add_argument("--run-dir", type=Path)
    pre.add_argument("--resume", type=Path)
    pre.add_argument("--env", "--env-id", dest="env_id")  # the tuned preset has per-env settings
    known, rest = pre.parse_known_args(argv)
    for i, arg in enumerate(rest):  # one-line errors for the two names users mistype most, before tyro's box
        value = arg.split("=", 1)[1] if "=" in arg else (rest[i + 1] if i + 1 < len(rest) else "")
        if arg.split("=", 1)[0] == "--algo" and value not in ALGOS:
            raise UserError(f"unknown algorithm {value!r}: choose one of {', '.join(ALGOS)}")
    if known.resume is not None:
        budget = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
        budget.add_argument("--steps", "--total-steps", dest="total_steps")
        extend, rest = budget.parse_known_args(rest)
        if rest:
            raise UserError(f"--resume uses the run's own config (only --steps may raise its budget); drop {' '.join(rest)}")
        if extend.total_steps is not None and not extend.total_steps.isdigit():
            raise UserError(f"--steps must be a whole number of interactions, got {extend.total_steps!r}")
        total = int(extend.total_steps) if extend.total_steps is not None else None
        from acganirl.pipeline import Pipeline  # the phases load JAX: only once the flags parsed

        pipeline = Pipeline.resume(known.resume, total_steps=total)
    else:
        env = {"env_id": known.env_id} if known.env_id else {}
        config = tyro.cli(PipelineConfig, default=preset_config(known.preset, **env), args=rest, prog="acganirl train",
                          description=TRAIN_USAGE.format(presets=",".join(PRESETS)))
        from acganirl.pipeline import Pipeline

        pipeline = Pipeline(config, known.run_dir or Path("runs") / f"{config.algo}-{config.env_id}-s{config.seed}")
    summary = pipeline.train()
    print(format_summary(summary, pipeline.run_dir.path))


def format_summary(summary: RunSummary, run_dir: Path) -> str:
    """Metric 1 and metric 2 of a run, in plain words."""
    from acganirl.summary import CloneResult

    p = summary.policy
    phases = ", ".join(f"{phase} {n}" for phase, n in summary.phase_interactions.items())
    lines = [f"{summary.algo} on {summary.env_id} (seed {summary.seed}): {summary.total_interactions} interactions "
             f"({phases}), {summary.wall_time_s:.0f} s"]
    target = f"expert return {summary.expert_return:.1f}"
    if isinstance(p, CloneResult):
        lines.append(f"  behaviour cloning: return {p.final_return:.1f} ({target}; no interactions)")
    else:
        m1 = (f"{p.interactions_to_expert} interactions ({p.interactions_to_expert_irl_phase} in the IRL phase)"
              if p.reached_expert else f"not reached within {summary.budget}")
        lines.append(f"  metric 1, interactions until pi_k reaches the {target}: {m1} "
                     f"(evaluated every {summary.eval_every})")
        lines.append(f"  metric 2, pi_k's evaluation return: final {p.final_return:.1f}, best {p.best_return:.1f}")
        if summary.generator is not None:
            g = summary.generator
            gm1 = f"{g.interactions_to_expert}" if g.reached_expert else "not reached"
            lines.append(f"  generator's actor alone: metric 1 {gm1}, final {g.final_return:.1f}, best {g.best_return:.1f}")
    lines += profile_lines(run_dir)
    lines.append(f"  run directory: {run_dir}")
    return "\n".join(lines)


def profile_lines(run_dir: Path) -> list[str]:
    """One line per learner phase of a run's ``profile.json``: its wall time by component, largest first."""
    import json

    from acganirl.run_files import PROFILE

    path = Path(run_dir) / PROFILE
    if not path.is_file():
        return []
    lines = []
    for phase, report in json.loads(path.read_text()).items():
        if "share" in report:
            parts = sorted(report["share"].items(), key=lambda kv: -kv[1])
            shares = ", ".join(f"{name} {100 * share:.0f}%" for name, share in parts if share >= 0.005)
            lines.append(f"  {phase} phase, {report['wall_time_s']:.0f} s: {shares}")
    return lines


def reward(run_dir: Positional[Path], out: Path | None = None) -> None:
    """Export the learned reward r_phi of an IRL run (reward.msgpack) and print how it scores the run's data.

    Args:
        run_dir: a finished ac-gan-irl, gan-irl or irl run directory.
        out: also copy the reward file here.
    """
    import shutil

    from acganirl.reward_export import find_reward, load_reward

    path = find_reward(run_dir)
    r = load_reward(path)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, out)
    where = f"{path}" + (f" (copied to {out})" if out is not None else "")
    print(f"learned reward for {r.env_id}: {where}\n"
          f"  Python: acganirl.reward_export.load_reward(path) -> reward(obs, action); "
          f"LearnedRewardWrapper(env, reward) puts it into any env")


def retrain(run_dir: Positional[Path], steps: int = 30_000, seed: int = 1, progress: bool = True,
            learner: Literal["policy", "generator", "expert"] = "policy", demo_share: float = 0.0) -> None:
    """Train a fresh policy from scratch on the frozen learned reward of RUN_DIR (with the run's pi_k settings);
    report its true return, and its normalised return where the run's summary gives the expert's. A stopped
    retrain resumes from its folder (RUN_DIR/retrain-sSEED); a larger --steps extends a finished one.

    Args:
        run_dir: a finished IRL run directory (or a reward.msgpack file).
        steps: interactions of the new policy.
        seed: seed of the new policy (differs from the run's by default).
        progress: show a progress bar.
        learner: whose settings the new policy takes: pi_k's (``policy``), the AC generator's (``generator``,
            the run's phase that learned from scratch; folder RUN_DIR/retrain-generator-sSEED), or the env's
            expert recipe (``expert``, what learns the task from scratch on the true reward, evaluated as pi_k
            is; folder RUN_DIR/retrain-expert-sSEED).
        demo_share: the share of every policy batch drawn from the run's training demonstrations, paid by the
            learned reward (0.5: RLPD's symmetric sampling; folder RUN_DIR/retrain-[LEARNER-]demosSHARE-sSEED).
            The policy starts fresh and acts by itself; 0 trains on its own replay alone.
    """
    from acganirl.reward_export import retrain as run_retrain

    trained, result = run_retrain(run_dir, steps, seed, progress=progress, learner=learner, demo_share=demo_share)
    print(f"retrained on the learned reward of {run_dir}: true-reward return final {result.final_eval_return:.1f}, "
          f"best {result.best_eval_return:.1f} after {result.interactions} interactions; run directory {trained.run_dir.path}")
    check_file = trained.run_dir.path / REWARD_CHECK
    if check_file.is_file():
        import json

        from acganirl.retrain_record import overrates

        check = json.loads(check_file.read_text())
        if "skipped" in check:
            print(f"reward check skipped: {check['skipped']}")
        else:
            demo, mine = check["demonstrations"], check["retrain_latest"]
            overrated = ("; r_phi pays this policy more than the demonstrations for less true reward: it overrates "
                         "what the policy found") if overrates(demo, mine) else ""
            print(f"r_phi per step: {mine['r_phi']:.2f} on the retrain's last {mine['transitions']} transitions (true "
                  f"reward {mine['true_reward']:.2f}), {demo['r_phi']:.2f} on the demonstrations (true reward "
                  f"{demo['true_reward']:.2f}){overrated}")
    summary = Path(run_dir) / "summary.json"
    if summary.is_file():
        import json

        import numpy as np

        from acganirl.normalise import LAST_EVALUATIONS, normalised_return, random_return

        env_id, expert = trained.config.env_id, json.loads(summary.read_text())["expert_return"]
        try:
            random = random_return(env_id)
        except UserError:  # never measured for this env: the true return above is the report
            random = None
        if random is not None and expert is not None:
            final = np.mean([row["eval_return_mean"] for row in trained.evaluations[-LAST_EVALUATIONS:]])
            score = float(normalised_return(final, random, expert))
            print(f"normalised (R - R_random) / (R_expert - R_random), mean of the last {LAST_EVALUATIONS} "
                  f"evaluations: {score:.2f} (R_expert {expert:.1f}, R_random {random:.1f})")


def evaluate(expert_file: Positional[Path], episodes: int = 10, seed: int = 0) -> None:
    """Evaluate a saved actor deterministically on its environment (not counted as interactions): an expert
    file, or an IRL run's final policy (RUN_DIR/policy.msgpack)."""
    from acganirl.envs import EVAL_SEED_OFFSET, evaluate as run_evaluation, make_env
    from acganirl.shipped_data import load_expert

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


def gridworld(
    algo: str = "ac-gan-irl",
    size: int = 30,
    demos: int = 10,
    length: int = 50,
    seed: int = 0,
    run_dir: Path | None = None,
    iterations: int = 1000,
    learning_rate: float = 0.01,
    generator_steps: int | None = None,
    gan_steps: int | None = None,
    virtual: int | None = None,
    virtual_share: float | None = None,
    overwrite: bool = False,
) -> None:
    """The paper's grid world (Sec. IV.B): MaxEnt IRL of the reward; metrics, reward and Figure 4 in a run directory.

    Args:
        algo: ac-gan-irl, gan-irl or irl (the demonstrations alone).
        size: side of the square grid.
        demos: expert trajectories.
        length: cells per trajectory.
        seed: seeds the reward map, the experts and the generators.
        run_dir: where the run writes (default: runs/grid-ALGO-sSEED).
        iterations: MaxEnt IRL reward updates.
        learning_rate: Adam learning rate of the reward.
        generator_steps: ac-gan-irl: the AC generator's adversarial training interactions (default 30000).
        gan_steps: gan-irl: the noise GAN's steps (default 3000).
        virtual: virtual trajectories (default 50).
        virtual_share: share of the expert set's weight on the virtual trajectories (default 0.5).
        overwrite: replace a non-empty run directory.
    """
    from acganirl.grid.experiment import format_grid_summary, grid_run_config, run_gridworld

    config = grid_run_config(algo, size, demos, length, seed, iterations, learning_rate, generator_steps, gan_steps,
                             virtual, virtual_share)
    run_dir = run_dir or Path("runs") / f"grid-{algo}-s{seed}"
    print(format_grid_summary(run_gridworld(config, run_dir, overwrite), run_dir))


def samples(
    run_dirs: Positional[tuple[Path, ...]],
    out: Path = Path("runs/sample-quality"),
    permutations: int = 200,
    max_pairs: int = 2_000,
    seed: int = 0,
    data_dir: Path | None = None,
) -> None:
    """How close each run's virtual samples D_vir, and its training demonstrations, come to the held-out experts.

    Args:
        run_dirs: ac-gan-irl or gan-irl run directories.
        out: where sample_quality.md, .csv and .png go.
        permutations: permutations of the MMD test (its smallest p-value is 1 / (1 + permutations)).
        max_pairs: pairs drawn from each set when it holds more.
        seed: seed of the draws, the permutations and the classifier.
        data_dir: folder with the shipped demos/ (default: the data/ folder of the installed acganirl package).
    """
    from acganirl.shipped_data import DEFAULT_DATA_DIR
    from acganirl.sample_quality import load_run_sets, sample_rows, write_report
    from acganirl.sample_quality.report import markdown

    if not run_dirs:
        raise UserError("give at least one run directory")
    if permutations < 1 or max_pairs < 10:
        raise UserError("permutations must be at least 1 and max_pairs at least 10")
    runs = [load_run_sets(run_dir, data_dir or DEFAULT_DATA_DIR) for run_dir in run_dirs]
    rows = sample_rows(runs, permutations=permutations, max_pairs=max_pairs, seed=seed)
    paths = write_report(runs, rows, out, seed=seed)
    print(markdown(rows))
    print("\n".join(f"  {kind}: {path}" for kind, path in paths.items()))


COMMANDS = {
    "demo": demo,
    "shipped": shipped_sets,
    "expert": expert,
    "rl": rl,
    "reward": reward,
    "retrain": retrain,
    "evaluate": evaluate,
    "demos-info": demos_info,
    "minari-export": minari_export,
    "minari-import": minari_import,
    "gridworld": gridworld,
    "samples": samples,
    "bench": bench,
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        if argv and argv[0] == "train":
            train(argv[1:])
        elif argv and argv[0] == "forecast":
            from acganirl.forecast.commands import main as forecast_main
            forecast_main(argv[1:])
        else:
            tyro.extras.subcommand_cli_from_dict(COMMANDS, args=argv, prog="acganirl",
                                                 description="commands: train (the IRL algorithms), forecast (vehicle forecasting), "
                                                             + ", ".join(COMMANDS))
    except UserError as exc:
        print(f"acganirl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("acganirl: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
