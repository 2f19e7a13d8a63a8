"""Train experts with the project's own learner, record and ship their demonstrations.

One training run per environment passes through every level of expertise that
is asked for: whenever a deterministic evaluation qualifies for a level not yet
captured, the current actor records 40 demonstrations (32 for training, 8 held
out) and is kept if they meet the level; training goes on until every level is captured.

Levels (``EXPERT_LEVELS``): the paper's experts ("about 1000, 600 and 850",
accepted when the mean demonstration return is within 10% of the target), and
strong experts (Hopper-v5 >= 2500, HalfCheetah-v5 >= 4000). Demonstration
recording steps are not interactions of any algorithm and are not counted.

Where the shipped files live, and how the manifest, demonstrations and expert
parameter files are read and written, is :mod:`acganirl.shipped_data`.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acganirl.config import AgentConfig, TrainConfig, to_dict
from acganirl.demos import Demonstrations, from_episodes
from acganirl.envs import make_env
from acganirl.errors import UserError
from acganirl.rl.learner import Learner
from acganirl.run_files import EXPERT_LEVELS as CAPTURED
from acganirl.rundir import package_versions, write_json
from acganirl.shipped_data import (DEFAULT_DATA_DIR, load_expert, manifest_path, read_manifest, save_expert,  # noqa: F401
                                   sha256, shipped, update_manifest)  # (load_expert, read_manifest, shipped: their old home)

N_DEMOS, N_HELDOUT = 40, 8
DEMO_SEED_OFFSET = 2_000_000
"""Demonstration episode i of an expert with seed s starts from ``reset(seed=DEMO_SEED_OFFSET + 1000 * s + i)``."""


@dataclass(frozen=True)
class ExpertLevel:
    """A level of expertise an expert's demonstrations must meet."""

    name: str
    """Suffix of the shipped set: ``""`` for the paper's level, ``"strong"`` for strong experts."""
    target: float
    """Target mean demonstration return."""
    band: float | None = 0.1
    """Accept when |mean - target| <= band * |target|; ``None``: accept when mean >= target."""
    worst: float | None = 0.5
    """With a band and a positive target: every episode must also return at least ``worst * target``,
    so that a mediocre expert is consistently mediocre rather than a mix of good runs and failures."""
    steady: float | None = None
    """Also ask that the episodes spread (max - min) by at most ``steady * mean``: the few-demo protocol
    draws one episode, which then stands for the expert only if the expert is steady."""

    def accepts(self, returns) -> bool:
        returns = np.atleast_1d(np.asarray(returns, np.float64))
        mean = returns.mean()
        steady = self.steady is None or bool(returns.max() - returns.min() <= self.steady * abs(mean))
        if self.band is None:
            return bool(mean >= self.target) and steady
        consistent = self.worst is None or self.target <= 0 or bool(returns.min() >= self.worst * self.target)
        return bool(abs(mean - self.target) <= self.band * abs(self.target)) and consistent and steady

    def describe(self) -> str:
        rule = f"mean >= {self.target:g}" if self.band is None else f"|mean - {self.target:g}| <= {self.band:g} * {abs(self.target):g}"
        if self.band is not None and self.worst is not None and self.target > 0:
            rule += f" and every episode >= {self.worst * self.target:g}"
        if self.steady is not None:
            rule += f" and max - min <= {self.steady:g} * mean"
        return rule

    def set_name(self, env_id: str) -> str:
        return f"{env_id}-{self.name}" if self.name else env_id


@dataclass(frozen=True)
class ExpertRecipe:
    """How to train an expert for one environment, and the levels to capture on the way."""

    levels: tuple[ExpertLevel, ...]
    max_steps: int
    td3: bool = True
    learning_starts: int = 10_000
    eval_every: int = 1_000
    train_every: int = 1_000
    """Env steps per update call (``TrainConfig.train_every``); 2 is TD3's published one update per step."""
    lr: float = 3e-4
    """Actor and critic learning rate."""


