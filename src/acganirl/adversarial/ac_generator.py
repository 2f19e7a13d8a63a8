"""The AC generator (paper Alg. 1, and Alg. 2's first loop), for every domain the project runs it in.

DDPG (a :class:`~acganirl.rl.learner.Learner`) whose reward learner is a
discriminator D (:class:`~acganirl.adversarial.generator_reward.DiscriminatorReward`)
trained beside it against the expert (s, a) pairs; after training, D_vir is a
rollout of the deterministic actor mu_theta on a fresh env (:func:`virtual_episodes`),
counted with the generator's own interactions. The MuJoCo pipeline, the grid world
and forecasting differ only in what they pass in: the env, the expert pairs and their
scaler, the configs, and where D_vir's episodes start.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from acganirl.adversarial.generator_reward import DiscriminatorReward, GeneratorRewardConfig
from acganirl.config import TrainConfig
from acganirl.envs import InteractionCounter, make_env
from acganirl.pairs import PairScaler
from acganirl.rl.buffer import ReplayBuffer
from acganirl.rl.learner import Learner, LearnerResult
from acganirl.rollout import rollout


def train_generator(train: TrainConfig, reward: GeneratorRewardConfig, expert: dict[str, np.ndarray],
                    scaler: PairScaler, seed: int, env=None, counter: InteractionCounter | None = None,
                    run_dir: str | Path | None = None,
                    reward_type: type[DiscriminatorReward] = DiscriminatorReward,
                    demonstrations: ReplayBuffer | None = None) -> tuple[Learner, LearnerResult]:
    """Train the AC generator on ``expert`` pairs ({"obs", "actions"}, env units); return it and its result.

    ``env``: a Gymnasium id or a zero-argument factory (default ``train.env_id``), the same that
    :func:`virtual_episodes` then makes D_vir's env from. ``counter``: the run's interaction counter
    (default a new one; either way ``learner.counter``). With ``run_dir`` the generator checkpoints
    there and resumes from it (:meth:`~acganirl.rl.learner.Learner.resume_or_start`). ``reward_type``:
    :class:`DiscriminatorReward` or a subclass that adds a known term to D's reward. ``demonstrations``: the
    expert transitions that ``train.demo_share`` of every policy batch is drawn from, paid by D like the rest.
    """
    reward_learner = reward_type(reward, expert, scaler, seed)
    learner = Learner.resume_or_start(train.replace(seed=seed), None if run_dir is None else str(run_dir), env=env,
                                      reward_learner=reward_learner, counter=counter,
                                      demonstrations=demonstrations)
    return learner, learner.run()


def virtual_episodes(learner: Learner, env, seeds: Iterable[int] | None = None, options: Iterable[dict] | None = None,
                     max_transitions: int | None = None) -> list[dict]:
    """D_vir: the deterministic actor mu_theta of ``learner`` on a fresh ``make_env(env)``, counted on its counter.

    ``seeds``, ``options`` and ``max_transitions`` say where episodes start and when the rollout
    stops (:func:`~acganirl.rollout.rollout`, whose per-episode dicts are returned).
    """
    return rollout(learner.policy(), learner.counter.wrap(make_env(env)), seeds, options, max_transitions)
