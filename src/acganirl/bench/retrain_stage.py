"""A suite's retrain stage: each finished IRL run's learned reward, retrained from scratch.

A suite with retrain stages (``Suite.retrains``, each a :class:`~acganirl.bench.suites.Retrain`) asks, after its
runs, what ``acganirl retrain`` asks of one run: does a fresh policy, with the run's pi_k settings (or the stage's
``learner``'s) and its own seed, learn the task on the frozen r_phi alone? For each stage, each selected finished
run of an algorithm with a MaxEnt IRL phase gets a retrain job whose folder is the one ``acganirl retrain`` writes
(``retrain-sSEED``, or ``retrain-LEARNER-sSEED``). Jobs go through the suite's runner like runs: one attempt per
fresh process, ``bench.json`` and ``error.json`` in the retrain's folder, a stopped retrain resumed from its
checkpoint and a finished one of a smaller budget extended; one made on a reward file its run has replaced since (an
extended run) is set aside and made again. A retrain reads its run's folder, so on Ray it needs a node that sees the
store.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from acganirl.algorithms import algorithm
from acganirl.bench.attempt import RETRAIN_TASK
from acganirl.bench.jobs import Job, read_record
from acganirl.bench.status import RunStatus
from acganirl.bench.suites import Retrain
from acganirl.errors import UserError
from acganirl.retrain_record import reward_changed
from acganirl.run_files import BENCH_ERROR, CHECKPOINT, CONFIG, METRICS, RESULT, REWARD_FROM


def retrain_status(path: Path, steps: int) -> RunStatus:
    """``finished``: its ``result.json`` has a budget of at least ``steps`` and its run's reward file is the one
    it was trained on; ``failed``: its last attempt failed; ``resumable``: a retrain was started (or finished on a
    smaller budget, which is extended, or on a reward file since replaced, which :func:`run_retrain` sets aside and
    makes again)."""
    result = path / RESULT
    if result.is_file() and (path / METRICS).is_file() and not reward_changed(path):
        try:
            if json.loads(result.read_text())["budget"] >= steps:
                return "finished"
        except (OSError, ValueError, KeyError, TypeError):
            pass
    if (path / BENCH_ERROR).is_file():
        return "failed"
    return "resumable" if (path / CONFIG).is_file() else "new"


@dataclass
class RetrainJob(Job):
    """The retrain of one finished run by the suite's ``stage`` (``path`` is its retrain folder; ``specs`` are the
    run's)."""

    stage: Retrain = field(kw_only=True)

    @property
    def config(self) -> dict:
        r = self.stage
        share = {"demo_share": r.demo_share} if r.demo_share else {}
        return {RETRAIN_TASK: {"steps": r.steps, "seed": r.seed, "learner": r.learner, **share}}

    @property
    def label(self) -> str:
        r = self.stage
        how = ([] if r.learner == "policy" else [f"{r.learner} settings"]) + \
            ([f"{r.demo_share:g} of each batch from the demonstrations"] if r.demo_share else [])
        how = f" ({', '.join(how)})" if how else ""
        return f"retrain s{r.seed}{how} of {self.specs[0].label}"

    @property
    def status(self) -> RunStatus:
        return retrain_status(self.path, self.stage.steps)


def retrain_jobs(jobs: list[Job], retrain: Retrain) -> list[RetrainJob]:
    """One retrain job per finished run of ``jobs`` that learns a reward (of ``retrain``'s algos, envs and
    settings)."""
    out = []
    for job in jobs:
        specs = selected_specs(job, retrain)
        if job.status != "finished" or not specs:
            continue
        path = job.path / retrain.folder
        out.append(RetrainJob(f"{job.key}-{path.name}", path, specs,
                              attempts=read_record(path).get("attempts", []), stage=retrain))
    return out


def stage_jobs(jobs: list[Job], stages: tuple[Retrain, ...]) -> list[RetrainJob]:
    """:func:`retrain_jobs` of every stage, stage by stage (their folders differ: :class:`~acganirl.bench.suites.Suite`
    refuses two stages of one folder name)."""
    return [r for stage in stages for r in retrain_jobs(jobs, stage)]


def selected_specs(job: Job, retrain: Retrain) -> list:
    """The run's specs whose reward ``retrain`` takes (its algorithm learns one; ``retrain``'s algos, envs and
    settings include it); specs of one config share the run, so any of them selects it."""
    return [s for s in job.specs
            if algorithm(s.algo).has_irl_phase and retrain.applies_to(s.algo, s.env_id, s.setting)]


def run_retrain(task: dict, path: Path) -> None:
    """Run or resume the retrain ``task`` ({"steps", "seed", "learner", "demo_share"}) in ``path``, a run folder's
    retrain folder."""
    from acganirl.reward_export import retrain

    run_dir = path.parent
    if not (run_dir / CONFIG).is_file():
        raise UserError(f"the retrain in {path} needs its run's folder {run_dir}, which this process cannot see")
    set_aside_if_reward_changed(path)
    start_clean(path)
    retrain(run_dir, task["steps"], task["seed"], out=path, progress=False, learner=task.get("learner", "policy"),
            demo_share=task.get("demo_share", 0.0))


def set_aside_if_reward_changed(path: Path) -> Path | None:
    """A retrain trained on a reward file its run no longer holds (the run was extended since) is renamed
    ``FOLDER.reward-DIGEST`` (the first 8 hex digits of the reward it trained on), so that the stage retrains the
    run's reward of now in ``path``; the new name, or None where the retrain trained on the run's reward (or none
    was made)."""
    if not reward_changed(path):
        return None
    try:
        old = json.loads((path / REWARD_FROM).read_text())["sha256"][:8]
    except (OSError, ValueError, KeyError, TypeError):
        old = "unreadable"
    aside = path.with_name(f"{path.name}.reward-{old}")
    n = 1
    while aside.exists():
        n += 1
        aside = path.with_name(f"{path.name}.reward-{old}-{n}")
    path.rename(aside)
    print(f"{path} was trained on a reward file its run no longer holds: moved to {aside.name}; retraining")
    return aside


def start_clean(path: Path) -> None:
    """Before a retrain in ``path``: a folder with a checkpoint goes on from it; one without a checkpoint is an
    attempt that stopped before its first (its evaluations cannot be continued) and is removed, unless it holds
    a finished retrain's ``result.json`` (a result folder copied without its checkpoint), which is kept."""
    import shutil

    if not path.exists() or (path / CHECKPOINT).is_file():
        return
    if (path / RESULT).is_file():
        raise UserError(f"{path} holds a finished retrain without its checkpoint (a copied result folder?), which "
                        "cannot be extended: move it away to retrain again")
    shutil.rmtree(path)
