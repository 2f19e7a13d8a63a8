"""Runs keyed by their resolved config, and the store that holds them.

The key of a run is the SHA-256 of its resolved :class:`PipelineConfig` as JSON with
sorted keys, without :data:`KEY_IGNORED` (fields that change how a run is shown or
how often it saves, never what it computes). The store is a folder of run
directories; bench names the ones it makes ``<algo>-<env>-s<seed>-<key[:8]>``, and
finds any pipeline run directory of the store (a ``train`` run too) by the key of
its ``config.json``, so the same resolved config is made once.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

from acganirl.bench.status import run_status
from acganirl.config import from_dict, to_dict
from acganirl.pipeline_config import PipelineConfig, read_extensions
from acganirl.run_files import CONFIG

KEY_IGNORED = ("progress", "checkpoint_every", "evaluate_online")
"""Fields left out of the key: a progress bar, checkpoints (a resumed run repeats an uninterrupted one), and
the online actor's diagnostic evaluation (on separate environments: the run learns the same, though its wall
seconds differ; a wall-clock comparison should not reuse a run made with the other setting)."""


def config_key(config: PipelineConfig | dict) -> str:
    """SHA-256 (hex) of the config's JSON with sorted keys, :data:`KEY_IGNORED` removed at every level."""
    data = to_dict(config) if isinstance(config, PipelineConfig) else config
    data = _without_ignored(json.loads(json.dumps(data)))  # tuples -> lists, as config.json holds them
    return hashlib.sha256(json.dumps(data, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _without_ignored(value):
    if isinstance(value, dict):
        return {k: _without_ignored(v) for k, v in value.items() if k not in KEY_IGNORED}
    if isinstance(value, list):
        return [_without_ignored(v) for v in value]
    return value


def run_name(config: PipelineConfig, key: str) -> str:
    """``<algo>-<env>-s<seed>-<key[:8]>``, the env id made safe for a folder name."""
    env = re.sub(r"[^A-Za-z0-9._-]+", "_", config.env_id)
    return f"{config.algo}-{env}-s{config.seed}-{key[:8]}"


def key_of_run_dir(path: Path) -> str | None:
    """The key of a pipeline run directory's ``config.json`` (read through the current config class,
    so fields added since it was written take their defaults); None if it is not a pipeline run.

    A run whose budget was raised (``train --resume DIR --steps N``, its ``extensions.json``) gets
    a key of its own, so a suite never takes it for a run given N from the start: the two match
    only when the old budget ended on an episode boundary and on the evaluation grid."""
    try:
        data = json.loads((path / CONFIG).read_text())
        key = config_key(from_dict(PipelineConfig, data))
        extensions = read_extensions(path)
        if extensions is not None:
            history = json.dumps(extensions, sort_keys=True)
            key = hashlib.sha256(f"{key}+extended:{history}".encode()).hexdigest()
        return key
    except (OSError, ValueError, TypeError, AttributeError):
        return None


class Store:
    """The run directories under one folder, indexed by key."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.by_key: dict[str, Path] = {}
        if self.root.is_dir():
            for config in sorted(self.root.glob(f"*/{CONFIG}")):
                key = key_of_run_dir(config.parent)
                if key is not None and (key not in self.by_key or _better(config.parent, self.by_key[key])):
                    self.by_key[key] = config.parent

    def path_for(self, name: str, key: str) -> Path:
        """Where the run of ``key`` lives: an existing run directory of that config, else ``root/name``."""
        return self.by_key.get(key, self.root / name)


def _better(candidate: Path, current: Path) -> bool:
    """Of two directories of one config, a finished one wins."""
    return run_status(candidate) == "finished" and run_status(current) != "finished"
