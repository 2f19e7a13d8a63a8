"""Import and export of Minari datasets (Farama's standard offline-RL format).

A Minari episode of T steps stores T + 1 observations (the first and the
final one); our format stores (obs, next_obs) per transition. Export writes
``observations = [obs_0, ..., obs_{T-1}, next_obs_{T-1}]``; import reads them back.
Datasets live under Minari's datasets folder (``MINARI_DATASETS_PATH``, default
``~/.minari/datasets``) or under ``root`` when given.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from pathlib import Path

import numpy as np

from acganirl.demos import Demonstrations, from_episodes
from acganirl.errors import UserError


@contextlib.contextmanager
def _datasets_root(root: str | os.PathLike | None):
    if root is None:
        yield
        return
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(root).resolve())
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def to_minari(demos: Demonstrations, dataset_id: str, root: str | os.PathLike | None = None,
              description: str = "demonstrations written by acganirl") -> Path:
    """Write ``demos`` as the local Minari dataset ``dataset_id``; returns its folder."""
    import minari
    from minari.data_collector import EpisodeBuffer

    episodes = []
    for e in range(demos.n_episodes):
        ep = demos.episode(e)
        if not np.array_equal(ep["next_obs"][:-1], ep["obs"][1:]):
            raise UserError(f"episode {e}: next_obs differs from the following obs, which Minari's format cannot store")
        episodes.append(EpisodeBuffer(
            id=e,
            observations=np.concatenate([ep["obs"], ep["next_obs"][-1:]]),
            actions=ep["actions"],
            rewards=ep["rewards"].astype(np.float64),
            terminations=ep["terminated"],
            truncations=ep["truncated"],
            infos={},
        ))
    with _datasets_root(root), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Minari warns about unset author/permalink metadata
        try:
            dataset = minari.create_dataset_from_buffers(
                dataset_id, episodes, env=demos.env_id, algorithm_name="acganirl", description=description)
        except ValueError as exc:
            raise UserError(f"cannot write Minari dataset {dataset_id}: {exc}") from None
        return Path(dataset.spec.data_path).parent


def from_minari(dataset_id: str, root: str | os.PathLike | None = None, env_id: str | None = None) -> Demonstrations:
    """Read the local Minari dataset ``dataset_id`` (flat Box observations and actions) as demonstrations."""
    import minari

    with _datasets_root(root), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            dataset = minari.load_dataset(dataset_id)
        except (FileNotFoundError, ValueError, KeyError) as exc:
            raise UserError(f"cannot load Minari dataset {dataset_id}: {exc}") from None
        dataset_env = dataset.env_spec.id if dataset.env_spec is not None else None
        env_id = env_id or dataset_env
        if env_id is None:
            raise UserError(f"Minari dataset {dataset_id} names no environment: give the env id")
        episodes = []
        for ep in dataset.iterate_episodes():
            obs = np.asarray(ep.observations)
            if not isinstance(ep.observations, np.ndarray) or obs.ndim != 2:
                raise UserError(f"Minari dataset {dataset_id} has non-flat observations; only flat Box spaces are supported")
            episodes.append({"obs": obs[:-1], "next_obs": obs[1:], "actions": np.asarray(ep.actions),
                             "rewards": np.asarray(ep.rewards), "terminated": np.asarray(ep.terminations),
                             "truncated": np.asarray(ep.truncations)})
    return from_episodes(env_id, episodes).validate(env_id=env_id, source=f"Minari dataset {dataset_id}")
