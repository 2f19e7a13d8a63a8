"""Named starting points for a pipeline run: ``paper`` (the paper's stated settings) and ``tuned``.

=====================  ====================  ===============================================
setting                paper                 tuned (the dataclass defaults)
=====================  ====================  ===============================================
training demos         32                    32
discount gamma         0.9                   0.99: at 0.9 the horizon (~10 steps) is shorter
                                             than a Hopper or HalfCheetah stride, and an
                                             InvertedPendulum fall takes longer than that
actor / critic lr      3e-4 (the paper's     3e-4
                       best of 1e-3, 3e-4,
                       1e-4)
policy update calls    every 200 steps       every 1000 steps (losses are logged per call,
                       (losses logged every  so ``paper`` logs them every 200 steps, as the
                       200 steps)            paper does)
=====================  ====================  ===============================================

The tuned preset also changes a few settings per env (:data:`TUNED_BY_ENV`, each
with the runs that chose it). Everything the paper does not state (widths, batch sizes, noise, update ratios,
the discriminator's penalty, the reward forms) is the same in both presets and
is documented on its config field. A preset applies the same settings to every
algorithm, so the comparison between them is like for like.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

from acganirl.errors import UserError
from acganirl.pipeline import PipelineConfig


def halfcheetah(base: PipelineConfig) -> PipelineConfig:
    """TD3 for both actor-critics and the zero-centred generator reward logit(D) on HalfCheetah-v5.

    With DDPG the policies saturate their actions and stand still (return about -600); with TD3 and
    the softplus reward the discriminator wins (accuracy 0.99 and 0.97) and its reward is flat.
    With TD3 and ``airl`` (the logit, which the gradient penalty keeps sloped and HalfCheetah, which
    never terminates, cannot exploit by ending episodes) the generator's actor reached 835 after
    34,000 interactions (seed 0). The MaxEnt IRL phase does not learn HalfCheetah yet (BENCHMARKS.md).
    """
    td3 = lambda cfg: replace(cfg, agent=replace(cfg.agent, td3=True))  # noqa: E731
    return replace(base, generator=td3(base.generator), policy=td3(base.policy),
                   generator_reward=replace(base.generator_reward, reward_form="airl"))


TUNED_BY_ENV: dict[str, Callable[[PipelineConfig], PipelineConfig]] = {"HalfCheetah-v5": halfcheetah}
"""Per-env changes of the tuned preset, each with the runs that chose it."""


def tuned(base: PipelineConfig) -> PipelineConfig:
    """The dataclass defaults, with the per-env changes of :data:`TUNED_BY_ENV`."""
    return TUNED_BY_ENV.get(base.env_id, lambda c: c)(base)


def paper(base: PipelineConfig) -> PipelineConfig:
    """Discount 0.9 and update calls every 200 steps. The discriminator's and the reward's steps per call
    shrink five-fold with the call interval, so their ratio to policy steps stays the tuned one."""
    def rl(cfg):
        return replace(cfg, agent=replace(cfg.agent, gamma=0.9, actor_lr=3e-4, critic_lr=3e-4), train_every=200)

    per_call = lambda n: max(1, n // 5)  # noqa: E731
    return replace(base, n_demos=32, generator=rl(base.generator), policy=rl(base.policy),
                   maxent=replace(base.maxent, steps_per_update=per_call(base.maxent.steps_per_update)),
                   generator_reward=replace(base.generator_reward,
                                            steps_per_update=per_call(base.generator_reward.steps_per_update)))


PRESETS: dict[str, Callable[[PipelineConfig], PipelineConfig]] = {"tuned": tuned, "paper": paper}


def preset_config(name: str, **fields) -> PipelineConfig:
    """The preset ``name`` applied to a config with ``fields`` set (algo, env_id, seed, ...)."""
    if name not in PRESETS:
        raise UserError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}")
    return PRESETS[name](PipelineConfig(**fields))
