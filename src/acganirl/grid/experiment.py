"""One grid-world run of AC-GAN-IRL, GAN-IRL or IRL (paper Sec. IV.B, Fig. 4), written to a run directory.

=============  ===========================================================================
algo           expert set D given to grid MaxEnt IRL (:mod:`.maxent_grid`)
=============  ===========================================================================
``ac-gan-irl`` the demonstrations + D_vir from the AC generator (:mod:`.ac_generator`),
               which acts in the env: its steps are counted as generator interactions
``gan-irl``    the demonstrations + D_vir from the noise GAN over sequences
               (:mod:`.sequence_gan`): compute only, no interactions
``irl``        the demonstrations alone
=============  ===========================================================================

The task is the same for every algorithm at one seed: the seed's reward map
(:func:`~acganirl.grid.reward_maps.generate_reward_map`) and ``n_demos`` expert
trajectories of ``length`` cells from seeded random start cells. Virtual
trajectories enter with the weights of :func:`~acganirl.grid.sequences.mix`
(``virtual_share`` of the mass). MaxEnt IRL plans with the known dynamics, so it
takes no environment steps.

The run directory::

    config.json, provenance.json   the resolved config; versions, command, start time
    reward.csv, reward.npy         the recovered cell reward [N, N] (row 0 at the top)
    true_reward.csv                the true 0/1 map
    demonstrations.npy             the expert state sequences [n_demos, L]
    virtual.npy                    D_vir [n_virtual, L] (ac-gan-irl and gan-irl)
    metrics.json                   correlation, EVD, agreement, interactions, wall times, ...
    figure4.png                    true / recovered reward, value at initialisation / after training
"""

from __future__ import annotations

import dataclasses
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import jax
import numpy as np

from acganirl.adversarial.gan import GANConfig
from acganirl.algorithms import IRL_ALGOS, algorithm
from acganirl.config import to_dict
from acganirl.errors import UserError
from acganirl.grid.ac_generator import ACGeneratorConfig, ac_virtual_experts
from acganirl.grid.experts import ExpertConfig, expert_trajectories
from acganirl.grid.features import cell_features
from acganirl.grid.figure import plot_figure4
from acganirl.grid.maxent_grid import MaxEntGridConfig, train_maxent
from acganirl.grid.mdp import make_grid_mdp
from acganirl.grid.metrics import recovery_metrics, trajectory_returns
from acganirl.grid.reward_maps import RewardMapConfig, generate_reward_map
from acganirl.grid.reward_models import make_reward_model
from acganirl.grid.sequence_gan import GRID_GAN, gan_virtual_experts
from acganirl.grid.sequences import mix, valid_steps
from acganirl.grid.soft_planning import soft_value_map
from acganirl.rundir import RunDir, write_json

ALGOS = IRL_ALGOS
"""The grid runs the IRL algorithms (behaviour cloning has no grid counterpart)."""


@dataclass(frozen=True)
class GridRunConfig:
    """One grid run; the task and MaxEnt settings default to the paper's Sec. IV.B."""

    algo: str = "ac-gan-irl"
    """ac-gan-irl, gan-irl or irl (the demonstrations alone)."""
    size: int = 30
    """Side N of the grid (the paper's 30)."""
    n_demos: int = 10
    """Expert trajectories (the paper's 10)."""
    length: int = 50
    """Cells per trajectory, real and virtual (the paper's 50)."""
    seed: int = 0
    """Seeds the reward map, the experts' start cells and tie-breaking, and every generator."""
    maxent: MaxEntGridConfig = field(default_factory=MaxEntGridConfig)
    """Grid MaxEnt IRL: tabular reward, Adam at 0.01, 1000 iterations (the paper's)."""
    n_virtual: int = 50
    """Virtual trajectories in D_vir (ac-gan-irl, gan-irl)."""
    virtual_share: float = 0.5
    """Share rho of the expert set's weight on D_vir: each demonstration weighs (1 - rho) / n_demos."""
    generator: ACGeneratorConfig = field(default_factory=ACGeneratorConfig)
    """ac-gan-irl: the AC generator (DDPG budget in ``generator.train.total_steps``)."""
    gan: GANConfig = GRID_GAN
    """gan-irl: the noise GAN over sequences."""


