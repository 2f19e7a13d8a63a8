"""The scaled (s, a) pairs that discriminators and reward networks read.

Observations are standardised with **fixed** statistics of the training
demonstrations, not running ones: a reward that changes its input scaling as the
policy explores would change the task under the policy's feet. Actions are
mapped from the box [low, high] onto [-1, 1]. A :class:`PairScaler` is a pytree,
so the same object scales host arrays and traced ones inside ``jit`` (``raw_obs``, back to env
units, is host-only).

With ``obs_dims`` N, the networks read only the first N dimensions of an observation
(``PipelineConfig.pair_obs_dims``): the policy still sees all of them.
"""

from __future__ import annotations

import numpy as np
from flax import struct

from acganirl.errors import UserError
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
    obs_dims: int | None = struct.field(pytree_node=False, default=None)
    """Read only the first ``obs_dims`` observation dimensions; None: all."""

    @classmethod
    def from_data(cls, obs: np.ndarray, low: np.ndarray, high: np.ndarray, obs_dims: int | None = None) -> "PairScaler":
        obs = np.asarray(obs, np.float64)
        if obs_dims is not None and not 1 <= obs_dims <= obs.shape[1]:
            raise UserError(f"pair_obs_dims={obs_dims}: the observations have {obs.shape[1]} dimensions")
        low, high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        return cls(obs.mean(0).astype(np.float32), np.maximum(obs.std(0), MIN_STD).astype(np.float32),
                   (high + low) / 2, (high - low) / 2, obs_dims)

    @property
    def obs_width(self) -> int:
        """Width of a scaled observation."""
        return len(self.obs_mean) if self.obs_dims is None else self.obs_dims

    def obs(self, obs):
        n = self.obs_width
        return normalize(obs[..., :n], (self.obs_mean[:n], self.obs_std[:n]))

    def actions(self, actions):
        return (actions - self.action_center) / self.action_half

    def pairs(self, batch: dict) -> dict[str, np.ndarray]:
        """``{"obs", "actions"}`` of ``batch`` (env units, any leading shape) scaled, as host float32 arrays."""
        return {"obs": np.asarray(self.obs(batch["obs"]), np.float32),
                "actions": np.asarray(self.actions(batch["actions"]), np.float32)}

    def raw_obs(self, scaled):
        """Observations in env units, full width: the dimensions not read are the demonstrations' mean."""
        n = self.obs_width
        read = scaled * self.obs_std[:n] + self.obs_mean[:n]
        rest = np.broadcast_to(self.obs_mean[n:], (*np.shape(scaled)[:-1], len(self.obs_mean) - n))
        return np.concatenate([np.asarray(read, np.float32), rest], axis=-1)

    def raw_actions(self, scaled):
        return scaled * self.action_half + self.action_center

    def to_dict(self) -> dict:
        d = {k: np.asarray(getattr(self, k), np.float32) for k in ("obs_mean", "obs_std", "action_center", "action_half")}
        return d if self.obs_dims is None else {**d, "obs_dims": self.obs_dims}

    @classmethod
    def from_dict(cls, d: dict) -> "PairScaler":
        obs_dims = d.get("obs_dims")  # files written before obs_dims read every dimension
        return cls(**{k: np.asarray(d[k], np.float32) for k in ("obs_mean", "obs_std", "action_center", "action_half")},
                   obs_dims=None if obs_dims is None else int(obs_dims))


def sample_rows(rng: np.random.Generator, arrays: dict[str, np.ndarray], shape) -> dict[str, np.ndarray]:
    """Rows of every array at the same uniformly drawn indices, with leading ``shape``."""
    n = len(next(iter(arrays.values())))
    idx = rng.integers(0, n, size=shape)
    return {k: v[idx] for k, v in arrays.items()}
