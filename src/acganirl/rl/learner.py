"""The thin host shell around the jitted DDPG/TD3 core: collect, update, evaluate, checkpoint.

Schedule (``t`` is the learner's own environment step count):

* every step: act (uniform random before ``learning_starts``, else mu(s) + noise),
  step the counted env, store the transition;
* when ``t >= learning_starts`` and ``t % train_every == 0``: first, with a
  :class:`RewardLearner`, its own update (the discriminator of the adversarial
  phase, or r_phi of the MaxEnt IRL phase); then one jitted call of
  ``train_every * updates_per_step`` gradient steps on a batch pre-sampled here,
  its rewards relabelled by the reward learner's current parameters;
* when ``t % eval_every == 0``: a deterministic evaluation on a separate env (not counted);
* at the first episode end after ``checkpoint_every`` steps: an atomic checkpoint.

Episode ``k`` of a run with seed ``s`` starts from ``reset(seed=episode_seed(s, k))``,
so the whole run is a function of its seed and a checkpoint at an episode
boundary needs no simulator state: a resumed run repeats the uninterrupted one
bit for bit.
"""

from __future__ import annotations

import dataclasses
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Protocol

import gymnasium as gym
import jax
import numpy as np
import optax
from tqdm.auto import tqdm

from acganirl import run_files
from acganirl.config import TrainConfig, demo_pairs, demo_share_error, from_dict, to_dict
from acganirl.envs import EVAL_SEED_OFFSET, InteractionCounter, evaluate, make_env, space_dims
from acganirl.errors import NonFiniteLoss, UserError
from acganirl.rl.buffer import ReplayBuffer
from acganirl.rl.ddpg import DDPG, ActorCriticState, RewardFn
from acganirl.rl.noise import LogProbFn, make_noise, uniform_log_prob
from acganirl.rl.normalizer import RunningNormalizer
from acganirl.rl.policy import HostActor
from acganirl.rl.profile import Profile
from acganirl.rundir import CsvLog, RunDir, write_json

METRIC_FIELDS = [
    "interactions", "learner_steps", "episodes", "eval_return_mean", "eval_return_std", "eval_length_mean",
    "train_return_recent", "critic_loss", "actor_loss", "q_mean", "wall_time_s",
]
EPISODE_FIELDS = ["interactions", "episode", "return", "length"]
LOSS_FIELDS = ["interactions", "learner_steps", "critic_loss", "actor_loss", "q_mean"]
ONLINE_RETURN = "eval_online_return_mean"
"""With ``policy_average``, the online actor's evaluation return, logged beside the average's."""


@jax.jit
def blend_average(online, average, rate):
    """average + rate * (online - average), leaf by leaf (``TrainConfig.policy_average``)."""
    return optax.incremental_update(online, average, rate)


class RewardLearner(Protocol):
    """A reward trained beside the policy from the learner's replay buffer.

    The learner calls ``update(buffer, log_prob)`` before each policy update call, with its
    replay buffer and :meth:`Learner.behaviour_log_prob`, and relabels the policy's batch
    with ``reward_fn(params, obs, action, next_obs)``.
    """

    metric_names: tuple[str, ...]
    params: Any

    def reward_fn(self, params, obs, action, next_obs): ...

    def update(self, buffer: ReplayBuffer, log_prob: LogProbFn | None = None) -> dict[str, float]: ...

    def state_dict(self) -> dict: ...

    def load_state_dict(self, state: dict) -> None: ...


def check_config(config: TrainConfig) -> None:
    """One-line errors for settings the loop cannot run with."""
    positive = ("total_steps", "buffer_size", "train_every", "eval_every", "eval_episodes", "checkpoint_every")
    for name in positive:
        if getattr(config, name) <= 0:
            raise UserError(f"{name} must be positive, got {getattr(config, name)}")
    if config.updates_per_step <= 0 or config.agent.batch_size <= 0 or config.learning_starts < 0:
        raise UserError("updates_per_step and batch_size must be positive and learning_starts non-negative")
    n = config.train_every * config.updates_per_step
    every = config.agent.actor_every
    if abs(n - round(n)) > 1e-9 or round(n) % every:
        raise UserError(f"train_every * updates_per_step = {n:g} must be a whole multiple of policy_delay = {every}")
    if config.policy_average is not None and not 0 < config.policy_average <= 1:
        raise UserError(f"policy_average must be in (0, 1], got {config.policy_average}")
    if (why := demo_share_error(config)) is not None:
        raise UserError(why)


