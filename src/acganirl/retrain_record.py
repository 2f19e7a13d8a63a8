"""Which reward a retrain trains on: the SHA-256 of its reward file, in the retrain's ``reward_from.json``.

``acganirl retrain`` records it when a retrain starts and refuses to resume or extend a retrain whose run's reward
file changed since; ``acganirl bench``'s retrain stage does not take such a retrain as finished. Retrains made before
this record existed have none and are taken as trained on the reward file their run holds; resuming one records it.

What a retrain found is read against that reward by :func:`overrates` (no JAX here: bench's driver imports this).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from acganirl.demos import atomic_write_bytes
from acganirl.errors import UserError
from acganirl.run_files import REWARD, REWARD_FROM


def reward_digest(path: str | os.PathLike) -> str:
    """The SHA-256 of a reward file."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def record_reward(retrain_dir: str | os.PathLike, reward_path: str | os.PathLike, digest: str) -> None:
    atomic_write_bytes(Path(retrain_dir) / REWARD_FROM,
                       (json.dumps({"reward": str(reward_path), "sha256": digest}) + "\n").encode())


def trains_on(retrain_dir: str | os.PathLike, digest: str) -> bool:
    """Whether the retrain in ``retrain_dir`` was trained on the reward file of SHA-256 ``digest`` (True where it
    recorded none)."""
    path = Path(retrain_dir) / REWARD_FROM
    try:
        return json.loads(path.read_text())["sha256"] == digest
    except FileNotFoundError:
        return True
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UserError(f"{path} is not readable ({type(exc).__name__}: {exc}): move the retrain away to "
                        "retrain again") from None


def require_same_reward(retrain_dir: str | os.PathLike, reward_path: str | os.PathLike,
                        digest: str | None = None) -> None:
    """A one-line error where the retrain in ``retrain_dir`` was trained on another reward file than
    ``reward_path`` (of SHA-256 ``digest``, computed where not given) holds now."""
    if not trains_on(retrain_dir, digest or reward_digest(reward_path)):
        raise UserError(f"{retrain_dir} was trained on another reward file than {reward_path} holds now: move it "
                        "away to retrain on this one")


def reward_changed(retrain_dir: str | os.PathLike) -> bool:
    """Whether the reward file of the retrain's run (its parent folder) differs from the one it was trained on:
    False where either is missing, True where the record or the reward is unreadable (the retrain is then not
    taken as finished, and its next attempt says why)."""
    retrain_dir = Path(retrain_dir)
    reward = retrain_dir.parent / REWARD
    if not reward.is_file() or not (retrain_dir / REWARD_FROM).is_file():
        return False
    try:
        return not trains_on(retrain_dir, reward_digest(reward))
    except (UserError, OSError):
        return True


OVERRATED_MARGIN = 0.1
"""How much less true reward per step than the demonstrations', as a share of its size, counts as less: a retrain
that walks as the demonstration does, paid a little more by r_phi for 2% less true reward, is not overrated."""


def overrates(demonstrations: dict, latest: dict, margin: float = OVERRATED_MARGIN) -> bool:
    """r_phi pays the retrain's transitions more per step than the demonstrations while their true reward is lower
    by more than ``margin`` of the demonstrations': the fresh policy has found a state that r_phi overrates (on
    Walker2d-v5, a crouched stand paid 6.65 per step against the demonstration's 5.39; BENCHMARKS.md). Each dict
    has ``r_phi`` and ``true_reward`` per step."""
    lower = latest["true_reward"] < demonstrations["true_reward"] - margin * abs(demonstrations["true_reward"])
    return bool(latest["r_phi"] > demonstrations["r_phi"] and lower)
