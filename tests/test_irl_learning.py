"""Learning tests of the three IRL algorithms and of the learned reward (real thresholds, cheap tasks).

InvertedPendulum-v5 rewards survival, so any reward that keeps the pole up
scores 1000; Pendulum-v1 never terminates, so surviving is worth nothing there
and a policy trained on a constant reward must do clearly worse than one
trained on the recovered reward.
"""

import numpy as np
import pytest

from acganirl.adversarial.gan import GANConfig
from acganirl.config import TrainConfig
from acganirl.pipeline import PipelineConfig, run_pipeline
from acganirl.reward_export import retrain
from acganirl.rl.learner import Learner

QUIET = TrainConfig(learning_starts=2_000, progress=False)
SETTINGS = {
    # env: (budget, generator_steps, virtual_steps, threshold)
    "InvertedPendulum-v5": (40_000, 15_000, 2_000, 950.0),
    "Pendulum-v1": (40_000, 12_000, 2_000, -250.0),
}


def config(algo: str, env_id: str) -> PipelineConfig:
    budget, generator_steps, virtual_steps, threshold = SETTINGS[env_id]
    return PipelineConfig(algo=algo, env_id=env_id, seed=0, total_steps=budget, generator_steps=generator_steps,
                          virtual_steps=virtual_steps, expert_return=threshold, stop_at_expert=True,
                          generator=QUIET, policy=QUIET.replace(noise_scale=0.2), gan=GANConfig(steps=3_000))


def check_reaches(summary: dict, threshold: float) -> None:
    p = summary["policy"]
    assert p["reached_expert"] and p["best_return"] >= threshold, summary
    assert summary["interactions"]["total"] <= summary["budget"]
    assert p["interactions_to_expert"] - p["interactions_to_expert_irl_phase"] == (
        summary["interactions"].get("generator", 0) + summary["interactions"].get("virtual", 0)), summary


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ac-gan-irl", "gan-irl", "irl"])
def test_irl_algorithms_reach_950_on_inverted_pendulum(algo, tmp_path):
    summary = run_pipeline(config(algo, "InvertedPendulum-v5"), tmp_path / "run")
    check_reaches(summary, 950.0)
    if algo == "ac-gan-irl":
        assert summary["interactions"]["generator"] == 15_000 and summary["interactions"]["virtual"] == 2_000
    else:
        assert "generator" not in summary["interactions"]


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ac-gan-irl", "gan-irl", "irl"])
def test_irl_algorithms_reach_minus_250_on_pendulum_and_the_reward_retrains(algo, tmp_path):
    summary = run_pipeline(config(algo, "Pendulum-v1"), tmp_path / "run")
    check_reaches(summary, -250.0)
    if algo == "irl":  # the learned reward, frozen, trains a fresh policy from scratch
        _, result = retrain(tmp_path / "run", steps=30_000, seed=1, progress=False)
        assert result.best_eval_return >= -300, result


@pytest.mark.slow
def test_a_constant_reward_does_not_solve_pendulum():
    """The control for the Pendulum bars: surviving is not enough there."""
    ones = lambda params, obs, action, next_obs: np.float32(1.0) + 0.0 * obs[..., 0]  # noqa: E731
    cfg = QUIET.replace(env_id="Pendulum-v1", total_steps=20_000, seed=0)
    result = Learner(cfg, reward_fn=ones).run()
    assert result.best_eval_return < -600, result
