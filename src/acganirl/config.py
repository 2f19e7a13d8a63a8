"""Frozen configuration dataclasses, one docstring per field.

Anything that changes an array shape (widths, batch size, number of critics,
updates per call) is static for ``jax.jit``; changing it compiles a new update.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal


@dataclass(frozen=True)
class AgentConfig:
    """The DDPG actor-critic (paper Alg. 1), with TD3 as a flag."""

    hidden: tuple[int, ...] = (256, 256)
    """Widths of the fully connected ReLU layers of actor and critic (the paper uses two layers)."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actor mu_theta (the paper's best value, Sec. IV.A)."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critic Q_phi."""
    gamma: float = 0.99
    """Discount in the target value y = r + gamma * Q'(s', mu'(s')) (eq. 11). The paper uses 0.9."""
    tau: float = 0.005
    """Soft-update rate of the target networks (eqs. 14-15)."""
    batch_size: int = 256
    """Minibatch size N of eqs. 12-13."""
    td3: bool = False
    """TD3: twin critics (min of two targets), target policy smoothing and a delayed actor."""
    policy_delay: int = 2
    """With ``td3``: critic steps per actor step (and per target update)."""
    target_noise: float = 0.2
    """With ``td3``: std of the Gaussian smoothing noise on mu'(s'), as a fraction of the action half-range."""
    target_noise_clip: float = 0.5
    """With ``td3``: clip of the smoothing noise, as a fraction of the action half-range."""
    scan_unroll: int = 2
    """Scan steps unrolled per loop iteration of the jitted update (2 ran 15% faster than 1 on the 2-core development CPU; BENCHMARKS.md)."""

    @property
    def n_critics(self) -> int:
        return 2 if self.td3 else 1

    @property
    def actor_every(self) -> int:
        """Critic steps per actor step: 1 for DDPG, ``policy_delay`` for TD3."""
        return self.policy_delay if self.td3 else 1


@dataclass(frozen=True)
class TrainConfig:
    """One off-policy RL run on one environment."""

    env_id: str = "InvertedPendulum-v5"
    """Any Gymnasium id with a continuous (Box) action space."""
    seed: int = 0
    """Seeds network initialisation, exploration, replay sampling and every episode's start state."""
    total_steps: int = 100_000
    """Budget in environment interactions, counted on the run's interaction counter."""
    agent: AgentConfig = field(default_factory=AgentConfig)
    """The actor-critic."""
    buffer_size: int = 1_000_000
    """Capacity of the replay ring buffer, in transitions."""
    learning_starts: int = 5_000
    """Interactions with uniformly random actions before the first update."""
    train_every: int = 1_000
    """Environment steps between jitted update calls; each call runs ``train_every * updates_per_step`` steps."""
    updates_per_step: float = 1.0
    """Gradient steps (critic steps, for TD3) per environment step."""
    noise: Literal["gaussian", "ou"] = "gaussian"
    """Exploration: i.i.d. Gaussian, or the Ornstein-Uhlenbeck process (the paper's random process N)."""
    noise_scale: float = 0.1
    """Exploration std (Gaussian) or OU sigma, as a fraction of the action half-range."""
    ou_theta: float = 0.15
    """Mean-reversion rate of the OU process."""
    normalize_obs: bool = False
    """Running mean/std normalisation of observations fed to the networks."""
    eval_every: int = 2_000
    """Interactions between deterministic evaluations (metric 2)."""
    eval_episodes: int = 5
    """Episodes per evaluation, on separate, uncounted environments."""
    checkpoint_every: int = 20_000
    """A checkpoint is written at the first episode boundary after this many interactions since the last."""
    expert_return: float | None = None
    """Mean return of the expert demonstrations; metric 1 is the first evaluation reaching ``expert_fraction`` of it."""
    expert_fraction: float = 1.0
    """Fraction of ``expert_return`` that counts as reaching the expert (metric 1)."""
    stop_at_return: float | None = None
    """Stop early once an evaluation's mean return reaches this value."""
    progress: bool = True
    """Show a progress bar with interactions, steps/s and the last evaluation return."""

    def replace(self, **changes) -> "TrainConfig":
        return dataclasses.replace(self, **changes)


def to_dict(config) -> dict:
    """A JSON-ready dict of a (nested) config dataclass."""
    return dataclasses.asdict(config)


def from_dict(cls, data: dict):
    """Rebuild a nested config dataclass from :func:`to_dict` output."""
    import typing

    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for name, value in data.items():
        if name not in names:
            raise ValueError(f"unknown config field {cls.__name__}.{name}")
        if dataclasses.is_dataclass(hints[name]) and isinstance(value, dict):
            value = from_dict(hints[name], value)
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[name] = value
    return cls(**kwargs)
