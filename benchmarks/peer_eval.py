"""The evaluation a peer's learning-curve script shares with acganirl (``peer_curve.py``, ``gail_peer.py``).

It imports neither acganirl nor a peer library, so both benchmark-only venvs can use it: the
deterministic policy runs ``episodes`` episodes on a separate env, episode i from
``reset(seed=EVAL_SEED_OFFSET + seed + i)`` (acganirl's evaluation seeds), on the true reward.
"""

import csv
import time

import numpy as np

EVAL_SEED_OFFSET = 1_000_000


def evaluation_row(model, env, episodes: int, seed: int, interactions: int, t0: float) -> dict:
    """interactions, eval_return_mean, eval_return_std, wall_time_s (since ``t0``, this evaluation included) and
    eval_s (this evaluation's own seconds) of ``model.predict`` (an SB3 model)."""
    start, returns = time.perf_counter(), []
    for i in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED_OFFSET + seed + i)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return {"interactions": interactions, "eval_return_mean": float(np.mean(returns)),
            "eval_return_std": float(np.std(returns)), "wall_time_s": round(time.perf_counter() - t0, 1),
            "eval_s": round(time.perf_counter() - start, 2)}


def write_rows(path, rows: list[dict]) -> None:
    """All rows so far as a CSV (rewritten at each evaluation, so a stopped run keeps its curve)."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
