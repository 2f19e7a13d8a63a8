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

from dataclasses import dataclass

import jax
import numpy as np

from acganirl.adversarial.discriminator import DiscriminatorConfig, DiscriminatorTrainer, RewardForm, reward_from_logits
from acganirl.pairs import PairScaler, sample_rows


@dataclass(frozen=True)
class GeneratorRewardConfig:
    """The discriminator that trains the AC generator, and the reward it gives."""

    discriminator: DiscriminatorConfig = DiscriminatorConfig()
    """Network and optimiser of D."""
    steps_per_update: int = 100
    """D's Adam steps before each policy update call (with the default ``train_every = 1000``: one D step per 10 policy steps)."""
    reward_form: RewardForm = "gail"
    """How r(s, a) follows from D's logit l: gail = softplus(l), airl = l, gan = -softplus(-l)."""


class DiscriminatorReward:
    """A :class:`~acganirl.rl.learner.RewardLearner` whose reward comes from D."""

    metric_names = ("disc_loss", "disc_accuracy_expert", "disc_accuracy_generated", "disc_entropy", "gen_reward_mean")

    def __init__(self, config: GeneratorRewardConfig, expert: dict[str, np.ndarray], scaler: PairScaler, seed: int):
        self.config = config
        self.expert = {"obs": np.asarray(scaler.obs(expert["obs"]), np.float32),
                       "actions": np.asarray(scaler.actions(expert["actions"]), np.float32)}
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

    def update(self, learner) -> dict[str, float]:
        shape = (self.config.steps_per_update, self.config.discriminator.batch_size)
        expert = sample_rows(self.rng, self.expert, shape)
        replay = learner.buffer.sample(self.rng, shape)
        generated = {"obs": np.asarray(self.scaler.obs(replay["obs"]), np.float32),
                     "actions": np.asarray(self.scaler.actions(replay["actions"]), np.float32)}
        self.state, metrics = self.trainer.update(self.state, expert, generated)
        metrics = {k: float(v) for k, v in jax.device_get(metrics).items() if k in self.metric_names}
        logits = self.trainer.logits(self.state.params, generated["obs"][-1], generated["actions"][-1])
        metrics["gen_reward_mean"] = float(reward_from_logits(logits, self.config.reward_form).mean())
        return metrics

    def state_dict(self) -> dict:
        return {"params": jax.device_get(self.state.params), "opt_state": jax.device_get(self.state.opt_state),
                "key": np.asarray(jax.random.key_data(self.state.key)), "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        to_jax = lambda tree: jax.tree.map(jax.numpy.asarray, tree)  # noqa: E731
        self.state = self.state.replace(params=to_jax(state["params"]), opt_state=to_jax(state["opt_state"]),
                                        key=jax.random.wrap_key_data(jax.numpy.asarray(state["key"])))
        self.rng.bit_generator.state = state["rng"]
