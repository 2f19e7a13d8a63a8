"""The learned reward r_phi as a product: save, load, wrap an env with it, retrain a policy on it.

A reward file (``reward.msgpack``) holds the network's parameters and
architecture, the pair scaling it was trained with, and the env id. The network
is r_phi, or (``"kind": "discriminator"``, :func:`save_discriminator_reward`) an AC
generator's D read as the reward the generator was paid, GAIL's and DAC's kind of
reward, so that both retrain alike. Loaded, it
is a plain callable ``reward(obs, action) -> r`` on batches in the environment's
units, and :class:`LearnedRewardWrapper` puts it into any Gymnasium env.
``retrain`` trains a fresh policy from scratch on the frozen reward and
reports its true-reward return: the test that IRL recovered a reward, not only
a policy. :func:`reward_check` then says whether r_phi pays what the new policy
does more than the demonstrations (a state r_phi overrates).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import gymnasium as gym
import jax
import numpy as np
from flax import serialization

from acganirl.adversarial.discriminator import Discriminator, reward_from_logits
from acganirl.config import GeneratorRewardConfig, TrainConfig
from acganirl.demos import atomic_write_bytes
from acganirl.errors import UserError
from acganirl.irl.reward import RewardNet, read_reward
from acganirl.pairs import PairScaler
from acganirl.retrain_record import overrates, record_reward, require_same_reward, reward_digest
from acganirl.run_files import (CHECKPOINT, CONFIG, RETRAIN_LEARNERS, REWARD, REWARD_CHECK, REWARD_FROM,
                                retrain_folder_name)


def save_reward(path: str | os.PathLike, reward, env_id: str) -> None:
    """Write a :class:`~acganirl.irl.reward.MaxEntReward`'s current r_phi."""
    cfg = reward.config
    payload = {
        "format": "acganirl-reward-1",
        "env_id": env_id,
        "network": {"hidden": list(cfg.hidden), "output": cfg.output, "state_only": cfg.state_only,
                    "ensemble": cfg.ensemble},
        "scaler": reward.scaler.to_dict(),
        "params": jax.device_get(reward.params),
    }
    atomic_write_bytes(Path(path), serialization.msgpack_serialize(payload))


def save_discriminator_reward(path: str | os.PathLike, params, config: GeneratorRewardConfig, scaler: PairScaler,
                              env_id: str) -> None:
    """Write an AC generator's D (its parameters ``params``, trained with ``config``) as the reward it paid the
    generator: ``reward_from_logits`` of D's logit in ``config.reward_form``."""
    payload = {
        "format": "acganirl-reward-1",
        "env_id": env_id,
        "network": {"kind": "discriminator", "hidden": list(config.discriminator.hidden),
                    "reward_form": config.reward_form},
        "scaler": scaler.to_dict(),
        "params": jax.device_get(params),
    }
    atomic_write_bytes(Path(path), serialization.msgpack_serialize(payload))


class LearnedReward:
    """r_phi(s, a) (or a generator's D reward) on raw observations and actions; jitted, batched or single."""

    def __init__(self, params, network: dict, scaler: PairScaler, env_id: str):
        self.env_id = env_id
        self.params = params
        self.kind = network.get("kind", "r_phi")  # files written before D could be saved hold r_phi
        if self.kind == "discriminator":
            self.net, self.reward_form = Discriminator(tuple(network["hidden"])), network["reward_form"]
            reward_from_logits(np.zeros(1), self.reward_form)  # an unknown form fails at load, not in training
        elif self.kind == "r_phi":
            self.net = RewardNet(tuple(network["hidden"]), network["output"], bool(network["state_only"]))
            self.heads = int(network.get("ensemble", 1))  # files written before ensembles hold one network
        else:
            raise ValueError(f"unknown reward network kind {self.kind!r}")
        self.scaler = scaler
        self._apply = jax.jit(self.reward_fn)

    def reward_fn(self, params, obs, action, next_obs=None):
        """The :data:`acganirl.rl.ddpg.RewardFn` form, for training on the frozen reward (an ensemble's mean)."""
        obs, action = self.scaler.obs(obs), self.scaler.actions(action)
        if self.kind == "discriminator":
            return reward_from_logits(self.net.apply(params, obs, action), self.reward_form)
        return read_reward(self.net, params, obs, action, self.heads)

    def __call__(self, obs, action, chunk: int = 8192) -> np.ndarray:
        """r_phi of one pair or a batch; a batch is scored ``chunk`` pairs at a time (bounded memory, few shapes)."""
        obs, action = np.asarray(obs, np.float32), np.asarray(action, np.float32)
        single = obs.ndim == 1
        obs, action = obs.reshape(-1, obs.shape[-1]), action.reshape(-1, action.shape[-1])
        r = np.concatenate([np.asarray(self._apply(self.params, obs[i:i + chunk], action[i:i + chunk]))
                            for i in range(0, len(obs), chunk)] or [np.zeros(0, np.float32)])
        return r[0] if single else r


