"""A pipeline run's config, its checks, its demonstration split and the record of its budget extensions.

Apart from :mod:`acganirl.pipeline` (the phases), so that reading, checking and keying a
config (``acganirl train``'s flags, ``acganirl bench``'s suites, ``acganirl samples``) needs
none of the phases' code. Neither it nor the nested configs
(:mod:`acganirl.config`) import JAX.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import tyro

from acganirl.algorithms import Algo, algorithm
from acganirl.config import (BCConfig, GANConfig, GeneratorRewardConfig, MaxEntConfig, TrainConfig, demo_share_error,
                             from_dict, to_dict)
from acganirl.demos import FLAG_FIELDS, FLOAT_FIELDS, Demonstrations, load_demos
from acganirl.errors import UserError
from acganirl.run_files import CONFIG, EXTENSIONS, IRL_DIR, SUMMARY
from acganirl.rundir import RunDir, write_json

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
    """Demonstration file (.npz), part of it held out (:func:`demo_split`); default: the shipped set ``demo_set``."""
    demo_set: str | None = None
    """A shipped set by name (``acganirl shipped`` lists them, e.g. Hopper-v5-strong); default: ``env_id``'s own."""
    n_demos: int = 32
    """Training demonstrations used (the first n episodes of the training split; the paper uses 32)."""
    demo_subsample: int = 1
    """Keep 1 in k transitions of each training episode (DAC's protocol: 20), from an offset in [0, k) drawn
    per episode with the run's seed; 1 keeps every transition."""
    expert_return: float | None = None
    """The expert's return for metric 1; default: ``expert_level``."""
    expert_level: Literal["demos", "set"] = "demos"
    """The default expert return: the mean return of the ``n_demos`` whole episodes given (demos), or of every
    episode of the training split (set: the expert's level, which the few-demo protocol normalises by)."""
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
    warm_start_replay: bool = False
    """With ``warm_start``, pi_k also continues the generator's data: its replay starts as a copy of the
    generator's (transitions already counted in the generator phase) and it skips the random-action phase
    (``learning_starts`` 0), acting with the copied policy from its first step. Without it, pi_k's first
    ``policy.learning_starts`` steps are uniformly random and its first updates see only those."""
    critic_warmup_steps: int = 0
    """With ``warm_start``, critic-only gradient steps of pi_k on its starting replay, relabelled with r_phi,
    before its first environment step: the copied critic was fitted to the generator's reward, whose scale
    differs (Walker2d-v5: Q about 16 under D's reward, about 300 under r_phi's), and the actor otherwise
    follows it while it is refitted. No interactions; the actor is unchanged."""
    probe_share: float = 0.0
    """Share of the IRL phase's interactions given to a probe: a second policy with pi_k's settings, started
    fresh (not warm-started) on the current r_phi, whose replay supplies the same share of r_phi's sampled
    pairs (:mod:`acganirl.irl.probe`), so that r_phi also learns against what a policy trained from scratch finds.
    pi_k gets the rest of the phase. 0: no probe."""
    pair_obs_dims: int | None = None
    """D, r_phi and the noise GAN read only the first N dimensions of each observation (the policies and BC read
    all of them); None: all. On Ant-v5 the first 27 are the body's positions and velocities, the other 78 its contact
    forces, 54 of which one demonstration episode never varies (BENCHMARKS.md)."""
    bc: BCConfig = field(default_factory=BCConfig)
    """bc: the regression."""

    def replace(self, **changes) -> "PipelineConfig":
        return dataclasses.replace(self, **changes)


