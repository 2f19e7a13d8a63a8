"""The four algorithms as data: their phases, the result rows they give, and where their virtual samples come from.

Every list of algorithms, and every question of the form "does this algorithm have a
generator / virtual samples / an IRL phase", reads :data:`ALGORITHMS`. Code that means
one algorithm in particular (a preset, the paper's AC-GAN-IRL-against-baselines table)
names it by its constant (:data:`AC_GAN_IRL`, ...).

=============  ============================  ==========================  ====================
algorithm      phases (``metrics.csv``,      result rows (part of        virtual samples
               ``summary.json``)             ``summary.json``)
=============  ============================  ==========================  ====================
``ac-gan-irl`` generator, virtual, irl       ac-gan-irl (policy),        the AC generator's
                                             generator-only (generator)  actor, in the env
``gan-irl``    virtual, irl                  gan-irl (policy)            a noise GAN
``irl``        irl                           irl (policy)                none
``bc``         bc                            bc (policy)                 none
=============  ============================  ==========================  ====================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from acganirl.errors import UserError

VirtualSource = Literal["ac-generator", "noise-gan"]
"""Where D_vir comes from: the AC generator's actor acting in the env (counted), or a noise GAN (no interactions)."""

GENERATOR, VIRTUAL, IRL_PHASE, BC_PHASE = "generator", "virtual", "irl", "bc"
"""Phase names, as ``summary.json``'s ``interactions`` and ``metrics.csv``'s ``phase`` spell them. A learner
phase (generator, irl) also names its sub-directory of the run folder."""
LEARNER_PHASES = (GENERATOR, IRL_PHASE)
"""Phases trained by a :class:`~acganirl.rl.learner.Learner`, each with its own sub-directory and losses."""


@dataclass(frozen=True)
class ResultRow:
    """One row of the result tables: a policy of a run, evaluated on the true reward."""

    name: str
    """The row's name in reports (``ac-gan-irl``, ``generator-only``, ...)."""
    part: Literal["policy", "generator"]
    """The part of ``summary.json`` that holds the policy's metrics."""
    phase: str
    """The ``metrics.csv`` phase whose evaluations are this policy's."""

    @property
    def in_irl_phase(self) -> bool:
        """The policy is pi_k of a MaxEnt IRL phase, so metric 1 also counts from the phase's start."""
        return self.phase == IRL_PHASE


@dataclass(frozen=True)
class Algorithm:
    """One algorithm of the pipeline (:mod:`acganirl.pipeline`)."""

    name: str
    phases: tuple[str, ...]
    """Its phases in the order they run; the last one trains the run's own policy."""
    virtual_source: VirtualSource | None
    """Where its virtual expert samples D_vir come from; None: it has none."""
    interacts: bool
    """It takes environment interactions (so metric 1 and a budget mean something)."""
    other_rows: tuple[ResultRow, ...] = ()
    """Result rows read from its runs besides its own policy's."""

    @property
    def rows(self) -> tuple[ResultRow, ...]:
        """The result rows its runs give: its own policy's (``summary.json``'s ``policy``) first."""
        return (ResultRow(self.name, "policy", self.phases[-1]), *self.other_rows)

    @property
    def has_generator(self) -> bool:
        """It trains the AC generator (an adversarial DDPG phase on the discriminator's reward)."""
        return GENERATOR in self.phases

    @property
    def has_irl_phase(self) -> bool:
        """It learns a reward r_phi by MaxEnt IRL (and so writes ``reward.msgpack`` and a learning curve)."""
        return IRL_PHASE in self.phases

    @property
    def makes_virtual(self) -> bool:
        return self.virtual_source is not None

    @property
    def learner_phases(self) -> tuple[str, ...]:
        """Its phases trained by a learner, in the order they run."""
        return tuple(p for p in self.phases if p in LEARNER_PHASES)

    def row_of_phase(self, phase: str) -> ResultRow:
        """The result row whose policy the ``metrics.csv`` rows of ``phase`` evaluate."""
        for row in self.rows:
            if row.phase == phase:
                return row
        raise ValueError(f"{self.name} has no result row of phase {phase!r}")


GENERATOR_ONLY = ResultRow("generator-only", "generator", GENERATOR)
"""The AC generator's actor mu_theta alone, read from the AC-GAN-IRL runs (not a run of its own)."""
AC_GAN_IRL = Algorithm("ac-gan-irl", (GENERATOR, VIRTUAL, IRL_PHASE), "ac-generator", interacts=True,
                       other_rows=(GENERATOR_ONLY,))
GAN_IRL = Algorithm("gan-irl", (VIRTUAL, IRL_PHASE), "noise-gan", interacts=True)
IRL = Algorithm("irl", (IRL_PHASE,), None, interacts=True)
BC = Algorithm("bc", (BC_PHASE,), None, interacts=False)

ALGORITHMS: tuple[Algorithm, ...] = (AC_GAN_IRL, GAN_IRL, IRL, BC)
ALGOS: tuple[str, ...] = tuple(a.name for a in ALGORITHMS)
# tyro reads a field's choices from its Literal; built from ALGOS so that the names are spelled once.
Algo = Literal[ALGOS]  # type: ignore[valid-type]
IRL_ALGOS: tuple[str, ...] = tuple(a.name for a in ALGORITHMS if a.has_irl_phase)
VIRTUAL_ALGOS: tuple[str, ...] = tuple(a.name for a in ALGORITHMS if a.makes_virtual)
GENERATOR_ALGOS: tuple[str, ...] = tuple(a.name for a in ALGORITHMS if a.has_generator)

ROWS: tuple[ResultRow, ...] = (*(a.rows[0] for a in ALGORITHMS), *(r for a in ALGORITHMS for r in a.other_rows))
"""Every result row: each algorithm's own policy, then the rows read from another algorithm's runs."""
ROW_ALGORITHM: dict[str, Algorithm] = {row.name: a for a in ALGORITHMS for row in a.rows}
"""The algorithm whose runs give each row."""
_BY_NAME = {a.name: a for a in ALGORITHMS}
_ROW_BY_NAME = {row.name: row for row in ROWS}


def algorithm(name: str) -> Algorithm:
    """The algorithm called ``name``; an unknown name is a one-line :class:`UserError`."""
    if name not in _BY_NAME:
        raise UserError(f"unknown algorithm {name!r}: choose one of {', '.join(ALGOS)}")
    return _BY_NAME[name]


def result_row(name: str) -> ResultRow:
    """The result row called ``name`` (``ac-gan-irl``, ``generator-only``, ...)."""
    return _ROW_BY_NAME[name]
