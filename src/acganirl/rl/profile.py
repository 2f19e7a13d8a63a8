"""Where a learner's wall time goes, by component, so a user sees what a run's minutes were spent on.

Components (seconds, summed over the run, resumed sessions included):

================  ===================================================================
``env``           ``env.step`` and ``env.reset`` of the counted training env
``act``           the behaviour policy: the host actor mu(s) plus noise, or a uniform draw
``buffer``        storing transitions, observation statistics, sampling update batches
``policy_update`` the jitted actor-critic update call, until its metrics are on the host
``reward_update`` the reward learner's update (D of the adversarial phase, r_phi of MaxEnt IRL)
``evaluation``    deterministic evaluations on the separate, uncounted env
``checkpoint``    writing checkpoints
``probe``         the IRL phase's probe, inside r_phi's update calls (:mod:`acganirl.irl.probe`)
``other``         the rest of the loop: logging, progress bar, episode bookkeeping
================  ===================================================================

The clock is ``time.perf_counter``; the jitted update is timed until its metrics reach
the host, so dispatch and compute are both in ``policy_update``. A first call's
compilation is counted where it happens (mostly ``policy_update`` and ``reward_update``).
"""

from __future__ import annotations

import time
from contextlib import contextmanager

COMPONENTS = ("env", "act", "buffer", "policy_update", "reward_update", "evaluation", "checkpoint")


class Profile:
    """Seconds per component, accumulated with :meth:`time`; ``other`` is what the loop spent outside them."""

    def __init__(self, seconds: dict[str, float] | None = None):
        self.seconds = {name: 0.0 for name in COMPONENTS} | dict(seconds or {})
        self.seconds.pop("other", None)

    @contextmanager
    def time(self, component: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[component] += time.perf_counter() - start

    def report(self, wall_time_s: float) -> dict:
        """Seconds and shares of ``wall_time_s`` per component, ``other`` included (``profile.json``)."""
        seconds = dict(self.seconds)
        seconds["other"] = max(wall_time_s - sum(seconds.values()), 0.0)
        total = max(wall_time_s, 1e-12)
        return {"wall_time_s": wall_time_s, "seconds": seconds,
                "share": {name: value / total for name, value in seconds.items()}}
