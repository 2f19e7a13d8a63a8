"""AC-GAN virtual expert plans for forecasting: the DDPG generator acts in the scenes' grid MDPs.

The generator is the MuJoCo and grid-world one (:mod:`acganirl.adversarial.ac_generator`:
DDPG on the reward of a discriminator trained beside it). It acts in
:class:`SceneGridEnv`: each episode is a training scene's grid MDP
(:mod:`.planning`), starting in the target's cell; the observation is the encoder
inputs (:mod:`.features`) of the current cell and of its four neighbours (zeros off
the grid) and the share of the horizon used; the action, a vector in [-1, 1]^5,
chooses by its argmax one of the four moves or END. END terminates the episode, and so
does a move off the grid, which counts as END (the planner forbids such moves, and an
expert path that leaves the grid ends at its border); after T moves the episode is
truncated. D tells the experts' (observation, action code) pairs, from the training
scenes' grid paths, from the generator's.

After adversarial training, the deterministic actor mu_theta plans once in every
training scene; a plan that has not ended after T moves ends there, and a plan that comes
back to a cell it has visited is cut back to its first visit (:func:`remove_loops`): the
deterministic actor tends to dither around its goal until the horizon (BENCHMARKS.md,
"Measurements behind the defaults"). These virtual
plans join the real ones in reward training (:mod:`.model`), each with weight
``virtual_weight``. Every generator step is an interaction with a scene's *grid MDP*
(known dynamics, no simulator), counted and reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from acganirl.adversarial.ac_generator import train_generator, virtual_episodes
from acganirl.adversarial.discriminator import DiscriminatorConfig
from acganirl.adversarial.generator_reward import GeneratorRewardConfig
from acganirl.config import AgentConfig, TrainConfig
from acganirl.forecast.grid import END, MOVES, N_ACTIONS, padded_plans
from acganirl.grid.encoding import MovePairScaler, move_code


def _forecast_ddpg() -> TrainConfig:
    return TrainConfig(
        env_id="SceneGrid", total_steps=40_000, buffer_size=40_000, learning_starts=2_000, train_every=500,
        agent=AgentConfig(hidden=(128, 128), actor_lr=1e-3, critic_lr=1e-3, gamma=0.9, batch_size=128),
        noise_scale=0.8, eval_every=10**9, eval_episodes=1, progress=False)


def _forecast_discriminator() -> GeneratorRewardConfig:
    return GeneratorRewardConfig(discriminator=DiscriminatorConfig(hidden=(128, 128), batch_size=128, grad_penalty=1.0),
                                 steps_per_update=50, reward_form="airl")


@dataclass(frozen=True)
class VirtualConfig:
    """The forecasting AC generator: DDPG against D in the scenes' grid MDPs, then one virtual plan per scene."""

    train: TrainConfig = field(default_factory=_forecast_ddpg)
    """DDPG of the generator; ``total_steps`` is its budget in grid-MDP interactions. Exploration noise
    0.8 of the half-range, as the grid world's generator (the argmax of a saturated tanh output
    rarely changes under smaller noise); discount 0.9 (0.95 with the logit reward let Q grow without bound)."""
    reward: GeneratorRewardConfig = field(default_factory=_forecast_discriminator)
    """D: (128, 128) LeakyReLU, gradient penalty 1, 50 steps per generator update call, as on the grid; the
    generator's reward is D's logit (``airl``), which can be negative: with GAIL's softplus every step pays
    more than END, and the generator never ends a plan."""


def cell_observations(inputs, cell: int, size: int) -> np.ndarray:
    """[5 C] the inputs [G, G, C] of ``cell`` and of the cells its four moves reach (zeros off the grid)."""
    r, c = divmod(cell, size)
    parts = [inputs[r, c]]
    for dr, dc in MOVES:
        rr, cc = r + dr, c + dc
        parts.append(inputs[rr, cc] if 0 <= rr < size and 0 <= cc < size else np.zeros_like(inputs[r, c]))
    return np.concatenate(parts)


