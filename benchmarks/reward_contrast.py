"""How much more does the learned reward pay the expert than what a fresh policy finds on its own?

A retrain (``acganirl retrain RUN``) can only climb r_phi where r_phi rises toward the expert. This
reads an IRL run folder (its ``reward.msgpack``, the replay of its IRL phase in ``irl/checkpoint.pkl``,
its training demonstrations) and, optionally, retrain folders, and reports r_phi per step:

* on the run's training demonstrations;
* on the run's replay (every transition of the generator and of pi_k when pi_k continued the
  generator's data), binned by the true reward of each transition, and the rank correlation of
  r_phi with the true reward over the replay;
* on the last ``--last`` transitions of the run's own replay (pi_k's latest), binned by forward speed
  (the tasks of :data:`X_VELOCITY`), and the observations in which their mean differs most from the
  demonstrations' (in the demonstrations' std);
* on the last ``--last`` transitions of each retrain's replay, beside their true reward, forward
  speed and torso height (observation 0);
* with ``--policy-episodes N``, on N episodes of the run's saved final policy (``policy.msgpack``),
  the same columns: what r_phi pays the policy the run ended with, where its replay was not kept;
* with ``--other-runs RUN ...``, what each other run's reward pays the same retrain transitions and its own
  training demonstrations: whether a state the retrain found is overrated by this reward alone.

    python benchmarks/reward_contrast.py RUN_DIR [RUN_DIR/retrain-s1 ...] [--policy-episodes 5] --out RUN_DIR/reward_contrast.md
"""

from __future__ import annotations

import argparse
import json
import pickle
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from acganirl.envs import EVAL_SEED_OFFSET, make_env
from acganirl.pipeline_config import demo_split, read_pipeline_config
from acganirl.reward_export import load_reward
from acganirl.rl.buffer import ReplayBuffer
from acganirl.rollout import rollout
from acganirl.rundir import RunDir
from acganirl.shipped_data import load_expert

BINS = ((-np.inf, 0.5), (0.5, 1.5), (1.5, 2.5), (2.5, 3.5), (3.5, np.inf))
SPEED_BINS = ((-np.inf, 1.0), (1.0, 2.0), (2.0, 2.5), (2.5, 3.0), (3.0, 3.5), (3.5, np.inf))
X_VELOCITY = {"Hopper-v5": 5, "Walker2d-v5": 8, "HalfCheetah-v5": 8, "Ant-v5": 13}
"""The observation index of the torso's forward (x) velocity: the first of qvel, after qpos without x (and y)."""


def _replay(folder: Path) -> dict:
    """A learner folder's replay, oldest transition first (across the ring's wrap)."""
    buffer = ReplayBuffer.from_state_dict(pickle.loads((folder / "checkpoint.pkl").read_bytes())["buffer"])
    return {k: v for k, v in buffer.latest(buffer.size).items() if k in ("obs", "actions", "rewards")}


def _training_demos(run: Path):
    """The demonstrations the run trained on (its episodes, subsampled as it was), as the run rebuilt them."""
    return demo_split(read_pipeline_config(RunDir.open_existing(run)))[0]


def _policy_episodes(path: Path, env_id: str, seed: int, episodes: int) -> dict:
    """The transitions of ``episodes`` deterministic episodes of a saved policy, from the run's evaluation seeds."""
    policy, _ = load_expert(path, env_id)
    start = seed + EVAL_SEED_OFFSET
    runs = rollout(policy, make_env(env_id), seeds=range(start, start + episodes))
    return {k: np.concatenate([e[k] for e in runs]) for k in ("obs", "actions", "rewards")}


def _other_rewards_lines(runs: list[Path], samples: list[tuple[str, dict]]) -> list[str]:
    """A table: each other run's r_phi per step on its own training demonstrations and on each of ``samples``."""
    lines = ["", "| reward of | its training demonstrations | " + " | ".join(name for name, _ in samples) + " |",
             "|---|---|" + "---|" * len(samples)]
    for run in runs:
        reward = load_reward(run / "reward.msgpack")
        demos = _training_demos(run)
        cells = [f"{reward(d['obs'], d['actions']).mean():.2f}" for _, d in samples]
        lines.append(f"| {run.name} | {reward(demos.obs, demos.actions).mean():.2f} | " + " | ".join(cells) + " |")
    return lines


