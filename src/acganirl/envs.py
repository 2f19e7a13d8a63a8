"""Make and check Gymnasium environments, count interactions, evaluate policies.

Every environment that learning touches is wrapped in one
:class:`InteractionCounter` per run, so every step taken by any part of a run
is counted once. Evaluation environments are made separately and not counted.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import gymnasium as gym
import numpy as np

from acganirl.errors import UserError

EVAL_SEED_OFFSET = 1_000_000
"""Evaluation episode i of a run with seed s starts from ``reset(seed=s + EVAL_SEED_OFFSET + i)``."""


class InteractionCounter:
    """One counter per run: the number of environment steps taken, by anything."""

    def __init__(self, count: int = 0):
        self.count = count

    def wrap(self, env: gym.Env) -> "CountedEnv":
        return CountedEnv(env, self)


class CountedEnv(gym.Wrapper):
    """Adds one to the run's counter at every ``step``."""

    def __init__(self, env: gym.Env, counter: InteractionCounter):
        super().__init__(env)
        self.counter = counter

    def step(self, action):
        self.counter.count += 1
        return self.env.step(action)


def make_env(env_id: str | gym.Env | Callable[[], gym.Env], **kwargs) -> gym.Env:
    """A checked env: a Gymnasium id, an env instance, or a zero-argument factory.

    Raises :class:`UserError` for an unknown id or a non-continuous action space.
    """
    if isinstance(env_id, gym.Env):
        env = env_id
    elif callable(env_id):
        env = env_id()
    else:
        try:
            env = gym.make(env_id, **kwargs)
        except gym.error.Error as exc:
            raise UserError(f"unknown environment {env_id!r}: {str(exc).splitlines()[0]}") from None
    check_env_spaces(env)
    return env


def env_name(env: gym.Env) -> str:
    return env.spec.id if env.spec is not None else type(env.unwrapped).__name__


def check_env_spaces(env: gym.Env) -> None:
    name = env_name(env)
    if not isinstance(env.action_space, gym.spaces.Box):
        raise UserError(f"environment {name} has a {type(env.action_space).__name__} action space; "
                        "acganirl needs a continuous (Box) action space")
    if not np.all(np.isfinite(env.action_space.low)) or not np.all(np.isfinite(env.action_space.high)):
        raise UserError(f"environment {name} has an unbounded action space; the actor needs finite bounds")
    if not isinstance(env.observation_space, gym.spaces.Box) or len(env.observation_space.shape) != 1:
        raise UserError(f"environment {name} needs a flat Box observation space, "
                        f"got {env.observation_space}")


def space_dims(env: gym.Env) -> tuple[int, int]:
    return env.observation_space.shape[0], env.action_space.shape[0]


@dataclass(frozen=True)
class Evaluation:
    """Returns and lengths of evaluation episodes (metric 2: episode reward)."""

    returns: np.ndarray
    lengths: np.ndarray

    @property
    def mean(self) -> float:
        return float(self.returns.mean())

    @property
    def std(self) -> float:
        return float(self.returns.std())


def evaluate(policy: Callable[[np.ndarray], np.ndarray], env: gym.Env, episodes: int, seed: int) -> Evaluation:
    """Run ``policy`` (obs -> action) deterministically for ``episodes`` episodes.

    Episode i starts from ``env.reset(seed=seed + i)``, so two evaluations with the
    same seed see the same start states.
    """
    returns, lengths = np.zeros(episodes), np.zeros(episodes, np.int64)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            returns[i] += float(reward)
            lengths[i] += 1
            done = terminated or truncated
    return Evaluation(returns, lengths)