class SceneGridEnv(gym.Env):
    """The grid MDP of a training scene, a new scene each episode (module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, inputs, start_cell: int, horizon: int):
        self.inputs = np.asarray(inputs, np.float32)
        self.size = self.inputs.shape[1]
        self.start_cell, self.horizon = start_cell, horizon
        dim = 5 * self.inputs.shape[-1] + 1
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (N_ACTIONS,), np.float32)
        self.scene, self.cell, self.t = 0, start_cell, 0

    def observe(self) -> np.ndarray:
        own = cell_observations(self.inputs[self.scene], self.cell, self.size)
        return np.concatenate([own, [self.t / self.horizon]]).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.scene = int(options["scene"]) if options and "scene" in options else int(
            self.np_random.integers(len(self.inputs)))
        self.cell, self.t = self.start_cell, 0
        return self.observe(), {"cell": self.cell}

    def step(self, action):
        choice = int(np.argmax(action))
        r, c = divmod(self.cell, self.size)
        if choice != END:
            rr, cc = r + MOVES[choice][0], c + MOVES[choice][1]
            if not (0 <= rr < self.size and 0 <= cc < self.size):
                choice = END  # leaving the grid ends the plan at its border, as an expert path that leaves it
        if choice == END:
            return self.observe(), 0.0, True, False, {"cell": self.cell, "action": END}
        self.cell = rr * self.size + cc
        self.t += 1
        return self.observe(), 0.0, False, self.t >= self.horizon, {"cell": self.cell, "action": choice}


def expert_pairs(inputs, cells, actions, horizon: int) -> dict[str, np.ndarray]:
    """The experts' (observation, action code) pairs: every step of every padded plan up to and with its END."""
    size = inputs.shape[1]
    obs, codes = [], []
    for scene, (path, acts) in enumerate(zip(cells, actions)):
        for t, (cell, action) in enumerate(zip(path, acts)):
            if action < 0:
                break
            obs.append(np.concatenate([cell_observations(inputs[scene], int(cell), size), [t / horizon]]))
            codes.append(action)
    return {"obs": np.asarray(obs, np.float32), "actions": move_code(np.asarray(codes), N_ACTIONS)}


def remove_loops(path: list[int], moves: list[int]) -> tuple[list[int], list[int]]:
    """Cut every loop out of a cell path (and its moves): a revisited cell continues from its first visit."""
    cells, taken = [path[0]], []
    for cell, move in zip(path[1:], moves):
        if cell in cells:
            k = cells.index(cell)
            cells, taken = cells[:k + 1], taken[:k]
        else:
            cells.append(cell)
            taken.append(move)
    return cells, taken


def virtual_plans(inputs, cells, actions, start_cell: int, horizon: int, config: VirtualConfig, seed: int):
    """Train the generator on the expert plans; return (virtual cells, actions, lengths) per scene, and its costs."""
    pairs = expert_pairs(inputs, cells, actions, horizon)
    scaler = MovePairScaler.from_data(pairs["obs"], -np.ones(N_ACTIONS), np.ones(N_ACTIONS))
    make_env = lambda: SceneGridEnv(inputs, start_cell, horizon)  # noqa: E731
    learner, result = train_generator(config.train, config.reward, pairs, scaler, seed, env=make_env)
    counter, training = learner.counter, learner.counter.count
    paths, moves = [], []
    for episode in virtual_episodes(learner, make_env, options=[{"scene": scene} for scene in range(len(inputs))]):
        made = [info for info in episode["infos"][1:] if info["action"] != END]  # padded_plans adds the END
        path, taken = remove_loops([episode["infos"][0]["cell"]] + [info["cell"] for info in made],
                                   [info["action"] for info in made])
        paths.append(path)
        moves.append(taken)
    info = {"generator_interactions": training, "virtual_interactions": counter.count - training,
            "generator_wall_time_s": result.wall_time_s,
            **{k: float(v) for k, v in learner.last_losses.items()}}
    return padded_plans(paths, moves, horizon), info
