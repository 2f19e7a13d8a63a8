"""Normalised returns: (R - R_random) / (R_expert - R_random), the few-demo protocol's score.

R_random is the uniform-random policy's mean return on the task, measured once per
environment (:func:`measure_random_return`, ``acganirl shipped --measure-random``) and
recorded in the manifest's ``random_policy`` table beside the shipped sets, so that every
report divides by the same number. R_expert is the expert's level: the mean return of the
shipped set's training episodes (not of the one episode a few-demo run is given).

IQ-Learn's tables divide by R_expert alone (R / R_expert); :func:`expert_ratio` is that
number, for comparisons with published marks.
"""

from __future__ import annotations

import os
import time

import numpy as np

from acganirl.errors import UserError
from acganirl.shipped_data import DEFAULT_DATA_DIR, manifest_path, read_manifest, update_manifest_table

LAST_EVALUATIONS = 5
"""A curve's final score is the mean of its last this many evaluations (the few-demo protocol's "final")."""
RANDOM_EPISODES = 100
RANDOM_SEED_OFFSET = 3_000_000
"""Episode i of the random policy's measurement starts from ``reset(seed=RANDOM_SEED_OFFSET + i)``; its
actions come from ``numpy.random.default_rng(RANDOM_SEED_OFFSET)``."""


def normalised_return(returns, random_return: float, expert_return: float) -> np.ndarray:
    """(R - R_random) / (R_expert - R_random): 0 is the random policy, 1 the expert."""
    if not expert_return > random_return:
        raise UserError(f"expert return {expert_return} is not above the random policy's {random_return}")
    return (np.asarray(returns, np.float64) - random_return) / (expert_return - random_return)


def expert_ratio(returns, expert_return: float) -> np.ndarray:
    """R / R_expert, the normalisation of IQ-Learn's and DAC's tables."""
    return np.asarray(returns, np.float64) / expert_return


def measure_random_return(env_id: str, episodes: int = RANDOM_EPISODES) -> dict:
    """The uniform-random policy's returns on ``env_id`` (fixed seeds), as the manifest records them."""
    from acganirl.envs import evaluate, make_env

    env = make_env(env_id)
    rng = np.random.default_rng(RANDOM_SEED_OFFSET)
    low, high = env.action_space.low, env.action_space.high
    started = time.perf_counter()
    result = evaluate(lambda obs: rng.uniform(low, high).astype(np.float32), env, episodes, RANDOM_SEED_OFFSET)
    env.close()
    return {"mean": result.mean, "std": result.std, "episodes": episodes,
            "mean_length": float(result.lengths.mean()),
            "seeds": f"reset(seed={RANDOM_SEED_OFFSET} + i), actions from default_rng({RANDOM_SEED_OFFSET})",
            "wall_time_s": round(time.perf_counter() - started, 1)}


def record_random_return(env_id: str, data_dir: str | os.PathLike = DEFAULT_DATA_DIR) -> dict:
    """Measure the random policy on ``env_id`` and write it to the manifest's ``random_policy`` table."""
    record = measure_random_return(env_id)
    update_manifest_table(manifest_path(data_dir), "random_policy", env_id, record)
    return record


def random_return(env_id: str, data_dir: str | os.PathLike = DEFAULT_DATA_DIR) -> float:
    """R_random of ``env_id`` as the manifest records it; a clear error where it was never measured."""
    table = read_manifest(manifest_path(data_dir)).get("random_policy", {})
    if env_id not in table:
        raise UserError(f"no random-policy return recorded for {env_id}: run acganirl shipped --measure-random {env_id}")
    return float(table[env_id]["mean"])
