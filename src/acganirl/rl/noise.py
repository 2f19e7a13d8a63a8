"""Exploration noise on the host: the paper's "random process N" (Alg. 1), and the behaviour densities.

Both processes draw from a numpy ``Generator`` that the run owns and
checkpoints, and scale by the action half-range, so ``scale`` is unit-free.
Before learning starts the behaviour policy is uniform on the action box
(:func:`uniform_log_prob`).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

LogProbFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""log pi(a|s) of a behaviour policy, batched: (obs [..., D], actions [..., A]) in raw units -> float32 [...]."""


def uniform_log_prob(low, high) -> float:
    """log-density of the uniform distribution on the box [low, high]: -sum log(high - low)."""
    return float(-np.sum(np.log(high - low)))


class GaussianNoise:
    """i.i.d. N(0, (scale * half_range)^2) per step."""

    def __init__(self, half_range: np.ndarray, scale: float):
        self.sigma = scale * np.asarray(half_range, np.float64)

    def reset(self) -> None:
        pass

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        return self.sigma * rng.standard_normal(self.sigma.shape)

    def log_prob(self, noise: np.ndarray) -> float:
        """log N(noise; 0, sigma^2): the log-density of mu(s) + noise given s (before clipping to the box)."""
        return float(self.log_prob_batch(np.asarray(noise)))

    def log_prob_batch(self, noise: np.ndarray) -> np.ndarray:
        """log N(noise; 0, sigma^2) summed over the last axis, for any leading shape."""
        z = noise / self.sigma
        return -0.5 * np.sum(z**2, -1) - np.sum(np.log(self.sigma)) - 0.5 * z.shape[-1] * np.log(2 * np.pi)

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass


class OrnsteinUhlenbeckNoise:
    """x <- x + theta * (0 - x) * dt + sigma * sqrt(dt) * eps, reset to 0 each episode.

    Temporally correlated noise, as in the original DDPG (Lillicrap et al.).
    """

    def __init__(self, half_range: np.ndarray, scale: float, theta: float = 0.15, dt: float = 1e-2):
        self.sigma = scale * np.asarray(half_range, np.float64)
        self.theta, self.dt = theta, dt
        self.x = np.zeros_like(self.sigma)

    def reset(self) -> None:
        self.x = np.zeros_like(self.sigma)

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        eps = rng.standard_normal(self.sigma.shape)
        self.x = self.x - self.theta * self.x * self.dt + self.sigma * np.sqrt(self.dt) * eps
        return self.x.copy()

    def log_prob(self, noise: np.ndarray) -> float:
        """Not a per-step density of the state alone (it depends on the noise history): NaN.

        The MaxEnt IRL phase needs densities and rejects this process.
        """
        return float("nan")

    def state_dict(self) -> dict:
        return {"x": self.x.copy()}

    def load_state_dict(self, state: dict) -> None:
        self.x = np.asarray(state["x"], np.float64).copy()


def make_noise(kind: str, half_range: np.ndarray, scale: float, ou_theta: float = 0.15):
    if kind == "gaussian":
        return GaussianNoise(half_range, scale)
    if kind == "ou":
        return OrnsteinUhlenbeckNoise(half_range, scale, ou_theta)
    raise ValueError(f"unknown exploration noise {kind!r}: use 'gaussian' or 'ou'")