def _run_replay_lines(reward, replay: dict, demos, env_id: str, last: int) -> list[str]:
    """Table rows on the run's own replay (by true reward, and its last ``last`` by speed), then the
    paragraphs of the rank correlation and the widest observation gaps (after an empty line)."""
    lines = []
    r_replay = reward(replay["obs"], replay["actions"])
    for low, high in BINS:
        inside = (replay["rewards"] >= low) & (replay["rewards"] < high)
        if inside.any():
            lines.append(f"| run's replay, true reward in [{low:g}, {high:g}) | {inside.sum()} | "
                         f"{r_replay[inside].mean():.3f} | {replay['rewards'][inside].mean():.3f} |")
    rho = spearmanr(r_replay, replay["rewards"]).statistic
    speed = X_VELOCITY.get(env_id)
    latest = {k: v[-last:] for k, v in replay.items()}
    r_latest = r_replay[-last:]
    if speed is not None:
        v_latest = latest["obs"][:, speed]
        for low, high in SPEED_BINS:
            inside = (v_latest >= low) & (v_latest < high)
            if inside.any():
                lines.append(f"| run's last {len(r_latest)} transitions, x velocity in [{low:g}, {high:g}) | "
                             f"{inside.sum()} | {r_latest[inside].mean():.3f} | {latest['rewards'][inside].mean():.3f} |")
    gap = np.abs(latest["obs"].mean(0) - demos.obs.mean(0)) / np.maximum(demos.obs.std(0), 1e-8)
    widest = ", ".join(f"{i}: {gap[i]:.2f}" for i in np.argsort(-gap)[:4])
    return lines + ["", f"Rank correlation of r_phi with the true reward over the run's replay "
                        f"({len(r_replay)} transitions): {rho:.2f}.",
                    "", f"Observations whose mean over the run's last {len(r_latest)} transitions differs most from the "
                        f"training demonstrations', in the demonstrations' std (index: gap): {widest}."]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("retrains", type=Path, nargs="*")
    parser.add_argument("--last", type=int, default=5000)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--policy-episodes", type=int, default=0)
    parser.add_argument("--other-runs", type=Path, nargs="*", default=[])
    args = parser.parse_args()
    reward = load_reward(args.run / "reward.msgpack")
    config = json.loads((args.run / "config.json").read_text())
    demos = _training_demos(args.run)
    lines = [f"# r_phi of {args.run}", "", "| pairs | transitions | r_phi per step | true reward per step |",
             "|---|---|---|---|"]
    r_demo = reward(demos.obs, demos.actions)
    lines.append(f"| training demonstrations | {len(r_demo)} | {r_demo.mean():.3f} | {demos.rewards.mean():.3f} |")
    speed = X_VELOCITY.get(config["env_id"])
    if speed is not None:
        v_demo = demos.obs[:, speed]
        lines.append(f"| training demonstrations' x velocity {v_demo.mean():.2f} +- {v_demo.std():.2f}, "
                     f"height {demos.obs[:, 0].mean():.2f} | | | |")
    replay_file = args.run / "irl" / "checkpoint.pkl"
    run_lines = (_run_replay_lines(reward, _replay(args.run / "irl"), demos, config["env_id"], args.last)
                 if replay_file.exists() else ["", f"The run's replay was not kept ({replay_file} is missing): "
                                                   "only the demonstrations and the retrains are scored."])
    samples = [(f"{folder.name}, its last {args.last} transitions",
                {k: v[-args.last:] for k, v in _replay(folder).items()}) for folder in args.retrains]
    if args.policy_episodes:
        samples.append((f"the run's final policy, {args.policy_episodes} episodes",
                        _policy_episodes(args.run / "policy.msgpack", config["env_id"], config["seed"],
                                         args.policy_episodes)))
    rows = []
    for name, data in samples:
        r = reward(data["obs"], data["actions"])
        rows.append(f"| {name} | {len(r)} | {r.mean():.3f} | {data['rewards'].mean():.3f} ("
                    + ("" if speed is None else f"x velocity {data['obs'][:, speed].mean():.2f}, ")
                    + f"height {data['obs'][:, 0].mean():.2f}) |")
    table_end = next((i for i, line in enumerate(run_lines) if line == ""), len(run_lines))
    lines += run_lines[:table_end] + rows + run_lines[table_end:]
    if args.other_runs and samples:
        lines += _other_rewards_lines(args.other_runs, samples)
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out is not None:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
