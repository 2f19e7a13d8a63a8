"""One run of AC-GAN-IRL, GAN-IRL, IRL or behaviour cloning (paper Alg. 2), with every interaction counted.

=============  ==========================================================================
algo           phases (all environment steps on one :class:`InteractionCounter`)
=============  ==========================================================================
``ac-gan-irl`` 1. the AC generator: DDPG on the reward of a discriminator trained beside it
               against D_exp (``generator_steps`` interactions);
               2. D_vir: ``virtual_steps`` transitions of the trained actor mu_theta (counted);
               3. MaxEnt IRL on D = D_exp + D_vir (the rest of the budget).
``gan-irl``    1. a noise GAN trained on D_exp (no interactions); D_vir = ``virtual_steps``
               generated pairs; 3. as above.
``irl``        3. MaxEnt IRL on D_exp alone.
``bc``         behaviour cloning on D_exp (no interactions).
=============  ==========================================================================

The MaxEnt IRL phase (:mod:`acganirl.irl.reward`) is the same for the three IRL
algorithms: a fresh stochastic sampling policy pi_k (Gaussian around a fresh DDPG
actor; uniform before ``learning_starts``) with an empty buffer, improved by DDPG
on r_phi, with ``maxent.steps_per_update`` reward steps per policy update call.

Each algorithm's phases are listed in :mod:`acganirl.algorithms`; the config, its checks and the
demonstration split live in :mod:`acganirl.pipeline_config`.

The run directory (its files named in :mod:`acganirl.run_files`) holds ``config.json``,
``split.json`` (the training and held-out demonstration episodes, :func:`demo_split`),
``summary.json`` (:class:`~acganirl.summary.RunSummary`), ``metrics.csv`` (every
true-reward evaluation of every phase, with ``phase``, both the run's and the
phase's interactions and the run's wall seconds), ``learning_curve.png``, ``reward.msgpack`` (r_phi), ``policy.msgpack``
(pi_k's final actor), ``profile.json`` (each phase's wall time by component), and one
sub-directory per learner (``generator/``, ``irl/``) with its own checkpoints,
losses and episodes. ``resume`` continues a run from wherever it stopped.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
import time
from pathlib import Path

import jax
import numpy as np

from acganirl.adversarial.ac_generator import train_generator, virtual_episodes
from acganirl.adversarial.gan import NoiseGAN
from acganirl.algorithms import ALGOS, BC_PHASE, GENERATOR, IRL_PHASE, VIRTUAL, Algo, algorithm  # noqa: F401
from acganirl.bc import train_bc
from acganirl.config import TrainConfig, to_dict
from acganirl.demos import atomic_write_bytes, from_episodes
from acganirl.envs import EVAL_SEED_OFFSET, InteractionCounter, evaluate, make_env
from acganirl.errors import UserError
from acganirl.irl.probe import ProbedReward, ReadOnlyReward
from acganirl.irl.reward import MaxEntReward
from acganirl.pairs import PairScaler
from acganirl.pipeline_config import (HELDOUT_SHARE, PipelineConfig, check_pipeline_config, demo_split,  # noqa: F401
                                      extend_budget, read_extensions, read_pipeline_config)
from acganirl.rl.buffer import ReplayBuffer
from acganirl.rl.learner import Learner
from acganirl.rollout import episode_seeds
from acganirl.run_files import (EXTENSIONS, GENERATOR_DIR, IRL_DIR, IRL_START, LEARNING_CURVE, METRICS,  # noqa: F401
                                 POLICY, PROBE_DIR, PROFILE, REWARD, SPLIT, SUMMARY, VIRTUAL_DEMOS, VIRTUAL_META)
from acganirl.rundir import RunDir, write_json
from acganirl.shipped_data import DEFAULT_DATA_DIR, save_expert
from acganirl.summary import CloneResult, PolicyResult, RunSummary

VIRTUAL_SEED_OFFSET = 3_000_000
"""Start seeds of D_vir's episodes: apart from demonstration (2e6) and evaluation (1e6) seeds."""
PROBE_SEED_OFFSET = 4_000_000
"""The probe of a run with seed s has seed s + PROBE_SEED_OFFSET."""


def _pairs(demos) -> dict[str, np.ndarray]:
    """The (s, a) pairs of :class:`~acganirl.demos.Demonstrations`, float32."""
    return {"obs": np.asarray(demos.obs, np.float32), "actions": np.asarray(demos.actions, np.float32)}


