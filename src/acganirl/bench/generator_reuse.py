"""A new AC-GAN-IRL run that starts from a finished generator phase of the same generator settings.

The AC generator's phase and D_vir read only part of a run's config: not the fields of
:data:`IRL_PHASE_FIELDS`, which only the MaxEnt IRL phase (or another algorithm) reads. Two
``ac-gan-irl`` runs whose configs differ only there make the same generator phase and the same
D_vir, so a suite that varies the IRL phase (pi_k's learner, r_phi, the warm start) need not make
them again: bench starts each new run's folder with a copy of a finished sibling's ``generator/``
(its checkpoint included: the warm start reads its actor-critic and replay), ``virtual_demos.npz``
and ``virtual.json``, and names the sibling in ``generator_from.json``. The run then resumes past
both phases, their interactions and wall seconds counted as the sibling's were (its summary,
metric 1 and wall seconds to the expert include them), and spends the rest of its budget in the IRL
phase. In the few-demo suite that is half of every such run.

Only phases a run finished with their checkpoint kept are reused; the committed result folders
keep no checkpoints, so there they are made again.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from acganirl.bench.keys import config_key, key_of_run_dir
from acganirl.config import from_dict, to_dict
from acganirl.pipeline_config import PipelineConfig
from acganirl.rundir import write_json
from acganirl.run_files import (CHECKPOINT, CONFIG, GENERATOR_DIR, GENERATOR_FROM, RESULT, SPLIT, VIRTUAL_DEMOS,
                                 VIRTUAL_META)

IRL_PHASE_FIELDS = ("total_steps", "stop_at_expert", "policy", "maxent", "warm_start", "warm_start_replay",
                    "critic_warmup_steps", "probe_share", "gan", "bc")
"""PipelineConfig fields that neither the AC generator's phase nor D_vir reads. A field added to the config
later is outside this list, so it is in the generator key until it is listed here: never a wrong reuse."""


def generator_key(config: PipelineConfig | dict) -> str | None:
    """The key of the run's generator phase and D_vir (the config without :data:`IRL_PHASE_FIELDS`), or None
    for an algorithm without an AC generator."""
    data = to_dict(config) if isinstance(config, PipelineConfig) else dict(config)
    if data.get("algo") != "ac-gan-irl":
        return None
    return config_key({k: v for k, v in data.items() if k not in IRL_PHASE_FIELDS})


def finished_generator_phase(path: Path) -> bool:
    """The run folder holds a finished generator phase with its checkpoint, and its D_vir."""
    generator = path / GENERATOR_DIR
    return all(p.is_file() for p in (generator / RESULT, generator / CHECKPOINT, path / VIRTUAL_DEMOS,
                                     path / VIRTUAL_META, path / SPLIT))


def generator_phases(run_dirs) -> dict[str, Path]:
    """Finished, reusable generator phases among ``run_dirs``, by generator key (the first found of a key)."""
    found: dict[str, Path] = {}
    for path in run_dirs:
        key = _generator_key_of_run_dir(path)
        if key is not None and key not in found and finished_generator_phase(path):
            found[key] = path
    return found


def _generator_key_of_run_dir(path: Path) -> str | None:
    """The generator key of a run folder's ``config.json`` (read through the current config class, as
    :func:`~acganirl.bench.keys.key_of_run_dir` reads it); None if it is not a pipeline run."""
    try:
        return generator_key(from_dict(PipelineConfig, json.loads((path / CONFIG).read_text())))
    except (OSError, ValueError, TypeError, AttributeError):
        return None


def start_from_generator_phase(config: PipelineConfig, run_dir: Path, source: Path) -> None:
    """Make ``run_dir`` a run of ``config`` whose generator phase and D_vir are copies of ``source``'s.

    The folder is written as a fresh run writes it (config, provenance, the demonstration split), then the
    phases are copied; the split must equal the source's (the same demonstrations), else nothing is kept."""
    from acganirl.pipeline import Pipeline

    key = generator_key(config)
    if key is None or key != _generator_key_of_run_dir(source):
        raise ValueError(f"{source} has other generator settings than the run to start in {run_dir}")
    Pipeline(config, run_dir)  # writes config.json, provenance.json and split.json, trains nothing
    if json.loads((run_dir / SPLIT).read_text()) != json.loads((source / SPLIT).read_text()):
        shutil.rmtree(run_dir)
        raise ValueError(f"{source} was trained on other demonstrations than the run to start in {run_dir}")
    shutil.copytree(source / GENERATOR_DIR, run_dir / GENERATOR_DIR)
    for name in (VIRTUAL_DEMOS, VIRTUAL_META):
        shutil.copy2(source / name, run_dir / name)
    write_json(run_dir / GENERATOR_FROM, {"run": str(source), "key": key_of_run_dir(source), "generator_key": key})
