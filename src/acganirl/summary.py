"""A pipeline run's summary (``summary.json``), typed.

:class:`RunSummary` is what :class:`~acganirl.pipeline.Pipeline` builds at the end of a
run and what ``acganirl train`` and ``acganirl bench`` read. ``to_dict()`` is exactly the
JSON the run writes, and ``from_dict()`` / ``load()`` read any ``summary.json`` written so
far (the ones under ``benchmarks/results/`` included), so the file format is the one the
committed results have.

Metric 1 of a policy is the run's interaction count at its first evaluation reaching the
expert's return (None: never); metric 2 is its evaluation return.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path

from acganirl.algorithms import IRL_PHASE, algorithm
from acganirl.errors import UserError
from acganirl.rundir import write_json


@dataclass(frozen=True)
class PolicyResult:
    """Metric 1 and metric 2 of a policy trained by a learner and evaluated along the way: pi_k, or the
    generator's actor. The field order is the key order of ``summary.json``."""

    interactions_to_expert: int | None
    interactions_to_expert_irl_phase: int | None
    """Metric 1 counted from the start of the IRL phase (None for the generator's actor, which has none)."""
    reached_expert: bool
    metric1: str
    """Metric 1 in words: the count, or ``not reached within BUDGET``."""
    final_return: float | None
    best_return: float | None
    evaluations: int

    @classmethod
    def from_returns(cls, returns: list[float], reached: int | None, budget: int,
                     phase_start: int | None) -> "PolicyResult":
        """From a learner's evaluation returns and metric 1 on the run's counter; ``phase_start``: the counter
        when the IRL phase started (None for a policy outside it)."""
        return cls(interactions_to_expert=reached,
                   interactions_to_expert_irl_phase=None if reached is None or phase_start is None
                   else reached - phase_start,
                   reached_expert=reached is not None,
                   metric1=f"{reached}" if reached is not None else f"not reached within {budget}",
                   final_return=returns[-1] if returns else None, best_return=max(returns) if returns else None,
                   evaluations=len(returns))

    def to_dict(self, irl_phase: bool = True) -> dict:
        """As ``summary.json`` holds it; without ``interactions_to_expert_irl_phase`` unless ``irl_phase``."""
        out = dataclasses.asdict(self)
        if not irl_phase:
            del out["interactions_to_expert_irl_phase"]
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "PolicyResult":
        return cls(data["interactions_to_expert"], data.get("interactions_to_expert_irl_phase"),
                   data["reached_expert"], data["metric1"], data["final_return"], data["best_return"],
                   data["evaluations"])


@dataclass(frozen=True)
class CloneResult:
    """Behaviour cloning's policy, evaluated once after the regression (it takes no interactions).
    The field order is the key order of ``summary.json``."""

    final_return: float
    best_return: float
    """The one evaluation's return, as ``final_return``."""
    return_std: float
    reached_expert: bool
    interactions_to_expert: int | None
    """0 when the return reaches the expert's (no interactions were needed), else None."""
    interactions_to_expert_irl_phase: None
    final_bc_loss: float

    @classmethod
    def from_evaluation(cls, mean: float, std: float, bc_loss: float, target: float) -> "CloneResult":
        """From the evaluation's mean and std return, the last regression loss and metric 1's target return."""
        reached = mean >= target
        return cls(mean, mean, std, reached, 0 if reached else None, None, bc_loss)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "CloneResult":
        return cls(data["final_return"], data["best_return"], data["return_std"], data["reached_expert"],
                   data["interactions_to_expert"], data.get("interactions_to_expert_irl_phase"),
                   data["final_bc_loss"])


@dataclass(frozen=True)
class RunSummary:
    """A pipeline run's ``summary.json``."""

    algo: str
    env_id: str
    seed: int
    budget: int
    """The run's budget in interactions (``total_steps``; raised by an extension)."""
    expert_return: float
    expert_fraction: float
    eval_every: int
    """pi_k's evaluation interval: metric 1's resolution."""
    total_interactions: int
    """Interactions on the run's counter, every phase."""
    phase_interactions: dict[str, int]
    """Interactions per phase, in the order the phases ran (``generator``, ``virtual``, ``irl``, ``bc``)."""
    phase_wall_time_s: dict[str, float]
    policy: PolicyResult | CloneResult
    """The run's own policy: pi_k of the IRL phase, or the cloned policy."""
    generator: PolicyResult | None = None
    """The AC generator's actor (ac-gan-irl)."""
    budget_extended_from: tuple[int, ...] | None = None
    """The budgets before each extension (``extensions.json``); None: never extended."""

    @property
    def wall_time_s(self) -> float:
        """The run's wall time: the sum over its phases."""
        return float(sum(self.phase_wall_time_s.values()))

    def interactions(self, phase: str, missing: int = 0) -> int:
        """The interactions of ``phase`` (``missing`` if the run had no such phase)."""
        return self.phase_interactions.get(phase, missing)

    @property
    def irl_start(self) -> int:
        """The run's counter when the IRL phase started (its generator's and D_vir's interactions)."""
        return self.total_interactions - self.interactions(IRL_PHASE)

    def to_dict(self) -> dict:
        """Exactly the JSON of ``summary.json``, keys in its order."""
        out = {"algo": self.algo, "env_id": self.env_id, "seed": self.seed, "budget": self.budget,
               "expert_return": self.expert_return, "expert_fraction": self.expert_fraction,
               "eval_every": self.eval_every,
               "interactions": {"total": self.total_interactions, **self.phase_interactions},
               "wall_time_s": self.wall_time_s, "wall_time_by_phase_s": dict(self.phase_wall_time_s)}
        if self.budget_extended_from is not None:
            out["budget_extended_from"] = list(self.budget_extended_from)
        out["policy"] = self.policy.to_dict()
        if self.generator is not None:
            out["generator"] = self.generator.to_dict(irl_phase=False)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "RunSummary":
        """Read the JSON of a ``summary.json``."""
        interactions = dict(data["interactions"])
        total = interactions.pop("total")
        cloned = not algorithm(data["algo"]).has_irl_phase
        extended = data.get("budget_extended_from")
        return cls(algo=data["algo"], env_id=data["env_id"], seed=data["seed"], budget=data["budget"],
                   expert_return=data["expert_return"], expert_fraction=data["expert_fraction"],
                   eval_every=data["eval_every"], total_interactions=total, phase_interactions=interactions,
                   phase_wall_time_s=dict(data["wall_time_by_phase_s"]),
                   policy=(CloneResult if cloned else PolicyResult).from_dict(data["policy"]),
                   generator=PolicyResult.from_dict(data["generator"]) if data.get("generator") else None,
                   budget_extended_from=None if extended is None else tuple(extended))

    @classmethod
    def load(cls, path: str | os.PathLike) -> "RunSummary":
        """Read a ``summary.json``; a file that is not one is a one-line :class:`UserError`."""
        path = Path(path)
        try:
            return cls.from_dict(json.loads(path.read_text()))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise UserError(f"{path} is not a run summary ({type(exc).__name__}: {exc})") from None

    def save(self, path: str | os.PathLike) -> None:
        """Write ``summary.json`` atomically."""
        write_json(Path(path), self.to_dict())