def grid_run_config(algo: str = "ac-gan-irl", size: int = 30, demos: int = 10, length: int = 50, seed: int = 0,
                    iterations: int = 1000, learning_rate: float = 0.01, generator_steps: int | None = None,
                    gan_steps: int | None = None, virtual: int | None = None,
                    virtual_share: float | None = None) -> GridRunConfig:
    """The defaults with the command line's flat settings applied (None keeps a default).

    A generator budget below the default also lowers ``learning_starts`` to a fifth of it and
    ``train_every`` to a tenth, so a short run still trains.
    """
    config = GridRunConfig(algo=algo, size=size, n_demos=demos, length=length, seed=seed,
                           maxent=MaxEntGridConfig(iterations=iterations, learning_rate=learning_rate))
    changes = {}
    if generator_steps is not None:
        train = config.generator.train
        changes["generator"] = dataclasses.replace(config.generator, train=train.replace(
            total_steps=generator_steps, buffer_size=max(1, generator_steps),
            learning_starts=min(train.learning_starts, generator_steps // 5),
            train_every=max(1, min(train.train_every, generator_steps // 10))))
    if gan_steps is not None:
        changes["gan"] = dataclasses.replace(config.gan, steps=gan_steps)
    if virtual is not None:
        changes["n_virtual"] = virtual
    if virtual_share is not None:
        changes["virtual_share"] = virtual_share
    return dataclasses.replace(config, **changes)


def check_grid_config(config: GridRunConfig) -> None:
    """One-line errors for settings the run cannot use, before anything is written."""
    if config.algo not in ALGOS:
        raise UserError(f"unknown algorithm {config.algo!r}: choose one of {', '.join(ALGOS)}")
    source = algorithm(config.algo).virtual_source
    if config.size < 2:
        raise UserError(f"grid size must be at least 2, got {config.size}")
    if config.n_demos < 1 or config.length < 2:
        raise UserError(f"need at least 1 demonstration of at least 2 cells, got {config.n_demos} of {config.length}")
    if config.maxent.iterations < 1 or not config.maxent.learning_rate > 0:
        raise UserError("MaxEnt IRL needs at least 1 iteration and a positive learning rate")
    if source is not None:
        if config.n_virtual < 1:
            raise UserError(f"{config.algo} needs at least 1 virtual trajectory, got {config.n_virtual}")
        if not 0.0 <= config.virtual_share <= 1.0:
            raise UserError(f"the virtual share must lie in [0, 1], got {config.virtual_share}")
    if source == "ac-generator" and config.generator.train.total_steps < 1:
        raise UserError(f"the AC generator needs a positive budget, got {config.generator.train.total_steps}")
    if source == "noise-gan" and config.gan.steps < 1:
        raise UserError(f"the noise GAN needs at least 1 step, got {config.gan.steps}")


def run_gridworld(config: GridRunConfig, run_dir: str | Path, overwrite: bool = False) -> dict:
    """Run ``config`` end to end; write the run directory (module docstring); return ``metrics.json``'s content."""
    start = time.perf_counter()
    check_grid_config(config)
    if not overwrite and Path(run_dir).is_dir() and any(Path(run_dir).iterdir()):
        raise UserError(f"run directory {run_dir} is not empty: pass --overwrite or another --run-dir")
    mdp = make_grid_mdp(config.size)
    reward_map = generate_reward_map(RewardMapConfig(size=config.size, seed=config.seed))
    true_reward = reward_map.flat
    demos = expert_trajectories(mdp, true_reward, ExpertConfig(config.n_demos, config.length, seed=config.seed))
    needs_features = config.maxent.reward_model == "conv" or config.generator.observation == "features"
    features = cell_features(reward_map) if needs_features else None
    if overwrite and Path(run_dir).is_dir():
        shutil.rmtree(run_dir)  # no file of an earlier run may survive into this one
    run = RunDir.create(run_dir, to_dict(config))
    wall = {"experts": time.perf_counter() - start}

    virtual, generator = None, {"interactions": 0}
    t = time.perf_counter()
    source = algorithm(config.algo).virtual_source
    if source == "ac-generator":
        virtual, generator = ac_virtual_experts(mdp, true_reward, demos, config.n_virtual, config.generator,
                                                config.seed, features)
    elif source == "noise-gan":
        virtual, generator = gan_virtual_experts(mdp, demos, config.n_virtual, config.gan, config.seed)
    wall["generator"] = time.perf_counter() - t

    states, weights = mix(demos.states, None if virtual is None else virtual.states, config.virtual_share)
    t = time.perf_counter()
    result = jax.block_until_ready(train_maxent(mdp, states, config.maxent, features, weights))
    wall["irl"] = time.perf_counter() - t
    recovered = np.asarray(result.cell_reward, np.float64)

    metrics = {
        "algo": config.algo, "size": config.size, "n_demos": config.n_demos, "length": config.length,
        "seed": config.seed,
        **recovery_metrics(mdp, true_reward, recovered),
        "generator_interactions": int(generator["interactions"]),
        "irl_interactions": 0,
        "wall_time_s": time.perf_counter() - start,
        "wall_time_by_phase_s": wall,
        "maxent": {"iterations": config.maxent.iterations, "learning_rate": config.maxent.learning_rate,
                   "reward_model": config.maxent.reward_model,
                   "final_log_likelihood": float(result.log_likelihood[-1]),
                   "final_visitation_gap": float(result.visitation_gap[-1])},
        "demonstrations": {"n": config.n_demos,
                           "mean_true_return": float(trajectory_returns(true_reward, demos.states).mean())},
        "generator": {k: v for k, v in generator.items() if k != "interactions"},
    }
    if virtual is not None:
        starts = np.stack(np.divmod(np.asarray(virtual.states)[:, 0], config.size), axis=1)
        expert = expert_trajectories(mdp, true_reward, ExpertConfig(starts=tuple(map(tuple, starts.tolist())),
                                                                    length=config.length, seed=config.seed))
        metrics["virtual"] = {"n": int(len(virtual.states)), "share": config.virtual_share,
                              "mean_true_return": float(trajectory_returns(true_reward, virtual.states).mean()),
                              "expert_return_same_starts": float(trajectory_returns(true_reward, expert.states).mean()),
                              "valid_step_fraction": float(valid_steps(mdp, virtual.states).mean()),
                              "distinct": int(len(np.unique(np.asarray(virtual.states), axis=0)))}
    _write_outputs(run, config, mdp, features, reward_map.cells, recovered, demos.states, virtual, metrics)
    return metrics


def _write_outputs(run: RunDir, config: GridRunConfig, mdp, features, true_cells, recovered, demos, virtual,
                   metrics) -> None:
    n = config.size
    grid = recovered.reshape(n, n)
    np.savetxt(run.path / "reward.csv", grid, delimiter=",", fmt="%.6g")
    np.save(run.path / "reward.npy", grid)
    np.savetxt(run.path / "true_reward.csv", true_cells, delimiter=",", fmt="%d")
    np.save(run.path / "demonstrations.npy", np.asarray(demos, np.int32))
    if virtual is not None:
        np.save(run.path / "virtual.npy", np.asarray(virtual.states, np.int32))
    write_json(run.path / "metrics.json", metrics)
    model = make_reward_model(config.maxent.reward_model, mdp.n_states, features, config.maxent.conv_widths,
                              config.maxent.conv_kernel)
    initial = model.apply(model.init(jax.random.PRNGKey(config.maxent.seed)))
    title = (f"{config.algo}, {n} x {n} grid, seed {config.seed}: Pearson {metrics['reward_correlation']:.2f}, "
             f"EVD {metrics['expected_value_difference']:.3f}, agreement {metrics['greedy_agreement']:.2f}")
    plot_figure4(run.path / "figure4.png", true_cells, grid, soft_value_map(mdp, initial, config.length),
                 soft_value_map(mdp, np.asarray(recovered, np.float32), config.length), title, demos)


def format_grid_summary(metrics: dict, run_dir: Path) -> str:
    """The run's metrics in plain words."""
    lines = [f"{metrics['algo']} on the {metrics['size']} x {metrics['size']} grid (seed {metrics['seed']}, "
             f"{metrics['n_demos']} demonstrations of {metrics['length']} cells): {metrics['wall_time_s']:.1f} s",
             f"  recovered reward: Pearson {metrics['reward_correlation']:.3f} with the true one, "
             f"EVD {metrics['expected_value_difference']:.4f}, greedy agreement {metrics['greedy_agreement']:.3f}",
             f"  generator interactions: {metrics['generator_interactions']} (MaxEnt IRL: none, known dynamics)"]
    if "virtual" in metrics:
        v = metrics["virtual"]
        lines.append(f"  D_vir: {v['n']} trajectories ({v['distinct']} distinct), share {v['share']:g}, "
                     f"mean true return {v['mean_true_return']:.1f} (the expert's from the same starts "
                     f"{v['expert_return_same_starts']:.1f})")
    lines.append(f"  run directory: {run_dir} (figure4.png, reward.csv, metrics.json)")
    return "\n".join(lines)
