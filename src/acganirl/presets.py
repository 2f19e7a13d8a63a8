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
from acganirl.pipeline_config import PipelineConfig


def _td3(cfg):
    return replace(cfg, agent=replace(cfg.agent, td3=True))


def halfcheetah(base: PipelineConfig) -> PipelineConfig:
    """TD3, logit rewards for the generator and for r_phi, and pi_k warm-started from the generator.

    Runs (seed 0, BENCHMARKS.md) that chose each setting:

    * DDPG saturated its actions and stood still (return about -600); TD3 learns.
    * The generator's softplus reward went flat (D's accuracy 0.99 and 0.97); with the logit
      (``airl``), kept sloped by D's gradient penalty, the generator's actor reached 835 after
      34,000 interactions. HalfCheetah never terminates, so a reward's sign cannot be exploited.
    * r_phi by eq. 24's importance weights grew without bound on the demonstrations (mean 300
      against 0.06 on pi_k's samples after 62,000 steps, effective sample size 1.5 to 11 of 256)
      and pi_k stayed at -600. The discriminator (mixture-proposal) form failed another way:
      log pi_k of the narrow Gaussian at expert actions did all the discrimination and r_phi
      ranked pi_k's own pairs above the demonstrations. The ``logistic`` form with a gradient
      penalty of 10 learned from scratch, slowly and unsteadily (above 793 first at 82,000 steps, 637 at
      100,000).
    * With ``warm_start`` (actor and critic copied, r_phi first trained 1,000 steps against the
      generator's replay) pi_k went from the generator's 532 to 1,053 within 8,000 IRL-phase steps.
    """
    return replace(base, generator=_td3(base.generator), policy=_td3(base.policy), generator_steps=35_000,
                   warm_start=True, generator_reward=replace(base.generator_reward, reward_form="airl"),
                   maxent=replace(base.maxent, objective="logistic", output="linear", grad_penalty=10.0))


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


POLICY_AVERAGE = 2e-4
"""The few-demo preset's ``policy_average`` (both phases): a horizon of 5,000 actor steps, 10,000 env steps
under TD3's delay of 2. In one generator run (Hopper-v5-strong, one episode, seed 0;
``benchmarks/policy_average_probe.py``) the online actor fell from 3,058 to 66 in its last 4,000
interactions while this average stayed at 3,028 and 3,049; from 114,000 interactions on it stayed between
2,687 and 3,053, the online actor between 66 and 3,058. Rate 1e-3 fell to 1,278; 5e-5 lagged (below 700
until 128,000); it first reached 0.9 of R_expert at 104,000, 8,000 after the online actor."""


def few_demo(base: PipelineConfig) -> PipelineConfig:
    """One demonstration of a strong expert (``acganirl bench --suite few-demo``): the tuned preset with TD3 in
    both learner phases; the generator updates every 50 env steps (D 5 steps per call, the tuned ratio of one D
    step per 10 policy steps); half of a 300,000-interaction budget to the generator, 5% to D_vir, pi_k
    warm-started from the generator, and pi_k reading r_phi's Polyak average (rate 0.1 per update call: on
    ``make demo``'s seed 1 pi_k then held 1000 at every evaluation, where with r_phi itself it fell to about
    180 three times). In both phases the policy is an average of the actor's parameters
    (:data:`POLICY_AVERAGE`): evaluations, D_vir, the warm start and the saved policy read it, the online
    actor explores, and is not evaluated (``evaluate_online``: half the evaluation episodes, the same learning).
    pi_k continues the generator's data (``warm_start_replay``: its replay starts as the
    generator's, no random-action phase) and r_phi has D's gradient penalty (weight 10). On Hopper-v5-strong,
    one episode, seed 0 (BENCHMARKS.md): with neither, pi_k fell from the generator's 3,085 to about 1,000
    (standing still to the time limit) and ended at 0.33 of the expert; with the replay, 1.11 after a dip to
    300 for 10,000 interactions; with both, between 3,020 and 3,244 at every evaluation of the IRL phase.

    A starting point, not a result: BENCHMARKS.md ("One demonstration of a strong expert") has the runs
    measured with it and what they do not yet reach. The generator alone (TD3, updates every 50 steps, seed 0,
    one Hopper-v5-strong episode) was at 1,750 after 90,000 interactions.
    """
    cfg = tuned(base)
    generator = _td3(cfg.generator).replace(train_every=50, policy_average=POLICY_AVERAGE, evaluate_online=False)
    policy = _td3(cfg.policy).replace(policy_average=POLICY_AVERAGE, evaluate_online=False)
    return replace(cfg, generator=generator, policy=policy, generator_steps=150_000, virtual_steps=15_000,
                   generator_reward=replace(cfg.generator_reward, steps_per_update=5), warm_start=True,
                   warm_start_replay=True, maxent=replace(cfg.maxent, average=0.1, grad_penalty=10.0))


def few_demo_share_ln(base: PipelineConfig) -> PipelineConfig:
    """The few-demo preset with half of every batch of both learners drawn from the run's training
    demonstrations (``demo_share`` 0.5, paid by D in the generator and by r_phi in pi_k) and a LayerNorm in every
    hidden layer of both critics (``critic_layer_norm``), the two as RLPD pairs them. It is the few-demo
    suite's setting ``1 episode, demo share 0.5, critic LayerNorm`` (with ``n_demos`` 1), whose runs
    BENCHMARKS.md reports ("The LayerNorm setting"): with the share alone, the Ant-v5 generator's critic,
    fitted to the demonstration's actions only, overestimated the others and diverged; with both, each of
    Hopper-v5, HalfCheetah-v5, Walker2d-v5 and Ant-v5 ended above 0.9 of the expert on seeds 0-2, each run
    first at 0.9 within 100,000 interactions."""
    cfg = few_demo(base)

    def share_ln(train):
        return train.replace(demo_share=0.5, agent=replace(train.agent, critic_layer_norm=True))

    return replace(cfg, generator=share_ln(cfg.generator), policy=share_ln(cfg.policy))


PRESETS: dict[str, Callable[[PipelineConfig], PipelineConfig]] = {
    "tuned": tuned, "paper": paper, "few-demo": few_demo, "few-demo-share-ln": few_demo_share_ln}


def preset_config(name: str, **fields) -> PipelineConfig:
    """The preset ``name`` applied to a config with ``fields`` set (algo, env_id, seed, ...)."""
    if name not in PRESETS:
        raise UserError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}")
    return PRESETS[name](PipelineConfig(**fields))
