"""AC-GAN-IRL's virtual experts on the grid: the MuJoCo pipeline's AC generator, acting in :class:`GridWorldEnv`.

The generator is :mod:`acganirl.adversarial.ac_generator`'s, as in the MuJoCo pipeline:
DDPG (paper Alg. 1) on the reward of a discriminator D trained beside it against the
demonstrations' (s, a) pairs (Alg. 2's first loop). Grid specifics are only in the inputs:

* expert pairs: each demonstration step's (cell observation, move code) (:mod:`.encoding`);
  the observation is the cell's position, or (``observation="features"``) the cell features
  around it, the information the conv reward model is given;
* D reads actions through :class:`~acganirl.grid.encoding.MovePairScaler`, so its
  reward depends on the move the actor's action decodes to;
* the generator's reward is D's plus the grid's **known** move penalty (-1 for a move
  off the grid), the same split as grid MaxEnt IRL's r(s, a) = cell_reward[s] +
  move_penalty[s, a] (:mod:`acganirl.grid.mdp`), where only the cell reward is
  learned (``known_move_penalty``). A bump is recognised as next_obs == obs (there
  is no "stay" move, and every observation table holds the position, so no two cells
  look alike). Without it a deterministic actor that bumps into the border can stay
  stuck there for the whole run: D scores "up in the top row" much like "up
  one row below", where the experts do move up;
* D_vir: after training, the deterministic actor mu_theta is run for L - 1 moves from
  each of ``n_virtual`` start cells; these steps are counted with the generator's.

Start cells, of the generator's episodes (``train_starts``) and of D_vir (``virtual_starts``):
``"uniform"``: any cell, uniformly; ``"demos"``: the demonstrations' start cells.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import jax.numpy as jnp
import numpy as np

from acganirl.adversarial.ac_generator import train_generator, virtual_episodes
from acganirl.adversarial.discriminator import DiscriminatorConfig
from acganirl.adversarial.generator_reward import DiscriminatorReward, GeneratorRewardConfig
from acganirl.config import AgentConfig, TrainConfig
from acganirl.grid.encoding import N_MOVES, MovePairScaler, move_code, observation_table
from acganirl.grid.env import GridWorldEnv
from acganirl.grid.experts import Trajectories
from acganirl.grid.mdp import OFF_GRID_PENALTY, PAPER_DISCOUNT, GridMDP


def _grid_ddpg() -> TrainConfig:
    return TrainConfig(
        env_id="GridWorld", total_steps=30_000, buffer_size=30_000, learning_starts=1_000, train_every=500,
        agent=AgentConfig(hidden=(64, 64), actor_lr=1e-3, critic_lr=1e-3, gamma=PAPER_DISCOUNT, batch_size=128),
        noise_scale=0.8, eval_every=1_000_000, eval_episodes=10, progress=False)


def _grid_discriminator() -> GeneratorRewardConfig:
    return GeneratorRewardConfig(discriminator=DiscriminatorConfig(hidden=(64, 64), batch_size=128, grad_penalty=1.0),
                                 steps_per_update=50)


@dataclass(frozen=True)
class ACGeneratorConfig:
    """The grid's AC generator: DDPG against a discriminator, then D_vir from its deterministic actor."""

    train: TrainConfig = field(default_factory=_grid_ddpg)
    """DDPG of the generator; ``total_steps`` is its adversarial training budget in interactions.
    Small (64, 64) networks, the paper's discount 0.9, only a final evaluation, and Gaussian exploration
    of 0.8 of the half-range: the actor's tanh output saturates at +-1, and smaller noise rarely changes
    its argmax, so a generator that bumps into the border keeps doing so (BENCHMARKS.md, "Measurements behind the defaults")."""
    reward: GeneratorRewardConfig = field(default_factory=_grid_discriminator)
    """D: (64, 64) LeakyReLU, gail reward softplus(l), 50 steps per policy update call, gradient penalty 1:
    the MuJoCo default penalty 10 keeps D so smooth in the cell that its best move is the same over most
    of the grid (BENCHMARKS.md, "Measurements behind the defaults")."""
    train_starts: Literal["uniform", "demos"] = "demos"
    """Start cells of the generator's episodes: the demonstrations' (so that the expert's state-action
    distribution is one the generator can match, GAIL's fixed point), or any cell."""
    virtual_starts: Literal["uniform", "demos"] = "uniform"
    """Start cells of D_vir: any cell (where the demonstrations give no evidence), or the demonstrations'
    (with a deterministic actor, at most n_demos distinct trajectories)."""
    observation: Literal["position", "features"] = "features"
    """What the generator and D see of a cell: the features of it and its neighbours, or its position only.
    With the position only, nothing tells the generator where the scattered rewarding cells lie away from
    the demonstrations: its D_vir from uniform starts all head for the goal disc, and MaxEnt IRL then
    recovers a worse reward than from the demonstrations alone (BENCHMARKS.md, "Measurements behind the defaults"). With the features its D_vir
    hovers at the scattered cells near its starts, as the experts do."""
    known_move_penalty: bool = True
    """Add the known -1 of a move off the grid to D's reward (module docstring)."""