def episode_seed(seed: int, episode: int) -> int:
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


@dataclass
class LearnerResult:
    """What a finished run reports (also written to ``result.json``)."""

    interactions: int
    budget: int
    final_eval_return: float | None
    best_eval_return: float | None
    interactions_to_expert: int | None
    reached_expert: bool
    wall_time_s: float
    steps_per_s: float
    stopped_early: bool

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


class Learner:
    """Off-policy RL on one env with the true reward or a learned one.

    >>> learner = Learner(TrainConfig(env_id="Pendulum-v1", total_steps=20_000), run_dir="runs/pendulum")
    >>> result = learner.run()
    >>> policy = learner.policy()         # numpy obs -> action, deterministic
    """

    def __init__(
        self,
        config: TrainConfig,
        env=None,
        run_dir: str | None = None,
        reward_fn: RewardFn | None = None,
        reward_params: Any = None,
        reward_learner: RewardLearner | None = None,
        counter: InteractionCounter | None = None,
        on_evaluation: Callable[["Learner", dict], bool] | None = None,
        overwrite: bool = False,
        demonstrations: ReplayBuffer | None = None,
        _resume: bool = False,
    ):
        check_config(config)
        if config.demo_share > 0 and (demonstrations is None or demonstrations.size == 0):
            raise UserError(f"demo_share {config.demo_share:g} needs demonstration transitions to sample from")
        self.config = config
        self.counter = counter or InteractionCounter()
        source = env if env is not None else config.env_id
        self.env = self.counter.wrap(make_env(source))
        self.eval_env = make_env(_spec_id(source) if isinstance(source, gym.Env) else source)
        obs_dim, act_dim = space_dims(self.env)
        low, high = self.env.action_space.low, self.env.action_space.high
        if reward_learner is not None and reward_fn is not None:
            raise ValueError("pass either a fixed reward_fn or a reward_learner, not both")
        self.reward_learner = reward_learner
        self.agent = DDPG(config.agent, obs_dim, low, high,
                          reward_fn=reward_learner.reward_fn if reward_learner is not None else reward_fn,
                          demo_rows=demo_pairs(config) if config.demo_share > 0 else 0)
        self.reward_params = reward_params
        self.on_evaluation = on_evaluation
        self.buffer = ReplayBuffer(min(config.buffer_size, config.total_steps), obs_dim, act_dim)
        self.demonstrations = demonstrations if config.demo_share > 0 else None
        self.normalizer = RunningNormalizer(obs_dim, config.normalize_obs)
        self.noise = make_noise(config.noise, self.agent.half_range, config.noise_scale, config.ou_theta)
        self.rng = np.random.default_rng(config.seed)
        self.state: ActorCriticState = self.agent.init(jax.random.key(config.seed))
        self.actor_average = None if config.policy_average is None else jax.tree.map(np.array, self.state.actor_params)
        self.t = 0
        self.episode = 0
        self.episode_return = 0.0
        self.episode_length = 0
        self.recent_returns: list[float] = []
        extra = list(reward_learner.metric_names) if reward_learner is not None else []
        self.last_losses = {name: np.nan for name in ["critic_loss", "actor_loss", "q_mean", *extra]}
        self.last_checkpoint_t = 0
        self.evaluations: list[dict] = []
        self.interactions_to_expert: int | None = None
        self.stopped_early = False
        self.finished = False
        self.wall_time_before = 0.0
        self.profile = Profile()
        self._run_start: float | None = None
        self._host_actor = self._online_actor = None
        self.run_dir = None
        self.metrics = self.episodes_log = self.losses_log = self.tb = None
        if run_dir is not None:
            self.run_dir = RunDir.open_existing(run_dir) if _resume else RunDir.create(run_dir, to_dict(config), overwrite)
            averaged = [ONLINE_RETURN] if self.evaluates_online else []
            self.metrics = CsvLog(self.run_dir.path / run_files.METRICS, METRIC_FIELDS + extra + averaged)
            self.episodes_log = CsvLog(self.run_dir.path / run_files.EPISODES, EPISODE_FIELDS)
            self.losses_log = CsvLog(self.run_dir.path / run_files.LOSSES, LOSS_FIELDS + extra)
        self.obs = self._reset_episode()

    # --- construction from a run directory ------------------------------------------------
    @classmethod
    def resume(cls, run_dir: str, env=None, **kwargs) -> "Learner":
        """Restore a run from its directory: parameters, optimisers, buffer, RNGs, counters."""
        run = RunDir.open_existing(run_dir)
        try:
            config = from_dict(TrainConfig, run.read_config())
        except (TypeError, ValueError) as exc:
            raise UserError(f"{run.path / run_files.CONFIG} is not a training config ({exc})") from None
        checkpoint = run.load_checkpoint()
        learner = cls(config, env=env, run_dir=run_dir, _resume=True, **kwargs)
        learner.load_state_dict(checkpoint)
        return learner

    @classmethod
    def resume_or_start(cls, config: TrainConfig, run_dir: str | None = None, **kwargs) -> "Learner":
        """The run in ``run_dir`` resumed from its checkpoint when it has one, else a fresh run of ``config``.

        A ``run_dir`` without a checkpoint (a run stopped before its first one) is deleted and
        started again; without ``run_dir`` the run keeps nothing on disk.
        """
        if run_dir is not None and (Path(run_dir) / RunDir.CHECKPOINT).exists():
            return cls.resume(str(run_dir), **kwargs)
        if run_dir is not None and Path(run_dir).exists():
            shutil.rmtree(run_dir)
        return cls(config, run_dir=None if run_dir is None else str(run_dir), **kwargs)

    def extend(self, total_steps: int) -> None:
        """Raise the budget to ``total_steps``, so that :meth:`run` goes on from where it ended.

        The replay buffer grows with it (to a capacity of at least ``min(buffer_size, total_steps)``).
        Nothing else in the loop reads the budget, so the extended run trains as a run given
        ``total_steps`` from the start does, with two exceptions: when the old budget ended
        mid-episode in a checkpoint written before episode positions were saved, the continuation
        starts a new episode (a newer one retakes the episode's steps and goes on), and when it
        was not a multiple of ``eval_every`` its final evaluation stays in the record (and
        counts for metric 1).
        """
        old = self.config.total_steps
        if total_steps < old:
            raise UserError(f"cannot shrink a run's budget from {old} to {total_steps} interactions")
        if total_steps > old and self.stopped_early:
            raise UserError(f"the run stopped early at {self.t} of {old} steps (an evaluation ended it): "
                            "there is nothing to extend")
        if total_steps > old:
            self.config = self.config.replace(total_steps=total_steps)
            if self.run_dir is not None:
                self.run_dir.write_config(to_dict(self.config))
        # Also when the budget was raised by a process killed before its next checkpoint: the
        # checkpoint then holds the old buffer and ``finished``, the config the new budget.
        needed = min(self.config.buffer_size, self.config.total_steps)  # never shrinks: a buffer seeded with an
        self.buffer = self.buffer.resized(max(needed, self.buffer.capacity))  # earlier phase's data keeps it
        if not self.stopped_early:
            self.finished = self.finished and self.t >= self.config.total_steps

    # --- policy ------------------------------------------------------------------------------
    @property
    def policy_params(self):
        """The run's policy's parameters: the actor's average with ``policy_average``, else the actor's."""
        return self.actor_average if self.actor_average is not None else self.state.actor_params

    @property
    def evaluates_online(self) -> bool:
        """Evaluations also score the online actor (``policy_average`` with ``evaluate_online``)."""
        return self.config.policy_average is not None and self.config.evaluate_online

    def policy(self) -> HostActor:
        """The run's deterministic policy (:attr:`policy_params`) as a numpy function obs -> action."""
        if self._host_actor is None:
            self._host_actor = HostActor(jax.device_get(self.policy_params), self.agent.low, self.agent.high,
                                         self.normalizer.stats())
        return self._host_actor

    def online_policy(self) -> HostActor:
        """The online actor mu_theta, which explores (the same as :meth:`policy` without ``policy_average``)."""
        if self.actor_average is None:
            return self.policy()
        if self._online_actor is None:
            self._online_actor = HostActor(jax.device_get(self.state.actor_params), self.agent.low, self.agent.high,
                                           self.normalizer.stats())
        return self._online_actor

    def _explore(self, obs) -> tuple[np.ndarray, float]:
        """The behaviour policy: an action and its log-density given ``obs``.

        Before ``learning_starts``: uniform on the box, log-density -sum log(high - low).
        Then mu(s) + noise, clipped to the box; the log-density is the noise's, before
        clipping (a clipped Gaussian has point masses on the box's faces, which no
        density describes; the MaxEnt phase's weights use the unclipped one).
        """
        if self.t < self.config.learning_starts:
            action = self.rng.uniform(self.agent.low, self.agent.high).astype(np.float32)
            return action, uniform_log_prob(self.agent.low, self.agent.high)
        noise = self.noise(self.rng)
        action = np.clip(self.online_policy()(obs) + noise, self.agent.low, self.agent.high).astype(np.float32)
        return action, self.noise.log_prob(noise)

    def behaviour_log_prob(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """log pi(a|s) of the current behaviour policy (:meth:`_explore`) at any pairs, e.g. demonstrations.

        Batched over the leading dims of ``obs`` [..., D] and ``actions`` [..., A] (raw units):
        uniform before ``learning_starts``, else the noise's density of a - mu(s), unclipped.
        """
        if self.t < self.config.learning_starts:
            return np.full(actions.shape[:-1], uniform_log_prob(self.agent.low, self.agent.high), np.float32)
        mean = self.online_policy()(obs.reshape(-1, obs.shape[-1])).reshape(actions.shape)
        return self.noise.log_prob_batch(actions - mean).astype(np.float32)

    # --- the loop ------------------------------------------------------------------------------
    def _reset_episode(self, update_stats: bool = True):
        self.noise.reset()
        self.episode_return, self.episode_length = 0.0, 0
        with self.profile.time("env"):
            obs, _ = self.env.reset(seed=episode_seed(self.config.seed, self.episode))
        if update_stats:
            self.normalizer.update(obs)
        return obs

    def step(self) -> bool:
        """One environment step (and whatever the schedule puts after it). Returns True at an episode end."""
        cfg = self.config
        t0 = time.perf_counter()  # three clock reads a step, not context managers: this is the hot loop
        action, log_prob = self._explore(self.obs)
        t1 = time.perf_counter()
        next_obs, reward, terminated, truncated, _ = self.env.step(action)
        t2 = time.perf_counter()
        self.buffer.add(self.obs, action, reward, next_obs, terminated, log_prob)
        self.normalizer.update(next_obs)
        seconds = self.profile.seconds
        seconds["act"] += t1 - t0
        seconds["env"] += t2 - t1
        seconds["buffer"] += time.perf_counter() - t2
        self.t += 1
        self.episode_return += float(reward)
        self.episode_length += 1
        self.obs = next_obs
        episode_over = terminated or truncated
        if episode_over:
            self.recent_returns = (self.recent_returns + [self.episode_return])[-10:]
            if self.episodes_log is not None:
                self.episodes_log.append({"interactions": self.counter.count, "episode": self.episode,
                                          "return": self.episode_return, "length": self.episode_length})
            self.episode += 1
            self.obs = self._reset_episode()
        if self.t >= cfg.learning_starts and self.t % cfg.train_every == 0:
            self.train(round(cfg.train_every * cfg.updates_per_step))
        if self.t % cfg.eval_every == 0:
            self.evaluate_and_log()
        if episode_over and self.run_dir is not None and self.t - self.last_checkpoint_t >= cfg.checkpoint_every:
            self.save_checkpoint()
        return episode_over

    def train(self, n_critic_steps: int) -> dict:
        """The reward learner's update, then one jitted call of ``n_critic_steps`` policy gradient steps."""
        reward_metrics = {}
        if self.reward_learner is not None:
            with self.profile.time("reward_update"):
                reward_metrics = self.reward_learner.update(self.buffer, self.behaviour_log_prob)
            self.reward_params = self.reward_learner.params
        with self.profile.time("buffer"):
            batch = self.sample_batch(n_critic_steps)
        with self.profile.time("policy_update"):
            self.state, metrics = self.agent.update(self.state, batch, self.normalizer.stats(), self.reward_params)
            metrics = {k: float(v) for k, v in jax.device_get(metrics).items()}
        metrics = metrics | reward_metrics
        if not all(np.isfinite(v) for v in metrics.values()):
            bad = ", ".join(f"{k}={v}" for k, v in metrics.items() if not np.isfinite(v))
            kept = f"; the last good checkpoint is in {self.run_dir.path}" if self.run_dir and self.run_dir.has_checkpoint() else ""
            raise NonFiniteLoss(f"non-finite loss at interaction {self.counter.count} ({bad}){kept}")
        self.last_losses = metrics
        if self.losses_log is not None:
            self.losses_log.append({"interactions": self.counter.count, "learner_steps": self.t, **metrics})
        if self.actor_average is not None:
            rate = 1.0 - (1.0 - self.config.policy_average) ** (n_critic_steps // self.config.agent.actor_every)
            self.actor_average = blend_average(self.state.actor_params, self.actor_average, rate)
        self._host_actor = self._online_actor = None
        return metrics

    def sample_batch(self, n_critic_steps: int) -> dict[str, np.ndarray]:
        """The pre-sampled batches of one update call: from the replay, with the first ``demo_share`` of every
        batch's pairs from the demonstrations."""
        shape = self.agent.batch_shape(n_critic_steps)
        batch = self.buffer.sample(self.rng, shape)
        if self.demonstrations is not None:
            k = demo_pairs(self.config)
            demos = self.demonstrations.sample(self.rng, (*shape[:-1], k))
            first_k = (slice(None),) * (len(shape) - 1) + (slice(0, k),)  # the batch axis, before any field's own
            for name, values in demos.items():
                batch[name][first_k] = values
        return batch

    def warm_up_critic(self, n_steps: int, buffer: ReplayBuffer | None = None, chunk: int = 1_000) -> dict:
        """``n_steps`` critic-only gradient steps on ``buffer`` (default: this learner's replay), relabelled with
        the current learned reward, in jitted calls of ``chunk`` steps (:meth:`~acganirl.rl.ddpg.DDPG.update_critic`);
        the actor is unchanged and no environment step is taken. Returns the last call's mean losses."""
        buffer = self.buffer if buffer is None else buffer
        metrics = {}
        for done in range(0, n_steps, chunk):
            batch = buffer.sample(self.rng, (min(chunk, n_steps - done), self.agent.config.batch_size))
            with self.profile.time("policy_update"):
                self.state, metrics = self.agent.update_critic(self.state, batch, self.normalizer.stats(),
                                                               self.reward_params)
                metrics = jax.device_get(metrics)  # waits for the call: the profile times its work, not its dispatch
        return {k: float(v) for k, v in metrics.items()}

    def evaluate_and_log(self) -> dict:
        cfg = self.config
        with self.profile.time("evaluation"):
            ev = evaluate(self.policy(), self.eval_env, cfg.eval_episodes, cfg.seed + EVAL_SEED_OFFSET)
        row = {
            "interactions": self.counter.count,
            "learner_steps": self.t,
            "episodes": self.episode,
            "eval_return_mean": ev.mean,
            "eval_return_std": ev.std,
            "eval_length_mean": float(ev.lengths.mean()),
            "train_return_recent": float(np.mean(self.recent_returns)) if self.recent_returns else np.nan,
            **self.last_losses,
            "wall_time_s": self.wall_time_s(),
        }
        if self.evaluates_online:
            with self.profile.time("evaluation"):
                online = evaluate(self.online_policy(), self.eval_env, cfg.eval_episodes, cfg.seed + EVAL_SEED_OFFSET)
            row[ONLINE_RETURN] = online.mean
        self.evaluations.append(row)
        if self.metrics is not None:
            self.metrics.append(row)
        if (cfg.expert_return is not None and self.interactions_to_expert is None
                and ev.mean >= cfg.expert_fraction * cfg.expert_return):
            self.interactions_to_expert = self.counter.count
        if self.tb is not None:
            for key in ("eval_return_mean", "train_return_recent", *self.last_losses):
                if np.isfinite(row[key]):
                    self.tb.add_scalar(key, row[key], self.counter.count)
        stop = cfg.stop_at_return is not None and ev.mean >= cfg.stop_at_return
        if self.on_evaluation is not None:
            stop = bool(self.on_evaluation(self, row)) or stop
        self.stopped_early = self.stopped_early or stop
        return row

    def wall_time_s(self) -> float:
        """Wall seconds of this run so far, the time before a resume included (evaluations' too)."""
        return self.wall_time_before + (time.perf_counter() - self._run_start if self._run_start is not None else 0.0)

    def run(self) -> LearnerResult:
        """Train until the budget is spent (or an evaluation stops the run); checkpoint; report."""
        cfg = self.config
        if self.finished:
            return self.result(0.0, 0.0)
        if self.run_dir is not None:
            from tensorboardX import SummaryWriter

            self.tb = SummaryWriter(str(self.run_dir.path / run_files.TENSORBOARD))
        start, start_t = time.perf_counter(), self.t
        self._run_start = start
        bar = tqdm(total=cfg.total_steps, initial=self.t, unit="step", disable=not cfg.progress,
                   desc=cfg.env_id, dynamic_ncols=True)
        try:
            while self.t < cfg.total_steps and not self.stopped_early:
                self.step()
                if self.t % 500 == 0 or self.t == cfg.total_steps:
                    rate = (self.t - start_t) / max(time.perf_counter() - start, 1e-9)
                    bar.n = self.t
                    last = self.evaluations[-1]["eval_return_mean"] if self.evaluations else float("nan")
                    bar.set_postfix(interactions=str(self.counter.count), sps=f"{rate:.0f}", eval_return=f"{last:.1f}")
                    if self.tb is not None:
                        self.tb.add_scalar("steps_per_s", rate, self.counter.count)
        finally:
            bar.close()
        if self.t % cfg.eval_every != 0 and not self.stopped_early:
            self.evaluate_and_log()  # the final evaluation at the end of the budget
        elapsed = time.perf_counter() - start
        result = self.result(elapsed, (self.t - start_t) / max(elapsed, 1e-9))
        self.finished = True
        if self.run_dir is not None:
            self.save_checkpoint(elapsed)
            self.run_dir.write_result(result.to_dict())
            write_json(self.run_dir.path / run_files.PROFILE, self.profile.report(result.wall_time_s))
            self.tb.close()
        return result

    def result(self, elapsed: float, rate: float) -> LearnerResult:
        returns = [row["eval_return_mean"] for row in self.evaluations]
        return LearnerResult(
            interactions=self.counter.count,
            budget=self.config.total_steps,
            final_eval_return=returns[-1] if returns else None,
            best_eval_return=max(returns) if returns else None,
            interactions_to_expert=self.interactions_to_expert,
            reached_expert=self.interactions_to_expert is not None,
            wall_time_s=self.wall_time_before + elapsed,
            steps_per_s=rate,
            stopped_early=self.stopped_early,
        )

    # --- checkpoints ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "agent": jax.device_get(self.state.replace(key=jax.random.key_data(self.state.key))),
            "actor_average": jax.device_get(self.actor_average),
            "buffer": self.buffer.state_dict(),
            "normalizer": self.normalizer.state_dict(),
            "noise": self.noise.state_dict(),
            "rng": self.rng.bit_generator.state,
            "t": self.t,
            "interactions": self.counter.count,
            "episode": self.episode,
            "episode_return": self.episode_return,
            "episode_length": self.episode_length,
            "recent_returns": list(self.recent_returns),
            "last_losses": dict(self.last_losses),
            "evaluations": list(self.evaluations),
            "interactions_to_expert": self.interactions_to_expert,
            "reward_learner": self.reward_learner.state_dict() if self.reward_learner is not None else None,
            "metric_rows": self.metrics.rows if self.metrics else 0,
            "loss_rows": self.losses_log.rows if self.losses_log else 0,
            "episode_rows": self.episodes_log.rows if self.episodes_log else 0,
            "stopped_early": self.stopped_early,
            "finished": self.finished,
        }

    def save_checkpoint(self, elapsed: float | None = None) -> None:
        """Written at an episode boundary (or at the end), so the next obs is a fresh reset. A learner saved
        inside another's checkpoint (a probe) is saved mid-episode: its resume retakes the episode's steps."""
        if elapsed is None:  # mid-run: the wall time of this session so far
            elapsed = self.wall_time_s() - self.wall_time_before
        start = time.perf_counter()
        state = self.state_dict()
        state["wall_time_s"] = self.wall_time_before + elapsed
        state["profile"] = dict(self.profile.seconds)  # without this write's own time, which follows
        self.run_dir.save_checkpoint(state)
        self.profile.seconds["checkpoint"] += time.perf_counter() - start
        self.last_checkpoint_t = self.t

    def load_state_dict(self, state: dict) -> None:
        try:
            agent = state["agent"]
            key = agent.key if jax.dtypes.issubdtype(agent.key.dtype, jax.dtypes.prng_key) \
                else jax.random.wrap_key_data(jax.numpy.asarray(agent.key))
            self.state = jax.tree.map(jax.numpy.asarray, agent.replace(key=None)).replace(key=key)
            if self.actor_average is not None:  # a checkpoint from before the average was kept: start it here
                average = state.get("actor_average")
                self.actor_average = jax.tree.map(np.array, self.state.actor_params if average is None else average)
            self.buffer = ReplayBuffer.from_state_dict(state["buffer"])
            self.normalizer.load_state_dict(state["normalizer"])
            self.noise.load_state_dict(state["noise"])
            self.rng.bit_generator.state = state["rng"]
            self.t, self.episode = state["t"], state["episode"]
            self.counter.count = state["interactions"]
            self.recent_returns = list(state["recent_returns"])
            self.last_losses = dict(state["last_losses"])
            self.evaluations = list(state["evaluations"])
            self.interactions_to_expert = state["interactions_to_expert"]
            self.stopped_early = state["stopped_early"]
            self.wall_time_before = state.get("wall_time_s", 0.0)
            # a checkpoint from before profiles were kept: its earlier time is one "unprofiled" component
            self.profile = Profile(state["profile"] if "profile" in state else {"unprofiled": self.wall_time_before})
            if self.reward_learner is not None:
                self.reward_learner.load_state_dict(state["reward_learner"])
                self.reward_params = self.reward_learner.params
        except (KeyError, TypeError, ValueError) as exc:
            raise UserError(f"checkpoint does not match this run ({type(exc).__name__}: {exc})") from None
        self.last_checkpoint_t = self.t
        if self.metrics is not None:
            self.metrics.truncate(state["metric_rows"])
            self.episodes_log.truncate(state["episode_rows"])
            self.losses_log.truncate(state.get("loss_rows", 0))
        self._host_actor = self._online_actor = None
        self.finished = state.get("finished", False)
        self.obs = self._reset_episode(update_stats=False)  # its stats were counted before the checkpoint
        if state.get("episode_length"):  # saved mid-episode (a probe, saved with pi_k): back to that step
            self._replay_episode(state["episode_length"], state["episode_return"])
            self.noise.load_state_dict(state["noise"])

    def _replay_episode(self, length: int, episode_return: float) -> None:
        """Retake the current episode's first ``length`` actions (the replay's latest) from its reset, past the
        interaction counter (they were counted before the checkpoint): the env is where the checkpoint left it.
        On an env that does not repeat them exactly, the resumed run starts a new episode instead."""
        latest = self.buffer.latest(length)
        env = self.env.env  # inside the counting wrapper
        obs = self.obs
        for action in latest["actions"]:
            obs, *_ = env.step(action)
        if len(latest["actions"]) == length and np.allclose(obs, latest["next_obs"][-1]):
            self.obs, self.episode_return, self.episode_length = obs, episode_return, length
        else:
            self.obs = self._reset_episode(update_stats=False)


def _spec_id(env: gym.Env) -> str:
    """The registered id of an env instance, to make its separate evaluation env."""
    if env.spec is None:
        raise UserError("an env instance without a registered spec cannot be copied for evaluation: "
                        "pass a zero-argument factory instead")
    return env.spec.id