class Pipeline:
    """Build with a config and a run directory; ``train()`` executes (or resumes) every phase and writes the summary."""

    def __init__(self, config: PipelineConfig, run_dir: str | Path, overwrite: bool = False, _resume: bool = False,
                 data_dir: Path = DEFAULT_DATA_DIR):
        check_pipeline_config(config)
        self.config = config
        env = make_env(config.env_id)  # an unknown env fails here, before anything is written
        self.demos, _, split = demo_split(config, data_dir)
        self.demo_transitions = ReplayBuffer.of_demonstrations(self.demos)  # a learner's demo_share samples these
        self.low, self.high = env.action_space.low, env.action_space.high
        self.scaler = PairScaler.from_data(self.demos.obs, self.low, self.high, config.pair_obs_dims)
        self.expert_return = config.expert_return if config.expert_return is not None else float(
            split["split_mean_return"] if config.expert_level == "set" else np.mean(split["train_returns"]))
        if overwrite and not _resume and Path(run_dir).is_dir():
            shutil.rmtree(run_dir)  # a fresh run must not pick up an old run's phases
        self.run_dir = RunDir.open_existing(run_dir) if _resume else RunDir.create(run_dir, to_dict(config))
        if not _resume:
            write_json(self.run_dir.path / SPLIT, split)
        self.counter = InteractionCounter()
        self.phase_interactions: dict[str, int] = {}
        self.phase_wall: dict[str, float] = {}
        self.phase_profile: dict[str, dict] = {}
        self.generator: Learner | None = None
        self.policy_learner: Learner | None = None
        self.reward: MaxEntReward | None = None
        self.irl_start = 0
        self.bc_result: CloneResult | None = None

    @classmethod
    def resume(cls, run_dir: str | Path, data_dir: Path = DEFAULT_DATA_DIR, total_steps: int | None = None) -> "Pipeline":
        """Continue the run in ``run_dir``; with ``total_steps`` above its budget, extend the budget
        (:func:`~acganirl.pipeline_config.extend_budget`: the extra interactions go to pi_k of the IRL
        phase, split with its probe by ``probe_share``, and the extension is recorded in ``extensions.json``
        and the summary)."""
        run = RunDir.open_existing(run_dir)
        config = read_pipeline_config(run)
        if total_steps is not None and total_steps != config.total_steps:
            config = extend_budget(run, config, total_steps)
        return cls(config, run_dir, _resume=True, data_dir=data_dir)

    # --- phases ---------------------------------------------------------------------------------
    def _rl_config(self, base: TrainConfig, steps: int) -> TrainConfig:
        c = self.config
        return base.replace(env_id=c.env_id, seed=c.seed, total_steps=steps, expert_return=self.expert_return,
                            expert_fraction=c.expert_fraction)

    def _learner(self, name: str, config: TrainConfig, reward_learner, on_evaluation=None) -> Learner:
        """A phase's learner: resumed from its checkpoint when there is one, else fresh."""
        return Learner.resume_or_start(config, str(self.run_dir.path / name), reward_learner=reward_learner,
                                       counter=self.counter, on_evaluation=on_evaluation,
                                       demonstrations=self.demo_transitions)

    def run_generator(self) -> None:
        """AC generator: DDPG on D's reward, D trained against D_exp on the generator's replay (Alg. 1)."""
        c = self.config
        start = self.counter.count
        self.generator, result = train_generator(self._rl_config(c.generator, c.generator_steps), c.generator_reward,
                                                 _pairs(self.demos), self.scaler, c.seed, counter=self.counter,
                                                 run_dir=self.run_dir.path / GENERATOR_DIR,
                                                 demonstrations=self.demo_transitions)
        self.phase_interactions[GENERATOR] = self.counter.count - start
        self.phase_wall[GENERATOR] = result.wall_time_s
        self.phase_profile[GENERATOR] = self.generator.profile.report(result.wall_time_s)

    def collect_virtual(self) -> dict[str, np.ndarray]:
        """D_vir from mu_theta (ac-gan-irl, counted) or from the noise GAN (gan-irl, no interactions)."""
        c = self.config
        path = self.run_dir.path / VIRTUAL_DEMOS
        meta_path = self.run_dir.path / VIRTUAL_META
        if path.exists() and meta_path.exists():
            meta = json.loads(meta_path.read_text())
            with np.load(path) as data:
                virtual = {"obs": data["obs"], "actions": data["actions"]}
            self.counter.count += meta["interactions"]
            self.phase_interactions[VIRTUAL] = meta["interactions"]
            self.phase_wall[VIRTUAL] = meta["wall_time_s"]
            return virtual
        start, t0 = self.counter.count, time.perf_counter()
        if algorithm(c.algo).virtual_source == "ac-generator":
            episodes = virtual_episodes(self.generator, c.env_id, seeds=episode_seeds(VIRTUAL_SEED_OFFSET, c.seed),
                                        max_transitions=c.virtual_steps)
            demos = from_episodes(c.env_id, episodes)
            virtual = {"obs": demos.obs, "actions": demos.actions}
            extra = {"returns": demos.returns.tolist(), "lengths": demos.lengths.tolist()}
        else:
            gan = NoiseGAN(c.gan, self.scaler, self.scaler.obs_width, self.demos.actions.shape[1])
            rng = np.random.default_rng([c.seed, 4])
            state, history = gan.train(gan.init(jax.random.key(c.seed)), _pairs(self.demos), rng)
            virtual = gan.sample(state, c.virtual_steps, c.seed)
            extra = {"gan_history": history}
        interactions = self.counter.count - start
        wall = time.perf_counter() - t0
        buf = io.BytesIO()
        np.savez_compressed(buf, **virtual)
        atomic_write_bytes(path, buf.getvalue())
        write_json(meta_path, {"interactions": interactions, "wall_time_s": wall, "n_pairs": len(virtual["obs"]), **extra})
        self.phase_interactions[VIRTUAL] = interactions
        self.phase_wall[VIRTUAL] = wall
        return virtual

    def run_irl(self, virtual: dict[str, np.ndarray] | None) -> None:
        """MaxEnt IRL: pi_k on r_phi, r_phi on D_exp + D_vir vs pi_k's replay (Alg. 2, second loop)."""
        c = self.config
        start = self.counter.count
        remaining = c.total_steps - start
        if remaining <= 0:
            raise UserError(f"the generator and D_vir spent the whole budget ({start} of {c.total_steps} interactions)")
        self.reward = MaxEntReward(c.maxent, _pairs(self.demos), self.scaler, c.seed, virtual=virtual)

        def stop(learner: Learner, row: dict) -> bool:
            return c.stop_at_expert and learner.interactions_to_expert is not None

        start_file = self.run_dir.path / IRL_START
        if not start_file.exists():
            write_json(start_file, {"interactions": start})
        self.irl_start = json.loads(start_file.read_text())["interactions"]
        fresh = not (self.run_dir.path / IRL_DIR / RunDir.CHECKPOINT).exists()
        probe_budget = round(c.probe_share * remaining)
        policy_config = self._rl_config(c.policy, remaining - probe_budget)
        if c.warm_start_replay and self.generator is not None:
            policy_config = policy_config.replace(learning_starts=0)  # it acts with the copied policy at once
        reward_learner = self.reward
        first_update = max(-(-policy_config.learning_starts // policy_config.train_every), 1) * policy_config.train_every
        if probe_budget and remaining - probe_budget < first_update:
            raise UserError(f"probe_share={c.probe_share} leaves pi_k {remaining - probe_budget} interactions, fewer than "
                            f"its first update at {first_update}: the probe steps only at pi_k's updates")
        if probe_budget:
            reward_learner = ProbedReward(self.reward, self._probe(probe_budget, fresh), remaining - probe_budget)
        self.policy_learner = self._learner(IRL_DIR, policy_config, reward_learner, stop)
        if probe_budget:
            reward_learner.policy = self.policy_learner
        self.policy_learner.extend(remaining - probe_budget)  # a resumed run whose budget was raised (Pipeline.resume)
        if fresh and c.warm_start and self.generator is not None:
            self._warm_start(self.policy_learner)
        result = self.policy_learner.run()
        self.phase_interactions[IRL_PHASE] = self.counter.count - self.irl_start
        self.phase_wall[IRL_PHASE] = result.wall_time_s
        self.phase_profile[IRL_PHASE] = self.policy_learner.profile.report(result.wall_time_s)

    def _probe(self, budget: int, fresh: bool) -> Learner:
        """The probe of ``probe_share`` (:mod:`acganirl.irl.probe`): pi_k's settings from scratch, with its own
        seed, evaluated every 5 of pi_k's evaluation intervals (of its own steps), checkpointed only inside pi_k's
        checkpoint."""
        c = self.config
        config = self._rl_config(c.policy, budget).replace(seed=c.seed + PROBE_SEED_OFFSET, eval_every=5 * c.policy.eval_every,
                                                            checkpoint_every=budget + 1, progress=False)
        return Learner(config, run_dir=str(self.run_dir.path / PROBE_DIR), reward_learner=ReadOnlyReward(self.reward),
                       counter=self.counter, overwrite=fresh, _resume=not fresh, demonstrations=self.demo_transitions)

    def _warm_start(self, learner: Learner) -> None:
        """pi_k starts as the generator's actor-critic, and r_phi first trains against the generator's replay.

        Actor, critic and their targets are copied (the optimisers start fresh); where the generator keeps an
        average of its actor (``policy_average``), that average, its policy, is pi_k's actor. Copying the actor
        alone was not enough: on HalfCheetah-v5 the fresh critic's first update call undid it
        (532 -> -555). r_phi then takes ``maxent.warmup_steps`` steps on D_exp + D_vir against the
        generator's buffer (samples of earlier policies, each with its stored density), so that pi_k's
        first updates follow a reward that already tells the demonstrations from the generator's pairs.
        With ``critic_warmup_steps``, the copied critic is then fitted to r_phi on the generator's buffer before
        the actor takes a step.
        """
        generator = self.generator
        start = time.perf_counter()
        copy = lambda tree: jax.tree.map(jax.numpy.copy, tree)  # noqa: E731
        g = generator.state
        actor, actor_target = g.actor_params, g.actor_target
        if generator.actor_average is not None:  # the generator's policy is its actor's average: pi_k starts there
            actor = actor_target = generator.actor_average
        learner.state = learner.state.replace(actor_params=copy(actor), actor_target=copy(actor_target),
                                              critic_params=copy(g.critic_params), critic_target=copy(g.critic_target))
        if learner.actor_average is not None:
            learner.actor_average = jax.tree.map(np.array, actor)
        learner.normalizer.load_state_dict(generator.normalizer.state_dict())
        if self.config.warm_start_replay:  # pi_k's replay begins with the generator's, room for its own after it
            capacity = min(learner.config.buffer_size, generator.buffer.size + learner.config.total_steps)
            learner.buffer = ReplayBuffer.from_state_dict(generator.buffer.state_dict()).resized(capacity)  # a copy
        with learner.profile.time("reward_update"):
            for _ in range(-(-self.config.maxent.warmup_steps // self.config.maxent.steps_per_update)):
                self.reward.update(generator.buffer, generator.behaviour_log_prob)
        self.reward.restart_average()
        learner.reward_params = self.reward.params
        if self.config.critic_warmup_steps:
            learner.warm_up_critic(self.config.critic_warmup_steps, generator.buffer)
        learner.wall_time_before += time.perf_counter() - start  # the warm start is part of the IRL phase's clock

    def run_bc(self) -> None:
        """Behaviour cloning on D_exp, evaluated once (no interactions)."""
        c = self.config
        t0 = time.perf_counter()
        policy, history = train_bc(c.bc, _pairs(self.demos), self.scaler.replace(obs_dims=None), self.low, self.high,
                                   c.seed)  # a policy: every observation dimension
        ev = evaluate(policy, make_env(c.env_id), c.policy.eval_episodes, c.seed + EVAL_SEED_OFFSET)
        self.phase_wall[BC_PHASE] = time.perf_counter() - t0
        self.bc_result = CloneResult.from_evaluation(ev.mean, ev.std, history[-1]["bc_loss"],
                                                     c.expert_fraction * self.expert_return)
        self.phase_interactions[BC_PHASE] = 0

    def train(self) -> RunSummary:
        """Every phase of the algorithm, then ``summary.json``, ``metrics.csv``, the reward and the figure."""
        c = self.config
        algo = algorithm(c.algo)
        if BC_PHASE in algo.phases:
            self.run_bc()
        if algo.has_generator:
            self.run_generator()
        if algo.has_irl_phase:
            virtual = self.collect_virtual() if algo.makes_virtual and c.virtual_steps > 0 else None
            self.run_irl(virtual)
            from acganirl.reward_export import save_reward

            save_reward(self.run_dir.path / REWARD, self.reward, c.env_id)
            self.save_policy(self.policy_learner)
        summary = self.summary()
        # Learner phases by component (acganirl.rl.profile); D_vir and BC as one wall time each.
        others = {phase: {"wall_time_s": wall} for phase, wall in self.phase_wall.items() if phase not in self.phase_profile}
        write_json(self.run_dir.path / PROFILE, {**self.phase_profile, **others})
        summary.save(self.run_dir.path / SUMMARY)
        self.write_metrics()
        if algo.has_irl_phase:
            from acganirl.plots import plot_learning_curve

            plot_learning_curve(self.run_dir.path / METRICS, self.run_dir.path / LEARNING_CURVE,
                                title=f"{c.algo} on {c.env_id} (seed {c.seed})", expert_return=self.expert_return)
        return summary

    def save_policy(self, learner: Learner) -> None:
        """pi_k's final deterministic actor as ``policy.msgpack`` (``acganirl evaluate`` reads it): the policy a
        user gets, the last one trained, chosen without the true reward."""
        stats = learner.normalizer.stats()
        save_expert(self.run_dir.path / POLICY, learner.policy_params, learner.agent.low, learner.agent.high,
                    stats, self.config.env_id, learner.config.agent.hidden)

    def run(self) -> dict:
        """:meth:`train`, returning the summary as ``summary.json`` holds it."""
        return self.train().to_dict()

    # --- outputs -------------------------------------------------------------------------------
    def summary(self) -> RunSummary:
        """The run's summary from its finished phases."""
        c = self.config
        extensions = read_extensions(self.run_dir.path)
        if self.bc_result is not None:
            policy, generator = self.bc_result, None
        else:
            policy = _policy_result(self.policy_learner, c.total_steps, phase_start=self.irl_start)
            generator = (None if self.generator is None
                         else _policy_result(self.generator, c.generator_steps, phase_start=None))
        return RunSummary(algo=c.algo, env_id=c.env_id, seed=c.seed, budget=c.total_steps,
                          expert_return=self.expert_return, expert_fraction=c.expert_fraction,
                          eval_every=c.policy.eval_every, total_interactions=self.counter.count,
                          phase_interactions=dict(self.phase_interactions), phase_wall_time_s=dict(self.phase_wall),
                          policy=policy, generator=generator,
                          budget_extended_from=None if extensions is None else tuple(e["from"] for e in extensions))

    def write_metrics(self) -> None:
        fields = ["phase", "interactions", "phase_interactions", "eval_return_mean", "eval_return_std",
                  "eval_length_mean", "critic_loss", "actor_loss", "q_mean", "disc_loss", "disc_accuracy_expert",
                  "disc_accuracy_generated", "disc_entropy", "gen_reward_mean", "reward_loss", "reward_expert_mean",
                  "reward_sample_mean", "reward_ess", "wall_time_s"]
        rows = []
        earlier = sum(w for phase, w in self.phase_wall.items() if phase != IRL_PHASE)  # before the IRL phase
        for phase, learner, start, wall_before in ((GENERATOR, self.generator, 0, 0.0),
                                                   (IRL_PHASE, self.policy_learner, self.irl_start, earlier)):
            if learner is None:
                continue
            for row in learner.evaluations:
                wall = row.get("wall_time_s")  # the run's wall clock at the evaluation (absent in older runs)
                rows.append({"phase": phase, **row, "phase_interactions": row["interactions"] - start,
                             "wall_time_s": None if wall is None else wall_before + wall})
        if self.bc_result is not None:
            rows.append({"phase": BC_PHASE, "interactions": 0, "phase_interactions": 0,
                         "eval_return_mean": self.bc_result.final_return, "eval_return_std": self.bc_result.return_std,
                         "wall_time_s": self.phase_wall.get(BC_PHASE)})
        text = io.StringIO()
        writer = csv.DictWriter(text, fields, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_bytes(self.run_dir.path / METRICS, text.getvalue().encode())


def _policy_result(learner: Learner, budget: int, phase_start: int | None) -> PolicyResult:
    returns = [row["eval_return_mean"] for row in learner.evaluations]
    return PolicyResult.from_returns(returns, learner.interactions_to_expert, budget, phase_start)


def run_pipeline(config: PipelineConfig, run_dir: str | Path, overwrite: bool = False) -> dict:
    """Run ``config`` in ``run_dir``; the summary as ``summary.json`` holds it."""
    return Pipeline(config, run_dir, overwrite=overwrite).run()


def resume_pipeline(run_dir: str | Path) -> dict:
    """Continue the run in ``run_dir`` from wherever it stopped; the summary as ``summary.json`` holds it."""
    return Pipeline.resume(run_dir).run()