def check_pipeline_config(config: PipelineConfig) -> None:
    """One-line errors for settings a run cannot use, before anything is written."""
    algo = algorithm(config.algo)
    if config.total_steps <= 0 or config.n_demos <= 0 or config.virtual_steps < 0:
        raise UserError("total_steps and n_demos must be positive and virtual_steps non-negative")
    if config.demo_subsample < 1:
        raise UserError(f"demo_subsample must be at least 1, got {config.demo_subsample}")
    if config.demos is not None and config.demo_set is not None:
        raise UserError("give either demos (a file) or demo_set (a shipped set), not both")
    if algo.has_generator and config.generator_steps >= config.total_steps:
        raise UserError(f"generator_steps={config.generator_steps} leaves nothing of total_steps={config.total_steps} "
                        "for the IRL phase")
    if algo.has_generator and config.warm_start and config.generator.agent != config.policy.agent:
        raise UserError("warm_start needs the same actor-critic settings (generator.agent and policy.agent)")
    if config.warm_start_replay and not config.warm_start:
        raise UserError("warm_start_replay continues a warm start: set warm_start too")
    for name, learner in (("generator", config.generator), ("policy", config.policy)):
        if (why := demo_share_error(learner)) is not None:
            raise UserError(f"{name}.{why}")
    if config.critic_warmup_steps < 0:
        raise UserError(f"critic_warmup_steps must be non-negative, got {config.critic_warmup_steps}")
    if config.critic_warmup_steps and not config.warm_start:
        raise UserError("critic_warmup_steps refits a warm-started critic: set warm_start too")
    if not config.maxent.input_noise >= 0:  # NaN too
        raise UserError(f"maxent.input_noise is a std: it must be non-negative, got {config.maxent.input_noise}")
    if not (isinstance(config.maxent.ensemble, int) and config.maxent.ensemble >= 1):
        raise UserError(f"maxent.ensemble is a number of r_phi networks: at least 1, got {config.maxent.ensemble}")
    if not 0.0 <= config.probe_share < 1.0:  # NaN too
        raise UserError(f"probe_share is a share of the IRL phase: in [0, 1), got {config.probe_share}")
    if config.probe_share and config.maxent.objective == "discriminator":
        raise UserError("probe_share with maxent.objective discriminator: its log q of the demonstrations would be "
                        "pi_k's alone, not the mixture of pi_k and the probe that sampled")
    if config.pair_obs_dims is not None and not (type(config.pair_obs_dims) is int and config.pair_obs_dims >= 1):
        raise UserError(f"pair_obs_dims is a number of observation dimensions: at least 1, got {config.pair_obs_dims!r}")
    if config.probe_share and not algo.has_irl_phase:
        raise UserError(f"probe_share needs an IRL phase, which {config.algo} has not")
    if algo.has_irl_phase and config.policy.noise != "gaussian":
        raise UserError("the MaxEnt phase needs action densities: policy.noise must be 'gaussian'")


def read_pipeline_config(run: RunDir) -> PipelineConfig:
    """The config in a run folder's ``config.json`` (fields added since it was written take their defaults)."""
    try:
        return from_dict(PipelineConfig, run.read_config())
    except (TypeError, ValueError) as exc:
        raise UserError(f"{run.path / CONFIG} is not a pipeline config ({exc})") from None


def demo_split(config: PipelineConfig,
               data_dir: Path | None = None) -> tuple[Demonstrations, Demonstrations, dict]:
    """(training, held-out, record): the first ``n_demos`` training episodes, the held-out ones that the
    algorithms never see, and both lists of episode indices in the file (a run's ``split.json``).

    Shipped sets keep their shipped split (from ``data_dir``, default: the package's shipped data). A file
    of E episodes given with ``demos`` holds out max(1, floor(HELDOUT_SHARE * E)) episodes, drawn with the
    run's seed, but never so many that fewer than ``n_demos`` remain (none when E == n_demos). With
    ``demo_subsample`` k > 1 the training episodes keep 1 in k transitions (:func:`subsample`). The record
    also holds the whole training episodes' returns (``train_returns``) and the mean return of every
    episode of the training split (``split_mean_return``): the two defaults of the expert's return.
    """
    if config.demos is not None:
        from acganirl.envs import make_env

        demos = load_demos(config.demos, env=make_env(config.env_id))
        spare = demos.n_episodes - config.n_demos
        n_heldout = min(max(1, int(HELDOUT_SHARE * demos.n_episodes)), spare) if spare > 0 else 0
        train, heldout, split = demos.split(n_heldout, config.seed)
        split = {"demos": str(config.demos), **split}
    else:
        from acganirl.shipped_data import DEFAULT_DATA_DIR, shipped

        name = config.demo_set or config.env_id
        try:
            train, heldout, entry = shipped(name, DEFAULT_DATA_DIR if data_dir is None else data_dir)
        except UserError as exc:
            raise UserError(f"{exc}; pass --demos PATH with demonstrations for {config.env_id}") from None
        if entry["env_id"] != config.env_id:
            raise UserError(f"shipped set {name} holds {entry['env_id']} demonstrations, not {config.env_id}")
        split = {"demos": f"shipped {entry['name']}", **entry["split"]}
    if train.n_episodes < config.n_demos:
        raise UserError(f"n_demos={config.n_demos} but the demonstrations hold {train.n_episodes} episodes")
    split["train"] = split["train"][: config.n_demos]
    split["split_mean_return"] = float(train.returns.mean())
    used = train.select(list(range(config.n_demos)))
    split["train_returns"] = [float(r) for r in used.returns]
    if config.demo_subsample > 1:
        used, split["subsample_offsets"] = subsample(used, config.demo_subsample, config.seed)
        split["demo_subsample"] = config.demo_subsample
    return used, heldout, split