EXPERT_RECIPES: dict[str, ExpertRecipe] = {
    "InvertedPendulum-v5": ExpertRecipe((ExpertLevel("", 1000.0),), 60_000, td3=False, learning_starts=2_000),
    "Pendulum-v1": ExpertRecipe((ExpertLevel("", -200.0, band=None),), 60_000, td3=False, learning_starts=2_000),
    "Hopper-v5": ExpertRecipe((ExpertLevel("", 600.0), ExpertLevel("strong", 2500.0, band=None)), 1_000_000),
    # Near a return of 850, HalfCheetah's policies mix good runs with flips onto the back: a TD3 run
    # (seed 0, 81,000 interactions, evaluated every 1,000) never had 40 episodes that all reached 425.
    # Its paper level therefore asks only for the mean within 10%, as the paper's setting does.
    "HalfCheetah-v5": ExpertRecipe((ExpertLevel("", 850.0, worst=None), ExpertLevel("strong", 4000.0, band=None)),
                                   1_000_000),
    # One update call per 2 env steps (TD3's published schedule; the policy delay needs an even count) and
    # learning rate 1e-3 (TD3's published rate); BENCHMARKS.md ("Walker2d-v5 and Ant-v5 experts") has the runs.
    "Walker2d-v5": ExpertRecipe((ExpertLevel("strong", 4000.0, band=None, steady=0.25),), 1_000_000,
                                eval_every=5_000, train_every=2, lr=1e-3),
    "Ant-v5": ExpertRecipe((ExpertLevel("strong", 4000.0, band=None, steady=0.25),), 1_000_000,
                           eval_every=5_000, train_every=2, lr=1e-3),
}


def default_recipe(env_id: str, target: float | None) -> ExpertRecipe:
    if env_id in EXPERT_RECIPES and target is None:
        return EXPERT_RECIPES[env_id]
    if target is None:
        raise UserError(f"no expert recipe for {env_id}: give --target RETURN")
    return ExpertRecipe((ExpertLevel("", target, band=None),), 1_000_000)


def recipe_train_config(recipe: ExpertRecipe, env_id: str, seed: int, total_steps: int,
                        progress: bool = True) -> TrainConfig:
    """The learner settings of an expert recipe: what trains an expert from scratch on the true reward (and
    ``acganirl retrain --learner expert`` on a learned one)."""
    return TrainConfig(
        env_id=env_id, seed=seed, total_steps=total_steps,
        agent=AgentConfig(td3=recipe.td3, actor_lr=recipe.lr, critic_lr=recipe.lr), learning_starts=recipe.learning_starts,
        eval_every=recipe.eval_every, train_every=recipe.train_every, eval_episodes=5, progress=progress, normalize_obs=False,
    )


# --- recording ----------------------------------------------------------------------------------
def record_demos(policy, env_id: str, n_episodes: int | None, seed: int, env=None,
                 seed_offset: int = DEMO_SEED_OFFSET, max_transitions: int | None = None) -> Demonstrations:
    """Run ``policy`` deterministically for ``n_episodes`` episodes on ``env`` (default: a fresh one).

    Episode i starts from ``reset(seed=seed_offset + 1000 * seed + i)``. Pass a
    counted env to charge the episodes to a run's interactions. With
    ``max_transitions``, recording stops after that many steps in all (the last
    episode is cut and marked truncated); ``n_episodes`` may then be None.
    """
    if n_episodes is None and max_transitions is None:
        raise ValueError("give n_episodes, max_transitions or both")
    own_env = env is None
    env = make_env(env_id) if own_env else env
    from acganirl.rollout import episode_seeds, rollout

    episodes = rollout(policy, env, seeds=episode_seeds(seed_offset, seed, n_episodes), max_transitions=max_transitions)
    if own_env:
        env.close()
    return from_episodes(env_id, episodes)