def load_reward(path: str | os.PathLike, env_id: str | None = None) -> LearnedReward:
    """r_phi from a reward file; with ``env_id``, a file learned on another env is an error."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"reward file {path} does not exist")
    try:
        payload = serialization.msgpack_restore(path.read_bytes())
        if payload.get("format") != "acganirl-reward-1":
            raise ValueError("not an acganirl reward file")
        reward = LearnedReward(payload["params"], payload["network"], PairScaler.from_dict(payload["scaler"]),
                               payload["env_id"])
    except Exception as exc:  # msgpack raises several types for damaged bytes
        raise UserError(f"reward file {path} is corrupt or not a reward file ({type(exc).__name__})") from None
    if env_id is not None and reward.env_id != env_id:
        raise UserError(f"reward file {path} is for {reward.env_id}, not {env_id}")
    return reward


class LearnedRewardWrapper(gym.Wrapper):
    """Replace an env's reward by r_phi(s, a); the true reward stays in ``info["true_reward"]``."""

    def __init__(self, env: gym.Env, reward: LearnedReward):
        super().__init__(env)
        self.reward = reward
        self._obs = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        obs, true_reward, terminated, truncated, info = self.env.step(action)
        r = float(self.reward(self._obs, action))
        self._obs = obs
        return obs, r, terminated, truncated, {**info, "true_reward": true_reward}


def find_reward(run_dir: str | os.PathLike) -> Path:
    """The reward file of an IRL run folder (or ``run_dir`` itself, a reward file)."""
    path = Path(run_dir)
    path = path if path.is_file() else path / REWARD
    if not path.is_file():
        raise UserError(f"no learned reward at {path}: is {run_dir} a finished IRL run directory?")
    return path


def run_policy_config(run_dir: str | os.PathLike, learner: str = "policy") -> TrainConfig | None:
    """pi_k's (or with ``learner="generator"`` the AC generator's) settings in an IRL run folder's
    ``config.json``; None for a bare reward file or a folder without one."""
    from acganirl.config import from_dict

    if learner not in ("policy", "generator"):  # the expert recipe is not in the run's config: expert_learner_config
        raise UserError(f"a run folder's config.json has the settings of the policy and the generator, not {learner!r}")
    path = Path(run_dir) / CONFIG
    if not path.is_file():
        return None
    try:
        return from_dict(TrainConfig, json.loads(path.read_text())[learner])
    except (KeyError, TypeError, ValueError) as exc:
        whose = "pi_k" if learner == "policy" else f"the {learner}"
        raise UserError(f"{path} has no readable {whose} settings ({type(exc).__name__}: {exc})") from None


def expert_learner_config(run_dir: str | os.PathLike, env_id: str) -> TrainConfig:
    """The learner that trains ``env_id``'s expert from scratch on the true reward (its recipe in
    :data:`~acganirl.experts.EXPERT_RECIPES`), evaluated as the run evaluates pi_k (its ``eval_every`` and
    ``eval_episodes``), so that its curve is read as the other retrains' are."""
    from acganirl.experts import EXPERT_RECIPES, recipe_train_config

    if env_id not in EXPERT_RECIPES:
        raise UserError(f"no expert recipe for {env_id}: retrain with --learner policy or generator")
    config = recipe_train_config(EXPERT_RECIPES[env_id], env_id, seed=0, total_steps=1)
    policy = run_policy_config(run_dir, "policy")
    if policy is not None:
        config = config.replace(eval_every=policy.eval_every, eval_episodes=policy.eval_episodes)
    return config