def subsample(demos: Demonstrations, every: int, seed: int) -> tuple[Demonstrations, list[int]]:
    """Each episode's transitions o, o + k, o + 2k, ... (k = ``every``), the offset o drawn per episode
    from ``default_rng([seed, 20])``; (the subsampled set, the offsets). Each kept transition keeps its own
    s' and flags; an episode shorter than its offset keeps its first transition."""
    offsets = np.random.default_rng([seed, 20]).integers(0, every, size=demos.n_episodes)
    rows = []
    for e, offset in enumerate(offsets):
        lo, hi = demos.episode_starts[e], demos.episode_starts[e + 1]
        rows.append(np.arange(lo + min(int(offset), hi - lo - 1), hi, every))
    lengths = [len(r) for r in rows]
    keep = np.concatenate(rows)
    arrays = {name: getattr(demos, name)[keep] for name in FLOAT_FIELDS + FLAG_FIELDS}
    starts = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    return Demonstrations(demos.env_id, **arrays, episode_starts=starts), offsets.tolist()


# --- budget extensions ---------------------------------------------------------------------------
def read_extensions(run_dir: str | Path) -> list[dict] | None:
    """A run folder's budget extensions (``extensions.json``: ``from``, ``to``, ``at`` each); None if never extended."""
    path = Path(run_dir) / EXTENSIONS
    return json.loads(path.read_text()) if path.is_file() else None


def extend_budget(run: RunDir, config: PipelineConfig, total_steps: int) -> PipelineConfig:
    """Raise the budget of the run in ``run`` to ``total_steps``; the config it continues with.

    The extra interactions go to the last phase (pi_k of the IRL phase; the generator's and D_vir's
    shares stay as they were). The extension is recorded in ``extensions.json`` and the config
    rewritten; see :meth:`Learner.extend` for how an extended run compares with one given the larger
    budget from the start.
    """
    if not algorithm(config.algo).interacts:
        raise UserError(f"a {config.algo} run takes no interactions: there is no budget to extend")
    if total_steps < config.total_steps:
        raise UserError(f"cannot shrink the run's budget from {config.total_steps} to {total_steps} interactions")
    irl = RunDir(run.path / IRL_DIR)
    if irl.has_checkpoint() and irl.load_checkpoint().get("stopped_early"):
        raise UserError("the run's IRL phase stopped early (an evaluation ended it): there is nothing to extend")
    # In this order, so that a kill at any point leaves a run that resumes: no stale summary
    # under the new budget, and the record written before the budget it records.
    (run.path / SUMMARY).unlink(missing_ok=True)
    history = read_extensions(run.path) or []
    if not history or history[-1]["to"] != total_steps:  # not already recorded by a killed attempt
        history.append({"from": config.total_steps, "to": total_steps,
                        "at": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")})
        write_json(run.path / EXTENSIONS, history)
    config = config.replace(total_steps=total_steps)
    run.write_config(to_dict(config))
    return config