# --- the expert run -----------------------------------------------------------------------------------
def train_expert(env_id: str, seed: int = 0, target: float | None = None, data_dir: Path = DEFAULT_DATA_DIR,
                 run_dir: str | None = None, max_steps: int | None = None, progress: bool = True,
                 resume: bool = False, levels: tuple[str, ...] | None = None) -> list[dict]:
    """Train until every level of the recipe (or those named in ``levels``) is captured; returns the manifest entries."""
    recipe = default_recipe(env_id, target)
    if levels is not None:
        known = {lv.name or "paper": lv for lv in recipe.levels}
        unknown = [name for name in levels if name not in known]
        if unknown:
            raise UserError(f"{env_id} has no expert level {unknown[0]!r}; its levels: {', '.join(known)}")
        recipe = dataclasses.replace(recipe, levels=tuple(lv for name, lv in known.items() if name in levels))
    config = recipe_train_config(recipe, env_id, seed, max_steps or recipe.max_steps, progress)
    pending = list(recipe.levels)
    entries: list[dict] = []
    started = time.perf_counter()
    command = "acganirl " + " ".join(sys.argv[1:]) if Path(sys.argv[0]).name == "acganirl" else " ".join(sys.argv)

    def on_evaluation(learner: Learner, row: dict) -> bool:
        for level in list(pending):  # levels are independent: a run may jump past a band and come back later
            if not level.accepts(row["eval_return_mean"]):  # cheap pre-check on the evaluation's mean
                continue
            demos = record_demos(learner.policy(), env_id, N_DEMOS, seed)
            if level.accepts(demos.returns):
                wall_time = learner.wall_time_before + time.perf_counter() - started  # includes time before a resume
                entries.append(ship(learner, level, demos, row, wall_time, data_dir, command))
                pending.remove(level)
            else:
                r = demos.returns
                print(f"{env_id} at {row['interactions']:,} interactions: the evaluation "
                      f"({row['eval_return_mean']:.1f}) passed the pre-check for {level.set_name(env_id)}, the "
                      f"{len(r)} recorded episodes did not (mean {r.mean():.1f}, {r.min():.1f} to {r.max():.1f}; "
                      f"the rule: {level.describe()}): training on", flush=True)
        return not pending

    if resume:
        learner = Learner.resume(run_dir, on_evaluation=on_evaluation)
        captured = _captured_levels(run_dir)  # shipped by this run already: never recorded and shipped again
        pending[:] = [lv for lv in pending if [lv.set_name(env_id), lv.target] not in captured]
        if not pending:
            return entries
        learner.stopped_early = False  # it stopped when the levels asked then were captured; these are new
        learner.extend(max(max_steps or 0, learner.config.total_steps))  # --max-steps raises a run's budget
    else:
        learner = Learner(config, run_dir=run_dir, on_evaluation=on_evaluation, overwrite=False)
    seen = len(learner.evaluations)
    learner.run()
    if pending:
        raise UserError(_not_captured(env_id, pending[0], learner, learner.evaluations[seen:], run_dir))
    return entries


def _captured_levels(run_dir) -> list[list]:
    path = Path(run_dir) / CAPTURED
    return json.loads(path.read_text()) if path.is_file() else []


def _not_captured(env_id: str, level: ExpertLevel, learner: Learner, evaluations: list[dict], run_dir) -> str:
    """Why ``level`` was not captured, in one line that names what to do."""
    budget = learner.config.total_steps
    if not evaluations:
        return (f"{env_id}: the run in {run_dir} had already spent its budget of {budget} interactions; "
                f"give --max-steps above {budget} to train on")
    best = max(row["eval_return_mean"] for row in evaluations)
    where = f"{env_id}: no expert at level {level.name or 'paper'} ({level.describe()}) within {budget} interactions"
    if level.accepts(best):
        return (f"{where}: evaluations reached it (best {best:.1f}), but the {N_DEMOS} episodes recorded at each "
                "did not meet the level")
    return f"{where} (best evaluation {best:.1f})"


def ship(learner: Learner, level: ExpertLevel, demos: Demonstrations, row: dict, wall_time: float,
         data_dir: Path, command: str) -> dict:
    """Write the expert's parameters, its demonstrations and its manifest entry."""
    env_id, seed = learner.config.env_id, learner.config.seed
    name = level.set_name(env_id)
    demo_path = demos.save(Path(data_dir) / "demos" / f"{name}.npz")
    expert_path = Path(data_dir) / "experts" / f"{name}.msgpack"
    save_expert(expert_path, learner.policy_params, learner.agent.low, learner.agent.high,
                learner.normalizer.stats(), env_id, learner.config.agent.hidden)
    _, _, split = demos.split(N_HELDOUT, seed)
    entry = {
        "name": name,
        "env_id": env_id,
        "level": level.name or "paper",
        "target": level.target,
        "acceptance": level.describe(),
        "demos": demo_path.name,
        "demos_sha256": sha256(demo_path),
        "expert": expert_path.name,
        "expert_sha256": sha256(expert_path),
        "n_episodes": demos.n_episodes,
        "returns": [round(float(r), 3) for r in demos.returns],
        "lengths": demos.lengths.tolist(),
        "mean_return": float(demos.returns.mean()),
        "std_return": float(demos.returns.std()),
        "split": split,
        "seed": seed,
        "demo_seeds": f"reset(seed={DEMO_SEED_OFFSET} + 1000 * {seed} + i), i = 0..{demos.n_episodes - 1}",
        "command": command,
        "versions": package_versions(),
        "training": {
            "algorithm": "td3" if learner.config.agent.td3 else "ddpg",
            "interactions": int(row["interactions"]),
            "eval_return_at_capture": float(row["eval_return_mean"]),
            "wall_time_s": round(wall_time, 1),
            "config": to_dict(learner.config),
        },
    }
    update_manifest(manifest_path(data_dir), entry)
    if learner.run_dir is not None:
        write_json(learner.run_dir.path / CAPTURED, [*_captured_levels(learner.run_dir.path), [name, level.target]])
    return entry