def retrain(run_dir: str | os.PathLike, steps: int, seed: int, out: str | os.PathLike | None = None,
            config: TrainConfig | None = None, progress: bool = True, learner: str = "policy",
            demo_share: float = 0.0):
    """A fresh policy on the frozen r_phi of ``run_dir``, evaluated on the true reward.

    Its settings are ``config``, else pi_k's in the run's ``config.json`` (the backbone, layout and
    policy average that learned on this reward during the run; ``learner="generator"``: the AC
    generator's, the phase that learned from scratch; ``learner="expert"``: the env's expert recipe,
    what learns the task from scratch on the true reward), else DDPG's defaults with 2,000
    random steps (a bare reward file). Nothing of the run's policy is copied: the actor and critic
    start from the new seed's initialisation. A retrain stopped before its budget resumes from its
    checkpoint in ``out`` (``steps`` above its budget extends it), unless the reward file changed since it
    started (:mod:`acganirl.retrain_record`). With ``demo_share``, that share of every policy batch comes from the
    run's training demonstrations, paid by r_phi (``TrainConfig.demo_share``). When it ends, ``out/reward_check.json`` holds
    :func:`reward_check` of its replay (where the run folder has its demonstrations).
    """
    from acganirl.rl.learner import Learner

    if learner not in RETRAIN_LEARNERS:
        raise UserError(f"unknown learner {learner!r}: use {', '.join(RETRAIN_LEARNERS)}")
    reward_path = find_reward(run_dir)
    reward = load_reward(reward_path)
    digest = reward_digest(reward_path)
    if config is None and learner == "expert":
        config = expert_learner_config(run_dir, reward.env_id)
    base = config or run_policy_config(run_dir, learner) or TrainConfig(learning_starts=2_000)
    cfg = base.replace(env_id=reward.env_id, seed=seed, total_steps=steps, progress=progress, demo_share=demo_share)
    out = Path(out or Path(run_dir) / retrain_folder_name(seed, learner, demo_share))
    demonstrations = training_transitions(run_dir) if demo_share else None
    if (out / CHECKPOINT).is_file():  # a stopped retrain goes on from its checkpoint; a larger budget extends it
        require_same_reward(out, reward_path, digest)
        fresh = Learner.resume(str(out), reward_fn=reward.reward_fn, reward_params=reward.params,
                               demonstrations=demonstrations)
        if fresh.config.seed != seed or fresh.config.env_id != reward.env_id:
            raise UserError(f"{out} is a retrain of {fresh.config.env_id} with seed {fresh.config.seed}, "
                            f"not {reward.env_id} with seed {seed}: move it away or retrain into another folder")
        if fresh.config.demo_share != demo_share:
            raise UserError(f"{out} is a retrain with demo_share {fresh.config.demo_share:g}, not {demo_share:g}: "
                            "move it away or retrain into another folder")
        if not (out / REWARD_FROM).is_file():  # made before the record: from now on it is held to this file
            record_reward(out, reward_path, digest)
        fresh.extend(max(steps, fresh.config.total_steps))
    else:
        fresh = Learner(cfg, run_dir=str(out), reward_fn=reward.reward_fn, reward_params=reward.params,
                        demonstrations=demonstrations)
        record_reward(out, reward_path, digest)
    result = fresh.run()
    try:
        check = reward_check(run_dir, reward, fresh.buffer, fresh.config.learning_starts)
    except UserError as exc:  # the retrain itself is done and kept: only the check is skipped
        check = {"skipped": str(exc)}
    if check is not None:
        write_reward_check(out, check)
    return fresh, result


def training_transitions(run_dir: str | os.PathLike):
    """The run's training demonstrations as a replay buffer (a retrain's ``demo_share``)."""
    from acganirl.pipeline_config import demo_split, read_pipeline_config
    from acganirl.rl.buffer import ReplayBuffer
    from acganirl.rundir import RunDir

    if not (Path(run_dir) / CONFIG).is_file():
        raise UserError(f"a retrain with a demonstration share needs the run folder's config.json: {run_dir} has none")
    demos, _, _ = demo_split(read_pipeline_config(RunDir.open_existing(run_dir)))
    return ReplayBuffer.of_demonstrations(demos)


CHECK_TRANSITIONS = 50_000
"""How many of a retrain's latest transitions :func:`reward_check` scores."""


def reward_check(run_dir: str | os.PathLike, reward: LearnedReward, buffer, learning_starts: int = 0,
                 last: int = CHECK_TRANSITIONS) -> dict | None:
    """r_phi per step on the run's training demonstrations and on the latest ``last`` transitions of a retrain's
    replay ``buffer`` (never its first ``learning_starts``, the random actions), each beside its true reward per
    step, and :func:`overrates` of the two; None for a bare reward file (no demonstrations) or a retrain that
    has not acted yet. A run whose demonstrations cannot be read again (a moved ``demos`` file) raises
    :class:`UserError`."""
    from acganirl.pipeline_config import demo_split, read_pipeline_config
    from acganirl.rundir import RunDir

    path = Path(run_dir)
    n = min(last, buffer.size - learning_starts)
    if not (path / CONFIG).is_file() or n <= 0:
        return None
    demos, _, _ = demo_split(read_pipeline_config(RunDir.open_existing(path)))
    latest = buffer.latest(n)
    check = {"demonstrations": {"transitions": len(demos.obs), "r_phi": float(reward(demos.obs, demos.actions).mean()),
                                "true_reward": float(np.mean(demos.rewards))},
             "retrain_latest": {"transitions": n, "r_phi": float(reward(latest["obs"], latest["actions"]).mean()),
                                "true_reward": float(latest["rewards"].mean())}}
    check["overrated"] = overrates(check["demonstrations"], check["retrain_latest"])
    return check


def write_reward_check(out: str | os.PathLike, check: dict) -> None:
    atomic_write_bytes(Path(out) / REWARD_CHECK, (json.dumps(check, indent=1) + "\n").encode())
