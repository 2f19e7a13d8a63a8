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

The run directory holds ``config.json``, ``split.json`` (the training and held-out
demonstration episodes, :func:`demo_split`), ``summary.json``, ``metrics.csv`` (every
true-reward evaluation of every phase, with ``phase`` and both the run's and the
phase's interactions), ``learning_curve.png``, ``reward.msgpack`` (r_phi), and one
sub-directory per learner (``generator/``, ``irl/``) with its own checkpoints,
losses and episodes. ``resume`` continues a run from wherever it stopped.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime as dt
import io
import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

import jax
import numpy as np

from acganirl.adversarial.gan import GANConfig, NoiseGAN
from acganirl.adversarial.generator_reward import DiscriminatorReward, GeneratorRewardConfig
from acganirl.bc import BCConfig, train_bc
from acganirl.config import TrainConfig, from_dict, to_dict
from acganirl.demos import Demonstrations, atomic_write_bytes, load_demos
from acganirl.envs import EVAL_SEED_OFFSET, InteractionCounter, evaluate, make_env
from acganirl.errors import UserError
from acganirl.experts import DEFAULT_DATA_DIR, record_demos, shipped
from acganirl.irl.reward import MaxEntConfig, MaxEntReward
from acganirl.pairs import PairScaler
from acganirl.rl.learner import Learner
from acganirl.rundir import RunDir, write_json

Algo = Literal["ac-gan-irl", "gan-irl", "irl", "bc"]
ALGOS = ("ac-gan-irl", "gan-irl", "irl", "bc")
VIRTUAL_SEED_OFFSET = 3_000_000
"""Start seeds of D_vir's episodes: apart from demonstration (2e6) and evaluation (1e6) seeds."""
EXTENSIONS = "extensions.json"
"""A run directory's record of budget extensions (:meth:`Pipeline.resume`)."""
HELDOUT_SHARE = 0.2
"""Share of the episodes of a user's demonstration file held out from training (:func:`demo_split`)."""


@dataclass(frozen=True)
class PipelineConfig:
    """One run of an algorithm on one env. ``env_id``, ``seed`` and budgets of the nested RL configs are set here."""

    algo: Algo = "ac-gan-irl"
    """ac-gan-irl, gan-irl, irl (MaxEnt IRL on the demonstrations alone) or bc (behaviour cloning)."""
    env_id: Annotated[str, tyro.conf.arg(aliases=("--env",))] = "InvertedPendulum-v5"
    """Any Gymnasium id with a Box action space."""
    seed: int = 0
    """Seeds every part of the run."""
    total_steps: Annotated[int, tyro.conf.arg(aliases=("--steps",))] = 60_000
    """Budget of the whole run in environment interactions, the generator's included."""
    demos: str | None = None
    """Demonstration file (.npz), part of it held out (:func:`demo_split`); default: the shipped set for ``env_id``."""
    n_demos: int = 32
    """Training demonstrations used (the first n episodes of the training split; the paper uses 32)."""
    expert_return: float | None = None
    """The expert's return for metric 1; default: the mean return of the training demonstrations."""
    expert_fraction: float = 1.0
    """Metric 1 counts an evaluation reaching this fraction of ``expert_return``."""
    stop_at_expert: bool = False
    """End the IRL phase at the first evaluation of pi_k that reaches the expert's return."""
    generator_steps: int = 20_000
    """ac-gan-irl: interactions of the AC generator's adversarial training."""
    generator: TrainConfig = field(default_factory=lambda: TrainConfig(learning_starts=2_000))
    """ac-gan-irl: the generator's DDPG settings (its total_steps is ``generator_steps``)."""
    generator_reward: GeneratorRewardConfig = field(default_factory=GeneratorRewardConfig)
    """ac-gan-irl: the discriminator that trains the generator and the reward form."""
    virtual_steps: int = 5_000
    """Size of D_vir in transitions: episodes of mu_theta, the last one cut (gan-irl: as many generated pairs).
    ac-gan-irl pays them in interactions."""
    gan: GANConfig = field(default_factory=GANConfig)
    """gan-irl: the noise GAN."""
    policy: TrainConfig = field(default_factory=lambda: TrainConfig(learning_starts=2_000, noise_scale=0.2))
    """The MaxEnt phase's sampling policy pi_k: DDPG settings and its Gaussian noise (its budget is the rest of the run's)."""
    maxent: MaxEntConfig = field(default_factory=MaxEntConfig)
    """r_phi and its MaxEnt updates, including the virtual-to-real mix ratio."""
    warm_start: bool = False
    """ac-gan-irl: start pi_k as the generator's actor-critic instead of from scratch (:meth:`Pipeline._warm_start`)."""
    bc: BCConfig = field(default_factory=BCConfig)
    """bc: the regression."""

    def replace(self, **changes) -> "PipelineConfig":
        return dataclasses.replace(self, **changes)


def check_pipeline_config(config: PipelineConfig) -> None:
    if config.algo not in ALGOS:
        raise UserError(f"unknown algorithm {config.algo!r}: choose one of {', '.join(ALGOS)}")
    if config.total_steps <= 0 or config.n_demos <= 0 or config.virtual_steps < 0:
        raise UserError("total_steps and n_demos must be positive and virtual_steps non-negative")
    if config.algo == "ac-gan-irl" and config.generator_steps >= config.total_steps:
        raise UserError(f"generator_steps={config.generator_steps} leaves nothing of total_steps={config.total_steps} "
                        "for the IRL phase")
    if config.algo == "ac-gan-irl" and config.warm_start and config.generator.agent != config.policy.agent:
        raise UserError("warm_start needs the same actor-critic settings (generator.agent and policy.agent)")
    if config.algo != "bc" and config.policy.noise != "gaussian":
        raise UserError("the MaxEnt phase needs action densities: policy.noise must be 'gaussian'")


def demo_split(config: PipelineConfig,
               data_dir: Path = DEFAULT_DATA_DIR) -> tuple[Demonstrations, Demonstrations, dict]:
    """(training, held-out, record): the first ``n_demos`` training episodes, the held-out ones that the
    algorithms never see, and both lists of episode indices in the file (a run's ``split.json``).

    Shipped sets keep their shipped split. A file of E episodes given with ``demos`` holds out
    max(1, floor(HELDOUT_SHARE * E)) episodes, drawn with the run's seed, but never so many that fewer
    than ``n_demos`` remain (none when E == n_demos).
    """
    if config.demos is not None:
        demos = load_demos(config.demos, env=make_env(config.env_id))
        spare = demos.n_episodes - config.n_demos
        n_heldout = min(max(1, int(HELDOUT_SHARE * demos.n_episodes)), spare) if spare > 0 else 0
        train, heldout, split = demos.split(n_heldout, config.seed)
        split = {"demos": str(config.demos), **split}
    else:
        try:
            train, heldout, entry = shipped(config.env_id, data_dir)
        except UserError as exc:
            raise UserError(f"{exc}; pass --demos PATH with demonstrations for {config.env_id}") from None
        split = {"demos": f"shipped {entry['name']}", **entry["split"]}
    if train.n_episodes < config.n_demos:
        raise UserError(f"n_demos={config.n_demos} but the demonstrations hold {train.n_episodes} episodes")
    split["train"] = split["train"][: config.n_demos]
    return train.select(list(range(config.n_demos))), heldout, split


def _pairs(d) -> dict[str, np.ndarray]:
    return {"obs": np.asarray(d["obs"] if isinstance(d, dict) else d.obs, np.float32),
            "actions": np.asarray(d["actions"] if isinstance(d, dict) else d.actions, np.float32)}


class Pipeline:
    """Build with a config and a run directory; ``run()`` executes (or resumes) every phase and writes the summary."""

    def __init__(self, config: PipelineConfig, run_dir: str | Path, overwrite: bool = False, _resume: bool = False,
                 data_dir: Path = DEFAULT_DATA_DIR):
        check_pipeline_config(config)
        self.config = config
        env = make_env(config.env_id)  # an unknown env fails here, before anything is written
        self.demos, _, split = demo_split(config, data_dir)
        self.low, self.high = env.action_space.low, env.action_space.high
        self.scaler = PairScaler.from_data(self.demos.obs, self.low, self.high)
        self.expert_return = config.expert_return if config.expert_return is not None else float(self.demos.returns.mean())
        if overwrite and not _resume and Path(run_dir).is_dir():
            shutil.rmtree(run_dir)  # a fresh run must not pick up an old run's phases
        self.run_dir = RunDir.open_existing(run_dir) if _resume else RunDir.create(run_dir, to_dict(config))
        if not _resume:
            write_json(self.run_dir.path / "split.json", split)
        self.counter = InteractionCounter()
        self.phase_interactions: dict[str, int] = {}
        self.phase_wall: dict[str, float] = {}
        self.generator: Learner | None = None
        self.policy_learner: Learner | None = None
        self.reward: MaxEntReward | None = None
        self.bc_eval: dict | None = None

    @classmethod
    def resume(cls, run_dir: str | Path, data_dir: Path = DEFAULT_DATA_DIR, total_steps: int | None = None) -> "Pipeline":
        """Continue the run in ``run_dir``; with ``total_steps`` above its budget, extend the budget.

        An extension gives the extra interactions to the last phase (pi_k of the IRL phase; the
        generator's and D_vir's shares stay as they were) and is recorded in ``extensions.json``
        and the summary. See :meth:`Learner.extend` for how an extended run compares with one
        given the larger budget from the start.
        """
        run = RunDir.open_existing(run_dir)
        try:
            config = from_dict(PipelineConfig, run.read_config())
        except (TypeError, ValueError) as exc:
            raise UserError(f"{run.path / 'config.json'} is not a pipeline config ({exc})") from None
        if total_steps is not None and total_steps != config.total_steps:
            if config.algo == "bc":
                raise UserError("a bc run takes no interactions: there is no budget to extend")
            if total_steps < config.total_steps:
                raise UserError(f"cannot shrink the run's budget from {config.total_steps} to {total_steps} interactions")
            irl = RunDir(run.path / "irl")
            if irl.has_checkpoint() and irl.load_checkpoint().get("stopped_early"):
                raise UserError("the run's IRL phase stopped early (an evaluation ended it): there is nothing to extend")
            # In this order, so that a kill at any point leaves a run that resumes: no stale summary
            # under the new budget, and the record written before the budget it records.
            (run.path / "summary.json").unlink(missing_ok=True)
            history = json.loads((run.path / EXTENSIONS).read_text()) if (run.path / EXTENSIONS).is_file() else []
            if not history or history[-1]["to"] != total_steps:  # not already recorded by a killed attempt
                history.append({"from": config.total_steps, "to": total_steps,
                                "at": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")})
                write_json(run.path / EXTENSIONS, history)
            config = config.replace(total_steps=total_steps)
            run.write_config(to_dict(config))
        return cls(config, run_dir, _resume=True, data_dir=data_dir)

    # --- phases ---------------------------------------------------------------------------------
    def _rl_config(self, base: TrainConfig, steps: int) -> TrainConfig:
        c = self.config
        return base.replace(env_id=c.env_id, seed=c.seed, total_steps=steps, expert_return=self.expert_return,
                            expert_fraction=c.expert_fraction)

    def _learner(self, name: str, config: TrainConfig, reward_learner, on_evaluation=None) -> Learner:
        """A phase's learner: resumed from its checkpoint when there is one, else fresh."""
        path = self.run_dir.path / name
        if path.exists() and (path / RunDir.CHECKPOINT).exists():
            return Learner.resume(str(path), reward_learner=reward_learner, counter=self.counter,
                                  on_evaluation=on_evaluation)
        if path.exists():  # started but stopped before its first checkpoint: start the phase again
            shutil.rmtree(path)
        return Learner(config, run_dir=str(path), reward_learner=reward_learner, counter=self.counter,
                       on_evaluation=on_evaluation)

    def run_generator(self) -> None:
        """AC generator: DDPG on D's reward, D trained against D_exp on the generator's replay (Alg. 1)."""
        c = self.config
        start = self.counter.count
        reward = DiscriminatorReward(c.generator_reward, _pairs(self.demos), self.scaler, c.seed)
        self.generator = self._learner("generator", self._rl_config(c.generator, c.generator_steps), reward)
        result = self.generator.run()
        self.phase_interactions["generator"] = self.counter.count - start
        self.phase_wall["generator"] = result.wall_time_s

    def collect_virtual(self) -> dict[str, np.ndarray]:
        """D_vir from mu_theta (ac-gan-irl, counted) or from the noise GAN (gan-irl, no interactions)."""
        c = self.config
        path = self.run_dir.path / "virtual_demos.npz"
        meta_path = self.run_dir.path / "virtual.json"
        if path.exists() and meta_path.exists():
            meta = json.loads(meta_path.read_text())
            with np.load(path) as data:
                virtual = {"obs": data["obs"], "actions": data["actions"]}
            self.counter.count += meta["interactions"]
            self.phase_interactions["virtual"] = meta["interactions"]
            self.phase_wall["virtual"] = meta["wall_time_s"]
            return virtual
        start, t0 = self.counter.count, time.perf_counter()
        if c.algo == "ac-gan-irl":
            env = self.counter.wrap(make_env(c.env_id))
            demos = record_demos(self.generator.policy(), c.env_id, None, c.seed, env=env,
                                 seed_offset=VIRTUAL_SEED_OFFSET, max_transitions=c.virtual_steps)
            virtual = {"obs": demos.obs, "actions": demos.actions}
            extra = {"returns": demos.returns.tolist(), "lengths": demos.lengths.tolist()}
        else:
            gan = NoiseGAN(c.gan, self.scaler, self.demos.obs.shape[1], self.demos.actions.shape[1])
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
        self.phase_interactions["virtual"] = interactions
        self.phase_wall["virtual"] = wall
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

        start_file = self.run_dir.path / "irl_start.json"
        if not start_file.exists():
            write_json(start_file, {"interactions": start})
        self.irl_start = json.loads(start_file.read_text())["interactions"]
        fresh = not (self.run_dir.path / "irl" / RunDir.CHECKPOINT).exists()
        self.policy_learner = self._learner("irl", self._rl_config(c.policy, remaining), self.reward, stop)
        self.policy_learner.extend(remaining)  # a resumed run whose budget was raised (Pipeline.resume)
        if fresh and c.warm_start and self.generator is not None:
            self._warm_start(self.policy_learner)
        result = self.policy_learner.run()
        self.phase_interactions["irl"] = self.counter.count - self.irl_start
        self.phase_wall["irl"] = result.wall_time_s

    def _warm_start(self, learner: Learner) -> None:
        """pi_k starts as the generator's actor-critic, and r_phi first trains against the generator's replay.

        Actor, critic and their targets are copied (the optimisers start fresh). Copying the actor
        alone was not enough: on HalfCheetah-v5 the fresh critic's first update call undid it
        (532 -> -555). r_phi then takes ``maxent.warmup_steps`` steps on D_exp + D_vir against the
        generator's buffer (samples of earlier policies, each with its stored density), so that pi_k's
        first updates follow a reward that already tells the demonstrations from the generator's pairs.
        """
        generator = self.generator
        copy = lambda tree: jax.tree.map(jax.numpy.copy, tree)  # noqa: E731
        g = generator.state
        learner.state = learner.state.replace(actor_params=copy(g.actor_params), actor_target=copy(g.actor_target),
                                              critic_params=copy(g.critic_params), critic_target=copy(g.critic_target))
        learner.normalizer.load_state_dict(generator.normalizer.state_dict())
        for _ in range(-(-self.config.maxent.warmup_steps // self.config.maxent.steps_per_update)):
            self.reward.update(generator)
        learner.reward_params = self.reward.params

    def run_bc(self) -> None:
        c = self.config
        t0 = time.perf_counter()
        policy, history = train_bc(c.bc, _pairs(self.demos), self.scaler, self.low, self.high, c.seed)
        ev = evaluate(policy, make_env(c.env_id), c.policy.eval_episodes, c.seed + EVAL_SEED_OFFSET)
        self.phase_wall["bc"] = time.perf_counter() - t0
        self.bc_eval = {"return_mean": ev.mean, "return_std": ev.std, "final_bc_loss": history[-1]["bc_loss"]}
        self.phase_interactions["bc"] = 0

    def run(self) -> dict:
        """Every phase of the algorithm, then ``summary.json``, ``metrics.csv``, the reward and the figure."""
        c = self.config
        if c.algo == "bc":
            self.run_bc()
        else:
            virtual = None
            if c.algo == "ac-gan-irl":
                self.run_generator()
            if c.algo in ("ac-gan-irl", "gan-irl") and c.virtual_steps > 0:
                virtual = self.collect_virtual()
            self.run_irl(virtual)
            from acganirl.reward_export import save_reward

            save_reward(self.run_dir.path / "reward.msgpack", self.reward, c.env_id)
        summary = self.summary()
        write_json(self.run_dir.path / "summary.json", summary)
        self.write_metrics()
        if c.algo != "bc":
            from acganirl.plots import plot_learning_curve

            plot_learning_curve(self.run_dir.path / "metrics.csv", self.run_dir.path / "learning_curve.png",
                                title=f"{c.algo} on {c.env_id} (seed {c.seed})", expert_return=self.expert_return)
        return summary

    # --- outputs -------------------------------------------------------------------------------
    def summary(self) -> dict:
        c = self.config
        total = self.counter.count
        out = {
            "algo": c.algo, "env_id": c.env_id, "seed": c.seed, "budget": c.total_steps,
            "expert_return": self.expert_return, "expert_fraction": c.expert_fraction,
            "eval_every": c.policy.eval_every,
            "interactions": {"total": total, **self.phase_interactions},
            "wall_time_s": float(sum(self.phase_wall.values())),
            "wall_time_by_phase_s": dict(self.phase_wall),
        }
        extensions = self.run_dir.path / EXTENSIONS
        if extensions.is_file():
            out["budget_extended_from"] = [e["from"] for e in json.loads(extensions.read_text())]
        if c.algo == "bc":
            ret = self.bc_eval["return_mean"]
            reached = ret >= c.expert_fraction * self.expert_return
            out["policy"] = {"final_return": ret, "best_return": ret, "return_std": self.bc_eval["return_std"],
                             "reached_expert": reached, "interactions_to_expert": 0 if reached else None,
                             "interactions_to_expert_irl_phase": None, "final_bc_loss": self.bc_eval["final_bc_loss"]}
            return out
        out["policy"] = _learner_summary(self.policy_learner, c.total_steps, phase_start=self.irl_start)
        if self.generator is not None:
            out["generator"] = _learner_summary(self.generator, c.generator_steps, phase_start=0)
            out["generator"].pop("interactions_to_expert_irl_phase")
        return out

    def write_metrics(self) -> None:
        fields = ["phase", "interactions", "phase_interactions", "eval_return_mean", "eval_return_std",
                  "eval_length_mean", "critic_loss", "actor_loss", "q_mean", "disc_loss", "disc_accuracy_expert",
                  "disc_accuracy_generated", "disc_entropy", "gen_reward_mean", "reward_loss", "reward_expert_mean",
                  "reward_sample_mean", "reward_ess"]
        rows = []
        for phase, learner, start in (("generator", self.generator, 0), ("irl", self.policy_learner, getattr(self, "irl_start", 0))):
            if learner is None:
                continue
            for row in learner.evaluations:
                rows.append({"phase": phase, **row, "phase_interactions": row["interactions"] - start})
        if self.config.algo == "bc":
            rows.append({"phase": "bc", "interactions": 0, "phase_interactions": 0,
                         "eval_return_mean": self.bc_eval["return_mean"], "eval_return_std": self.bc_eval["return_std"]})
        text = io.StringIO()
        writer = csv.DictWriter(text, fields, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_bytes(self.run_dir.path / "metrics.csv", text.getvalue().encode())


def _learner_summary(learner: Learner, budget: int, phase_start: int) -> dict:
    returns = [row["eval_return_mean"] for row in learner.evaluations]
    reached = learner.interactions_to_expert
    return {
        "interactions_to_expert": reached,
        "interactions_to_expert_irl_phase": None if reached is None else reached - phase_start,
        "reached_expert": reached is not None,
        "metric1": f"{reached}" if reached is not None else f"not reached within {budget}",
        "final_return": returns[-1] if returns else None,
        "best_return": max(returns) if returns else None,
        "evaluations": len(returns),
    }


def run_pipeline(config: PipelineConfig, run_dir: str | Path, overwrite: bool = False) -> dict:
    return Pipeline(config, run_dir, overwrite=overwrite).run()


def resume_pipeline(run_dir: str | Path) -> dict:
    return Pipeline.resume(run_dir).run()
