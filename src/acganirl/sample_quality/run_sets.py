"""A run's three sets of (s, a) pairs: its training demonstrations, the held-out ones, and D_vir.

An ac-gan-irl or gan-irl run directory holds ``config.json``, ``split.json`` (the
demonstration episodes it trained on and those held out from it),
``virtual_demos.npz`` (D_vir: arrays ``obs`` and ``actions``) and
``virtual.json`` (for ac-gan-irl, the true returns and lengths of D_vir's
episodes). The held-out episodes are recomputed from the config
(:func:`acganirl.pipeline_config.demo_split`) and checked against ``split.json``; runs
on shipped demonstrations made before ``split.json`` existed use the shipped split.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acganirl.algorithms import VIRTUAL_ALGOS, algorithm
from acganirl.demos import Demonstrations
from acganirl.errors import UserError
from acganirl.pipeline_config import PipelineConfig, demo_split, read_pipeline_config
from acganirl.run_files import SPLIT, VIRTUAL_DEMOS, VIRTUAL_META
from acganirl.rundir import RunDir
from acganirl.shipped_data import DEFAULT_DATA_DIR


def pair_features(obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Rows x = [s, a]."""
    return np.concatenate([np.asarray(obs, np.float64), np.asarray(actions, np.float64)], axis=1)


@dataclass(frozen=True)
class RunSets:
    run_dir: Path
    config: PipelineConfig
    split: dict
    """Episode indices in the demonstration file: ``train`` and ``heldout``."""
    training: Demonstrations
    heldout: Demonstrations
    virtual: np.ndarray
    """D_vir as rows [s, a]."""
    virtual_returns: np.ndarray | None
    """True returns of D_vir's complete episodes (ac-gan-irl); None for generated pairs."""

    @property
    def label(self) -> str:
        return f"{self.config.algo} {self.config.env_id} s{self.config.seed}"

    @property
    def training_features(self) -> np.ndarray:
        return pair_features(self.training.obs, self.training.actions)

    @property
    def heldout_features(self) -> np.ndarray:
        return pair_features(self.heldout.obs, self.heldout.actions)


def load_run_sets(run_dir: str | Path, data_dir: Path = DEFAULT_DATA_DIR) -> RunSets:
    """Read and check the three sets of one run; every problem is a one-line :class:`UserError`."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UserError(f"run directory {run_dir} does not exist")
    config = read_pipeline_config(RunDir.open_existing(run_dir))
    source = algorithm(config.algo).virtual_source
    if source is None:
        raise UserError(f"{run_dir} ran {config.algo}, which makes no virtual samples: "
                        f"only {' and '.join(VIRTUAL_ALGOS)} runs do")
    if source == "noise-gan" and config.pair_obs_dims is not None:
        raise UserError(f"{run_dir}: its GAN made only the first pair_obs_dims={config.pair_obs_dims} observation "
                        "dimensions of D_vir (the rest are the demonstrations' mean): its samples cannot be compared whole")
    training, heldout, split = demo_split(config, data_dir)
    check_recorded_split(run_dir, config, split)
    if heldout.n_episodes == 0:
        raise UserError(f"{run_dir}: no demonstration episodes were held out "
                        f"(the file holds only n_demos={config.n_demos})")
    virtual = read_virtual(run_dir / VIRTUAL_DEMOS, training.obs.shape[1], training.actions.shape[1])
    # Only the AC generator's D_vir is episodes in the env, with true returns.
    returns = complete_episode_returns(run_dir / VIRTUAL_META, config) if source == "ac-generator" else None
    return RunSets(run_dir, config, split, training, heldout, virtual, returns)


def check_recorded_split(run_dir: Path, config: PipelineConfig, split: dict) -> None:
    """The split drawn now must be the one the run recorded; only shipped sets may lack a record."""
    path = run_dir / SPLIT
    if not path.is_file():
        if config.demos is not None:
            raise UserError(f"{run_dir} has no {SPLIT}: "
                            f"which episodes of {config.demos} it held out is not recorded")
        return
    try:
        recorded = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UserError(f"{path} is not valid JSON ({exc})") from None
    if any(recorded.get(key) != split[key] for key in ("train", "heldout")):
        raise UserError(f"{path} differs from the split of {split['demos']} now: "
                        "the demonstrations changed since the run")


def read_virtual(path: Path, obs_dim: int, action_dim: int) -> np.ndarray:
    """D_vir's rows [s, a], checked against the demonstrations' widths."""
    if not path.is_file():
        raise UserError(f"{path.parent} has no {path.name}: the run stopped before collecting D_vir, "
                        "or it ran with virtual_steps=0")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in ("obs", "actions") if k not in data.files]
            if missing:
                raise UserError(f"{path} lacks the arrays {', '.join(missing)}")
            obs, actions = data["obs"], data["actions"]
    except UserError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise UserError(f"{path} is corrupt or not an .npz archive ({type(exc).__name__}: {exc})") from None
    if obs.ndim != 2 or actions.ndim != 2 or len(obs) != len(actions) or len(obs) < 2:
        raise UserError(f"{path}: obs {obs.shape} and actions {actions.shape} are not two tables of the same rows")
    if (obs.shape[1], actions.shape[1]) != (obs_dim, action_dim):
        raise UserError(f"{path}: obs/actions have widths {obs.shape[1]}/{actions.shape[1]}, "
                        f"but the demonstrations have {obs_dim}/{action_dim}")
    features = pair_features(obs, actions)
    if not np.isfinite(features).all():
        raise UserError(f"{path} holds non-finite values")
    return features


def complete_episode_returns(path: Path, config: PipelineConfig) -> np.ndarray | None:
    """True returns of D_vir's episodes, less the last one when the ``virtual_steps`` budget may have cut it."""
    if not path.is_file():
        return None
    try:
        meta = json.loads(path.read_text())
        returns, lengths = np.asarray(meta["returns"], np.float64), np.asarray(meta["lengths"])
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
        raise UserError(f"{path} does not hold D_vir's returns and lengths ({type(exc).__name__}: {exc})") from None
    if len(returns) and lengths.sum() >= config.virtual_steps:
        returns = returns[:-1]
    return returns
