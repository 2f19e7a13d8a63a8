"""The demonstration format: load, validate, save, split, Minari in and out.

A demonstration file is a compressed ``.npz`` holding N transitions of E
episodes laid end to end:

==================  ===============  ==========================================
array               shape, dtype     meaning
==================  ===============  ==========================================
``obs``             (N, obs_dim) f4  s_t
``actions``         (N, act_dim) f4  a_t, in the environment's own units
``next_obs``        (N, obs_dim) f4  s_{t+1} (the true final observation at an episode end)
``rewards``         (N,) f4          the environment's reward r_t
``terminated``      (N,) bool        s_{t+1} is terminal
``truncated``       (N,) bool        the episode was cut by a time limit after this step
``episode_starts``  (E + 1,) i8      offsets: episode e is rows [starts[e], starts[e+1])
``env_id``          () str           the Gymnasium id the demonstrations come from
==================  ===============  ==========================================
"""

from __future__ import annotations

import io
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from acganirl.errors import UserError

FLOAT_FIELDS = ("obs", "actions", "next_obs", "rewards")
FLAG_FIELDS = ("terminated", "truncated")


@dataclass(frozen=True)
class Demonstrations:
    """Episodes of (s, a, r, s', terminated, truncated), laid end to end."""

    env_id: str
    obs: np.ndarray
    actions: np.ndarray
    next_obs: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    episode_starts: np.ndarray

    # --- views --------------------------------------------------------------------
    @property
    def n_episodes(self) -> int:
        return len(self.episode_starts) - 1

    @property
    def n_transitions(self) -> int:
        return len(self.obs)

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.episode_starts)

    @property
    def returns(self) -> np.ndarray:
        """Undiscounted return of each episode."""
        return np.add.reduceat(self.rewards.astype(np.float64), self.episode_starts[:-1]) if self.n_episodes else np.zeros(0)

    def episode(self, e: int) -> dict[str, np.ndarray]:
        lo, hi = self.episode_starts[e], self.episode_starts[e + 1]
        return {name: getattr(self, name)[lo:hi] for name in FLOAT_FIELDS + FLAG_FIELDS}

    def select(self, episodes) -> "Demonstrations":
        """A new set made of the given episodes, in the given order."""
        episodes = [int(e) for e in episodes]
        parts = [self.episode(e) for e in episodes]
        lengths = [len(p["obs"]) for p in parts]
        arrays = {name: np.concatenate([p[name] for p in parts]) if parts else getattr(self, name)[:0]
                  for name in FLOAT_FIELDS + FLAG_FIELDS}
        return Demonstrations(self.env_id, **arrays, episode_starts=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64))

    def split(self, n_heldout: int, seed: int) -> tuple["Demonstrations", "Demonstrations", dict]:
        """(train, held-out, record): ``n_heldout`` episodes chosen by ``seed`` are held out."""
        if not 0 <= n_heldout < self.n_episodes:
            raise UserError(f"cannot hold out {n_heldout} of {self.n_episodes} demonstration episodes")
        order = np.random.default_rng(seed).permutation(self.n_episodes)
        heldout, train = sorted(order[:n_heldout].tolist()), sorted(order[n_heldout:].tolist())
        return self.select(train), self.select(heldout), {"seed": seed, "train": train, "heldout": heldout}

    @staticmethod
    def concatenate(parts: list["Demonstrations"]) -> "Demonstrations":
        env_ids = {p.env_id for p in parts}
        if len(env_ids) != 1:
            raise UserError(f"cannot mix demonstrations of several environments: {sorted(env_ids)}")
        arrays = {name: np.concatenate([getattr(p, name) for p in parts]) for name in FLOAT_FIELDS + FLAG_FIELDS}
        lengths = np.concatenate([p.lengths for p in parts])
        return Demonstrations(parts[0].env_id, **arrays, episode_starts=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64))

    # --- checks ---------------------------------------------------------------------
    def validate(self, env: gym.Env | None = None, env_id: str | None = None, source: str = "demonstrations") -> "Demonstrations":
        """Check env match, shapes, dtypes, episode boundaries and finite values; raise :class:`UserError`."""
        expected_id = env_id or (env.spec.id if env is not None and env.spec is not None else None)
        if expected_id is not None and self.env_id != expected_id:
            raise UserError(f"{source} are for {self.env_id}, not {expected_id}")
        n = len(self.obs)
        if self.obs.ndim != 2:
            raise UserError(f"{source}: obs has shape {self.obs.shape}, expected (N, obs_dim)")
        if self.actions.ndim != 2:
            raise UserError(f"{source}: actions has shape {self.actions.shape}, expected (N, action_dim)")
        expected = {"actions": (n, self.actions.shape[1]), "next_obs": self.obs.shape,
                    "rewards": (n,), "terminated": (n,), "truncated": (n,)}
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise UserError(f"{source}: {name} has shape {getattr(self, name).shape}, expected {shape}")
        for name in FLOAT_FIELDS:
            if not np.issubdtype(getattr(self, name).dtype, np.floating):
                raise UserError(f"{source}: {name} has dtype {getattr(self, name).dtype}, expected a float type")
            bad = ~np.isfinite(getattr(self, name))
            if bad.any():
                row = int(np.argwhere(bad)[0][0])
                raise UserError(f"{source}: {name} has {int(bad.sum())} non-finite values (first in row {row})")
        for name in FLAG_FIELDS:
            if getattr(self, name).dtype != np.bool_:
                raise UserError(f"{source}: {name} has dtype {getattr(self, name).dtype}, expected bool")
        starts = self.episode_starts
        if starts.ndim != 1 or len(starts) < 2 or starts[0] != 0 or starts[-1] != n or np.any(np.diff(starts) <= 0):
            raise UserError(f"{source}: episode_starts must rise strictly from 0 to {n} (the number of transitions)")
        ends = starts[1:] - 1
        inner = np.ones(n, bool)
        inner[ends] = False
        if np.any(self.terminated[inner] | self.truncated[inner]):
            raise UserError(f"{source}: an episode is marked terminated or truncated before its last step")
        if env is not None:
            obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
            if self.obs.shape[1] != obs_dim or self.actions.shape[1] != act_dim:
                raise UserError(f"{source}: obs/actions have widths {self.obs.shape[1]}/{self.actions.shape[1]}, "
                                f"but {self.env_id} has {obs_dim}/{act_dim}")
            low, high = env.action_space.low, env.action_space.high
            tol = 1e-5 * np.maximum(1.0, np.abs(high - low))
            if np.any(self.actions < low - tol) or np.any(self.actions > high + tol):
                raise UserError(f"{source}: actions lie outside the action bounds of {self.env_id}")
        return self

    # --- files ------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write a compressed ``.npz`` atomically (a temporary file, then rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, env_id=np.array(self.env_id),
                            **{name: getattr(self, name) for name in FLOAT_FIELDS + FLAG_FIELDS},
                            episode_starts=self.episode_starts)
        atomic_write_bytes(path, buffer.getvalue())
        return path


def atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_demos(path: str | os.PathLike, env: gym.Env | None = None, env_id: str | None = None) -> Demonstrations:
    """Load and validate a demonstration file; every problem is a one-line :class:`UserError`."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"demonstration file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in ("env_id", "episode_starts", *FLOAT_FIELDS, *FLAG_FIELDS) if k not in data.files]
            if missing:
                raise UserError(f"demonstration file {path} lacks the arrays {', '.join(missing)}")
            arrays = {k: data[k] for k in data.files}
    except UserError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise UserError(f"demonstration file {path} is corrupt or not an .npz archive ({type(exc).__name__}: {exc})") from None
    demos = Demonstrations(
        env_id=str(arrays["env_id"]),
        **{k: arrays[k] for k in FLOAT_FIELDS + FLAG_FIELDS},
        episode_starts=arrays["episode_starts"].astype(np.int64),
    )
    return demos.validate(env=env, env_id=env_id, source=f"demonstration file {path}")


def from_episodes(env_id: str, episodes: list[dict[str, np.ndarray]]) -> Demonstrations:
    """Build a set from per-episode dicts with the keys of :data:`FLOAT_FIELDS` and :data:`FLAG_FIELDS`."""
    if not episodes:
        raise UserError("no demonstration episodes given")
    arrays = {}
    for name in FLOAT_FIELDS:
        arrays[name] = np.concatenate([np.asarray(e[name], np.float32) for e in episodes])
    for name in FLAG_FIELDS:
        arrays[name] = np.concatenate([np.asarray(e[name], bool) for e in episodes])
    lengths = [len(e["obs"]) for e in episodes]
    return Demonstrations(env_id, **arrays, episode_starts=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64))
