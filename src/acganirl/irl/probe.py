"""A probe: a second, freshly started policy on r_phi during the IRL phase, whose samples r_phi also trains against.

r_phi learns from the policies that sample for it: where pi_k never goes, nothing pushes it down. pi_k
starts as the generator's walking actor-critic, so the states a policy trained from scratch on the frozen
reward finds first (standing still on a terminating task, which a positive reward pays per step) are off
its line, and there r_phi can pay more than the demonstrations (BENCHMARKS.md, the retrains). The probe is
that policy, run beside pi_k: pi_k's settings, its own initialisation and replay, acting on the current
r_phi from its own random-action start. Before each of r_phi's updates it takes its share of the IRL phase's
interactions (counted like pi_k's), and that share of r_phi's sampled pairs comes from its replay, each
with the density of the probe's policy that took it. Its wall time is the IRL phase profile's ``probe``.

The probe is saved with pi_k, at pi_k's episode ends, which are mid-episode for the probe: on resume it
retakes its episode's actions up to that step (:meth:`~acganirl.rl.learner.Learner.load_state_dict`).
"""

from __future__ import annotations

import time

from acganirl.irl.reward import MaxEntReward
from acganirl.rl.buffer import ReplayBuffer
from acganirl.rl.learner import Learner
from acganirl.rl.noise import LogProbFn


class ReadOnlyReward:
    """The current r_phi for the probe to act on; its updates are :class:`ProbedReward`'s."""

    metric_names = ()

    def __init__(self, reward: MaxEntReward):
        self.reward = reward
        self.reward_fn = reward.reward_fn

    @property
    def params(self):
        return self.reward.params

    def update(self, buffer: ReplayBuffer, log_prob: LogProbFn | None = None) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass


class ProbedReward:
    """pi_k's :class:`~acganirl.rl.learner.RewardLearner`: before each update of ``reward``, ``probe`` steps until
    it is as far through its budget as ``policy`` (pi_k, set once it is built) will be through ``policy_budget`` at
    its next update (so that the probe's budget is spent by pi_k's last one); then
    r_phi takes its steps with the probe's share of the interactions (:attr:`share`) of its sampled pairs drawn
    from the probe's replay. The probe's state is checkpointed with pi_k's (one file, written atomically), so
    both resume from the same moment."""

    def __init__(self, reward: MaxEntReward, probe: Learner, policy_budget: int):
        self.reward = reward
        self.probe = probe
        self.policy_budget = policy_budget
        self.policy: Learner | None = None
        self.metric_names = reward.metric_names
        self.reward_fn = reward.reward_fn

    @property
    def params(self):
        return self.reward.params

    @property
    def share(self) -> float:
        """The probe's part of the IRL phase's interactions, and of r_phi's sampled pairs."""
        budget = self.probe.config.total_steps
        return budget / (budget + self.policy_budget)

    def update(self, buffer: ReplayBuffer, log_prob: LogProbFn | None = None) -> dict[str, float]:
        probe, budget, policy = self.probe, self.probe.config.total_steps, self.policy
        policy_next = min(policy.t + policy.config.train_every, self.policy_budget)  # where pi_k's next update is
        start = time.perf_counter()
        while probe.t < round(policy_next * budget / self.policy_budget):  # its last update: the probe's whole budget
            probe.step()
        probe_seconds = time.perf_counter() - start
        policy.profile.seconds["probe"] = policy.profile.seconds.get("probe", 0.0) + probe_seconds
        policy.profile.seconds["reward_update"] -= probe_seconds  # pi_k times this whole call as its reward update
        extra = probe.buffer if probe.buffer.size else None
        return self.reward.update(buffer, log_prob, extra=extra, extra_share=self.share)

    def state_dict(self) -> dict:
        return {"reward": self.reward.state_dict(), "probe": self.probe.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.reward.load_state_dict(state["reward"])
        self.probe.load_state_dict(state["probe"])
        self.probe.extend(self.probe.config.total_steps)  # a raised budget (its share of it) grows its replay
