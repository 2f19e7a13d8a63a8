"""Episodes of a fixed policy: demonstrations, D_vir, and the grid and forecasting generators' virtual plans.

Every rollout of the project runs here, so all of them share one convention for
where episodes start (``reset(seed=..., options=...)``, one pair per episode) and
for a transition cap (the last episode is cut there and marked truncated). The
env is the caller's: pass a counted one (:class:`~acganirl.envs.InteractionCounter`)
to charge the steps to a run.
"""

from __future__ import annotations

import itertools
from typing import Callable, Iterable, Iterator

import gymnasium as gym
import numpy as np

from acganirl.demos import FLAG_FIELDS, FLOAT_FIELDS

ARRAY_FIELDS = FLOAT_FIELDS + FLAG_FIELDS
"""The per-step arrays of an episode: obs, actions, next_obs, rewards, terminated, truncated
(an episode is what :func:`acganirl.demos.from_episodes` takes)."""


def episode_seeds(offset: int, seed: int, n: int | None = None) -> Iterator[int]:
    """Start seeds ``offset + 1000 * seed + i`` for i = 0, 1, ... (``n`` of them, or without end).

    The factor 1000 keeps the episodes of seeds s and s + 1 apart for up to 1000 episodes.
    """
    indices = range(n) if n is not None else itertools.count()
    return (offset + 1000 * seed + i for i in indices)


def rollout(policy: Callable[[np.ndarray], np.ndarray], env: gym.Env, seeds: Iterable[int] | None = None,
            options: Iterable[dict] | None = None, max_transitions: int | None = None) -> list[dict]:
    """Run ``policy`` (obs -> action) on ``env``: episode i starts from ``reset(seed=seeds[i], options=options[i])``.

    There are as many episodes as ``seeds`` or ``options`` hold (the shorter of the two when both are
    given; either may be endless when ``max_transitions`` is set). With ``max_transitions``, the
    rollout stops after that many steps in all: the last episode is cut and marked truncated.
    An episode runs until it terminates or is truncated.

    Returns one dict per episode: the arrays of :data:`ARRAY_FIELDS` ([T, ...], the actions as float32)
    and ``infos``, the T + 1 info dicts of the reset and of every step.
    """
    if seeds is None and options is None:
        raise ValueError("give the episodes' start seeds, options or both")
    starts = zip(itertools.repeat(None) if seeds is None else seeds,
                 itertools.repeat(None) if options is None else options)
    episodes, total = [], 0
    for seed, option in starts:
        if max_transitions is not None and total >= max_transitions:
            break
        obs, info = env.reset(seed=seed, options=option)
        steps, infos, done = [], [info], False
        while not done:
            action = np.asarray(policy(obs), np.float32)
            next_obs, reward, terminated, truncated, info = env.step(action)
            total += 1
            truncated = truncated or (max_transitions is not None and total >= max_transitions and not terminated)
            steps.append({"obs": obs, "actions": action, "next_obs": next_obs, "rewards": reward,
                          "terminated": terminated, "truncated": truncated})
            infos.append(info)
            obs, done = next_obs, terminated or truncated
        episodes.append({**{k: np.asarray([step[k] for step in steps]) for k in ARRAY_FIELDS}, "infos": infos})
    return episodes
