"""The AC generator's learning signal: a discriminator trained beside it (paper Alg. 1 and Alg. 2, first loop).

Before every policy update call of the generator's :class:`~acganirl.rl.learner.Learner`,
D takes ``steps_per_update`` Adam steps on expert pairs from the training
demonstrations against generated pairs replayed from the generator's own buffer
(off-policy, as in Kostrikov et al. 2019); the policy update then relabels its
batch with r(s, a) computed from D's current logits.

Reward form: ``gail``, r = -log(1 - D(s, a)) = softplus(l) by default. It is
positive everywhere, so a terminal state, which bootstraps zero (eq. 11), is never
better than staying alive. That is the bias the paper's tasks want: their experts
do not end episodes on purpose (InvertedPendulum and HalfCheetah demonstrations
run the full 1000 steps; Hopper's end by falling). The alternative is an explicit
absorbing state with a learned reward (Kostrikov et al. 2019); for tasks whose
experts end episodes on purpose (reaching a goal), pick the zero-centred ``airl``
form (log D - log(1 - D)) instead. The form is a parameter.
"""

from __future__ import annotations

import jax
import numpy as np

from acganirl.adversarial.discriminator import DiscriminatorTrainer, reward_from_logits
from acganirl.config import GeneratorRewardConfig
from acganirl.optim import load_trainer_state, trainer_state_dict
from acganirl.pairs import PairScaler, sample_rows
from acganirl.rl.buffer import ReplayBuffer
from acganirl.rl.noise import LogProbFn


class DiscriminatorReward:
    """A :class:`~acganirl.rl.learner.RewardLearner` whose reward comes from D."""

    metric_names = ("disc_loss", "disc_accuracy_expert", "disc_accuracy_generated", "disc_entropy", "gen_reward_mean")

    def __init__(self, config: GeneratorRewardConfig, expert: dict[str, np.ndarray], scaler: PairScaler, seed: int):
        self.config = config
        self.expert = scaler.pairs(expert)
        self.scaler = scaler
        self.trainer = DiscriminatorTrainer(config.discriminator, self.expert["obs"].shape[1], self.expert["actions"].shape[1])
        self.state = self.trainer.init(jax.random.key(seed))
        self.rng = np.random.default_rng([seed, 1])

    @property
    def params(self):
        return self.state.params

    def reward_fn(self, params, obs, action, next_obs):
        s = self.scaler
        logits = self.trainer.net.apply(params, s.obs(obs), s.actions(action))
        return reward_from_logits(logits, self.config.reward_form)

    def update(self, buffer: ReplayBuffer, log_prob: LogProbFn | None = None) -> dict[str, float]:
        """``steps_per_update`` steps of D on expert pairs against pairs replayed from ``buffer``
        (``log_prob`` is not read: D needs no densities)."""
        shape = (self.config.steps_per_update, self.config.discriminator.batch_size)
        expert = sample_rows(self.rng, self.expert, shape)
        replay = buffer.sample(self.rng, shape)
        generated = self.scaler.pairs(replay)
        self.state, metrics = self.trainer.update(self.state, expert, generated)
        metrics = {k: float(v) for k, v in jax.device_get(metrics).items() if k in self.metric_names}
        logits = self.trainer.logits(self.state.params, generated["obs"][-1], generated["actions"][-1])
        metrics["gen_reward_mean"] = float(reward_from_logits(logits, self.config.reward_form).mean())
        return metrics

    def state_dict(self) -> dict:
        return trainer_state_dict(self.state, self.rng)

    def load_state_dict(self, state: dict) -> None:
        self.state = load_trainer_state(self.state, state, self.rng)
