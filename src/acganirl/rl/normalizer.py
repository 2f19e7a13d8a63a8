"""Running observation mean/std (host side), applied inside jitted code as arrays."""

from __future__ import annotations

import numpy as np


class RunningNormalizer:
    """Welford/Chan running moments; ``stats()`` gives (mean, std) float32 arrays.

    When disabled, ``stats()`` is None and :func:`normalize` passes observations unchanged (not
    clipped either: acting and training see the same raw observations).
    """

    def __init__(self, dim: int, enabled: bool, eps: float = 1e-8):
        self.enabled = enabled
        self.count = 0.0
        self.mean = np.zeros(dim, np.float64)
        self.m2 = np.zeros(dim, np.float64)
        self.eps = eps

    def update(self, obs: np.ndarray) -> None:
        if not self.enabled:
            return
        obs = np.asarray(obs, np.float64).reshape(-1, self.mean.shape[0])
        n, batch_mean = obs.shape[0], obs.mean(0)
        batch_m2 = ((obs - batch_mean) ** 2).sum(0)
        total = self.count + n
        delta = batch_mean - self.mean
        self.mean = self.mean + delta * n / total
        self.m2 = self.m2 + batch_m2 + delta**2 * self.count * n / total
        self.count = total

    def stats(self) -> tuple[np.ndarray, np.ndarray] | None:
        if not self.enabled:
            return None
        if self.count < 2:
            return np.zeros_like(self.mean, np.float32), np.ones_like(self.mean, np.float32)
        std = np.sqrt(self.m2 / self.count + self.eps)
        return self.mean.astype(np.float32), std.astype(np.float32)

    def state_dict(self) -> dict:
        return {"enabled": self.enabled, "count": self.count, "mean": self.mean.copy(), "m2": self.m2.copy()}

    def load_state_dict(self, state: dict) -> None:
        self.enabled, self.count = bool(state["enabled"]), float(state["count"])
        self.mean, self.m2 = np.array(state["mean"], np.float64), np.array(state["m2"], np.float64)


def normalize(obs, stats):
    """(obs - mean) / std, clipped to [-10, 10]; ``stats`` None: ``obs`` unchanged. Numpy or jax arrays."""
    if stats is None:
        return obs
    mean, std = stats
    return ((obs - mean) / std).clip(-10.0, 10.0)
