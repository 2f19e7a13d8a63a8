"""A plain numpy ring replay buffer (host memory; batches go to jit as arrays)."""

from __future__ import annotations

import numpy as np


class ReplayBuffer:
    """Fixed-capacity ring of transitions (s, a, r, s', terminated, log pi(a|s)).

    ``terminated`` marks a true terminal state (bootstrapping stops); a time-limit
    truncation is not terminal and is stored as ``terminated=False``.
    ``log_probs`` is the log-density of the action under the policy that took it
    (the MaxEnt IRL phase's importance weights, eq. 24, read it).
    """

    FIELDS = ("obs", "actions", "rewards", "next_obs", "terminated", "log_probs")

    def __init__(self, capacity: int, obs_dim: int, action_dim: int):
        if capacity <= 0:
            raise ValueError(f"buffer capacity must be positive, got {capacity}")
        self.capacity = capacity
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.actions = np.zeros((capacity, action_dim), np.float32)
        self.rewards = np.zeros((capacity,), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.terminated = np.zeros((capacity,), np.float32)
        self.log_probs = np.zeros((capacity,), np.float32)
        self.cursor = 0
        self.size = 0

    def add(self, obs, action, reward, next_obs, terminated, log_prob: float = 0.0) -> None:
        i = self.cursor
        self.obs[i] = obs
        self.actions[i] = action
        self.rewards[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = terminated
        self.log_probs[i] = log_prob
        self.cursor = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    @classmethod
    def of_transitions(cls, obs, actions, rewards, next_obs, terminated) -> "ReplayBuffer":
        """A full buffer holding these transitions (behaviour log-densities 0: not a policy's)."""
        buffer = cls(len(obs), np.shape(obs)[1], np.shape(actions)[1])
        buffer.obs[:], buffer.actions[:], buffer.rewards[:] = obs, actions, rewards
        buffer.next_obs[:], buffer.terminated[:] = next_obs, terminated
        buffer.size = len(obs)
        return buffer

    @classmethod
    def of_demonstrations(cls, demos) -> "ReplayBuffer":
        """A full buffer of a :class:`~acganirl.demos.Demonstrations`' transitions (a learner's ``demonstrations``)."""
        return cls.of_transitions(demos.obs, demos.actions, demos.rewards, demos.next_obs, demos.terminated)

    def sample_indices(self, rng: np.random.Generator, shape) -> np.ndarray:
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        return rng.integers(0, self.size, size=shape)

    def sample_recent_indices(self, rng: np.random.Generator, shape, window: int) -> np.ndarray:
        """Uniform over the ``window`` most recently added transitions (all of them if fewer)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        back = rng.integers(1, min(window, self.size) + 1, size=shape)
        return (self.cursor - back) % self.capacity

    def gather(self, indices: np.ndarray) -> dict[str, np.ndarray]:
        """The transitions at ``indices`` (any shape), one array per field."""
        return {name: getattr(self, name)[indices] for name in self.FIELDS}

    def latest(self, n: int) -> dict[str, np.ndarray]:
        """The ``n`` most recently added transitions (all of them if fewer), oldest first."""
        n = min(n, self.size)
        return self.gather((self.cursor - np.arange(n, 0, -1)) % self.capacity)

    def sample(self, rng: np.random.Generator, shape) -> dict[str, np.ndarray]:
        return self.gather(self.sample_indices(rng, shape))

    # --- checkpointing: only the filled part is saved -------------------------
    def state_dict(self) -> dict:
        return {
            "capacity": self.capacity,
            "cursor": self.cursor,
            "size": self.size,
            **{name: getattr(self, name)[: self.size].copy() for name in self.FIELDS},
        }

    def resized(self, capacity: int) -> "ReplayBuffer":
        """A buffer of ``capacity`` holding the newest ``min(size, capacity)`` transitions, oldest first
        (this buffer itself when its capacity is already ``capacity``: slots keep their order)."""
        if capacity == self.capacity:
            return self
        order = (self.cursor - self.size + np.arange(self.size)) % self.capacity  # oldest to newest
        keep = order[max(0, self.size - capacity):]
        out = ReplayBuffer(capacity, self.obs.shape[1], self.actions.shape[1])
        for name in self.FIELDS:
            getattr(out, name)[: len(keep)] = getattr(self, name)[keep]
        out.size = len(keep)
        out.cursor = out.size % capacity
        return out

    @classmethod
    def from_state_dict(cls, state: dict) -> "ReplayBuffer":
        buffer = cls(state["capacity"], state["obs"].shape[1], state["actions"].shape[1])
        n = state["size"]
        for name in cls.FIELDS:
            getattr(buffer, name)[:n] = state[name]
        buffer.cursor, buffer.size = state["cursor"], n
        return buffer
