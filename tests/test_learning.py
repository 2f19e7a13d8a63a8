"""Learning tests with real thresholds on cheap tasks: the ``slow`` tier (``make test-all``)."""

import pytest

from acganirl.config import AgentConfig, TrainConfig
from acganirl.rl.learner import Learner

pytestmark = pytest.mark.slow


def test_ddpg_learns_pendulum():
    cfg = TrainConfig(env_id="Pendulum-v1", total_steps=12_000, learning_starts=2_000, eval_every=2_000,
                      eval_episodes=5, progress=False, seed=0)
    result = Learner(cfg).run()
    assert result.final_eval_return >= -250, result


def test_ddpg_learns_inverted_pendulum():
    cfg = TrainConfig(env_id="InvertedPendulum-v5", total_steps=40_000, learning_starts=2_000, eval_every=2_000,
                      eval_episodes=5, progress=False, stop_at_return=1000.0, agent=AgentConfig(), seed=0)
    result = Learner(cfg).run()
    assert result.best_eval_return >= 950, result