class PenalisedDiscriminatorReward(DiscriminatorReward):
    """D's reward plus the known move penalty: OFF_GRID_PENALTY where the move left the cell unchanged."""

    def reward_fn(self, params, obs, action, next_obs):
        bumped = jnp.all(next_obs == obs, axis=-1)
        return super().reward_fn(params, obs, action, next_obs) + jnp.where(bumped, OFF_GRID_PENALTY, 0.0)


def expert_pairs(observations, demos: Trajectories) -> dict[str, np.ndarray]:
    """The demonstrations' L - 1 steps each as (cell observation [*, D], move code [*, 4]) pairs."""
    states, actions = np.asarray(demos.states), np.asarray(demos.actions)
    return {"obs": observations[states[:, :-1].reshape(-1)], "actions": move_code(actions).reshape(-1, N_MOVES)}


def cell_trajectories(episodes: list[dict]) -> Trajectories:
    """Rollouts in :class:`GridWorldEnv` (:func:`~acganirl.rollout.rollout`) as their visited cells and moves."""
    states = [[info["cell"] for info in e["infos"]] for e in episodes]
    moves = [[info["move"] for info in e["infos"][1:]] for e in episodes]
    return Trajectories(states=np.asarray(states, np.int32), actions=np.asarray(moves, np.int32))


def virtual_start_cells(mdp: GridMDP, demos: Trajectories, n: int, starts: str, seed: int) -> np.ndarray:
    """``n`` start cells of D_vir: seeded uniform cells, or the demonstrations' start cells in turn."""
    if starts == "demos":
        return np.resize(np.asarray(demos.states)[:, 0], n)
    return np.random.default_rng([seed, 5]).integers(0, mdp.n_states, size=n)


def ac_virtual_experts(mdp: GridMDP, cell_reward, demos: Trajectories, n_virtual: int, config: ACGeneratorConfig,
                       seed: int, features=None) -> tuple[Trajectories, dict]:
    """Train the AC generator adversarially on ``demos``; return D_vir [n_virtual, L] and what it cost.

    ``features`` [N, N, F] are needed for ``observation="features"`` only."""
    length = np.asarray(demos.states).shape[1]
    env_starts = np.asarray(demos.states)[:, 0] if config.train_starts == "demos" else None
    observations = observation_table(mdp, config.observation, features)
    pairs = expert_pairs(observations, demos)
    scaler = MovePairScaler.from_data(pairs["obs"], -np.ones(N_MOVES), np.ones(N_MOVES))
    reward_type = PenalisedDiscriminatorReward if config.known_move_penalty else DiscriminatorReward
    make_env = lambda: GridWorldEnv(mdp, cell_reward, length, env_starts, observations)  # noqa: E731
    learner, result = train_generator(config.train, config.reward, pairs, scaler, seed, env=make_env,
                                      reward_type=reward_type)
    counter, training = learner.counter, learner.counter.count
    starts = virtual_start_cells(mdp, demos, n_virtual, config.virtual_starts, seed)
    virtual = cell_trajectories(virtual_episodes(learner, make_env, options=[{"start_cell": int(s)} for s in starts]))
    info = {"interactions": counter.count, "training_interactions": training,
            "virtual_interactions": counter.count - training, "wall_time_s": result.wall_time_s,
            "actor_eval_return": result.final_eval_return,
            **{k: float(v) for k, v in learner.last_losses.items()}}
    return virtual, info
