"""The scaled (s, a) pairs that discriminators and reward networks read.

Observations are standardised with **fixed** statistics of the training
demonstrations, not running ones: a reward that changes its input scaling as the
policy explores would change the task under the policy's feet. Actions are
mapped from the box [low, high] onto [-1, 1]. A :class:`PairScaler` is a pytree,
so the same object scales host arrays and traced ones inside ``jit``.
"""

from __future__ import annotations

import numpy as np
from flax import struct

from acganirl.rl.normalizer import normalize

MIN_STD = 1e-2
"""Floor of a standardised dimension's std: a dimension the experts never vary (a constant
joint angle, a zeroed contact force) must not turn tiny deviations into huge inputs."""


@struct.dataclass
class PairScaler:
    obs_mean: np.ndarray
    obs_std: np.ndarray
    action_center: np.ndarray
    action_half: np.ndarray

    @classmethod
    def from_data(cls, obs: np.ndarray, low: np.ndarray, high: np.ndarray) -> "PairScaler":
        obs = np.asarray(obs, np.float64)
        low, high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        return cls(obs.mean(0).astype(np.float32), np.maximum(obs.std(0), MIN_STD).astype(np.float32),
                   (high + low) / 2, (high - low) / 2)

    def obs(self, obs):
        return normalize(obs, (self.obs_mean, self.obs_std))

    def actions(self, actions):
        return (actions - self.action_center) / self.action_half

    def pairs(self, batch: dict) -> dict[str, np.ndarray]:
        """``{"obs", "actions"}`` of ``batch`` (env units, any leading shape) scaled, as host float32 arrays."""
        return {"obs": np.asarray(self.obs(batch["obs"]), np.float32),
                "actions": np.asarray(self.actions(batch["actions"]), np.float32)}

    def raw_obs(self, scaled):
        return scaled * self.obs_std + self.obs_mean

    def raw_actions(self, scaled):
        return scaled * self.action_half + self.action_center

    def to_dict(self) -> dict:
        return {k: np.asarray(getattr(self, k), np.float32) for k in ("obs_mean", "obs_std", "action_center", "action_half")}

    @classmethod
    def from_dict(cls, d: dict) -> "PairScaler":
        return cls(**{k: np.asarray(d[k], np.float32) for k in ("obs_mean", "obs_std", "action_center", "action_half")})


def sample_rows(rng: np.random.Generator, arrays: dict[str, np.ndarray], shape) -> dict[str, np.ndarray]:
    """Rows of every array at the same uniformly drawn indices, with leading ``shape``."""
    n = len(next(iter(arrays.values())))
    idx = rng.integers(0, n, size=shape)
    return {k: v[idx] for k, v in arrays.items()}
