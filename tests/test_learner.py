"""The host loop: interaction counting, no retracing, NaN handling, user envs."""

import gymnasium as gym
import jax
import numpy as np
import pytest
from conftest import without_wall_times

from acganirl.config import AgentConfig, TrainConfig
from acganirl.envs import InteractionCounter, make_env
from acganirl.errors import NonFiniteLoss, UserError
from acganirl.rl.learner import Learner

TINY = dict(total_steps=600, learning_starts=200, train_every=100, eval_every=300, eval_episodes=1,
            agent=AgentConfig(hidden=(16, 16), batch_size=16), progress=False)


def test_counter_counts_training_steps_and_not_evaluation():
    counter = InteractionCounter()
    learner = Learner(TrainConfig(env_id="Pendulum-v1", **TINY), counter=counter)
    result = learner.run()
    assert counter.count == 600 == result.interactions
    assert len(learner.evaluations) == 2  # at 300 and 600; its 2 x 200 evaluation steps are not counted
    other = InteractionCounter(1000)  # a counter shared with other parts of a run keeps counting
    Learner(TrainConfig(env_id="Pendulum-v1", **TINY), counter=other).run()
    assert other.count == 1600


def test_update_compiles_once():
    learner = Learner(TrainConfig(env_id="Pendulum-v1", **TINY))
    learner.run()
    update = learner.agent.update
    assert update._cache_size() == 1  # four calls (at 200..600), one trace
    learner.train(100)
    learner.train(100)
    assert update._cache_size() == 1
    learner.train(50)  # a different number of steps is a different shape: one more, by design
    assert update._cache_size() == 2


@pytest.mark.parametrize("env_id", ["InvertedPendulum-v5", "Hopper-v5", "HalfCheetah-v5", "Pendulum-v1",
                                    "Walker2d-v5", "Swimmer-v5"])
def test_every_supported_env_trains(env_id):
    cfg = TrainConfig(env_id=env_id, **{**TINY, "total_steps": 300, "eval_every": 300})
    learner = Learner(cfg)
    learner.config = cfg.replace(eval_episodes=1)
    learner.eval_env = gym.wrappers.TimeLimit(make_env(env_id), 50)  # keep evaluation short here
    result = learner.run()
    assert result.interactions == 300 and np.isfinite(learner.last_losses["critic_loss"])


def test_bad_envs_are_user_errors():
    with pytest.raises(UserError, match="unknown environment 'NoSuchEnv-v0'"):
        make_env("NoSuchEnv-v0")
    with pytest.raises(UserError, match="Discrete action space"):
        make_env("CartPole-v1")


def test_user_env_factory_and_custom_reward():
    """Any Gymnasium env (here a factory) and any reward function of (s, a, s')."""
    calls = []

    def reward_fn(params, obs, action, next_obs):
        calls.append(obs.shape)
        return -params * (action[..., 0] ** 2)

    cfg = TrainConfig(env_id="Pendulum-v1", **TINY)
    learner = Learner(cfg, env=lambda: gym.make("Pendulum-v1"), reward_fn=reward_fn, reward_params=np.float32(1.0))
    learner.run()
    assert calls and calls[0][-1] == 3  # traced once on batches of observations
    # the critic has learned values of the custom reward (<= 0), not of Pendulum's
    assert learner.last_losses["q_mean"] <= 0.0


def test_nan_loss_stops_and_keeps_last_good_checkpoint(tmp_path):
    cfg = TrainConfig(env_id="Pendulum-v1", **{**TINY, "total_steps": 2000, "checkpoint_every": 200})

    def reward_fn(params, obs, action, next_obs):
        return jax.numpy.where(params > 0, jax.numpy.nan, 0.0) * obs[..., 0]

    learner = Learner(cfg, run_dir=tmp_path / "run", reward_fn=reward_fn, reward_params=np.float32(0.0))
    for _ in range(1000):
        learner.step()
    assert learner.run_dir.has_checkpoint()
    before = learner.run_dir.checkpoint_path.read_bytes()
    learner.reward_params = np.float32(1.0)  # the reward turns NaN
    with pytest.raises(NonFiniteLoss, match="non-finite loss at interaction 1100 .*last good checkpoint"):
        learner.run()
    assert learner.run_dir.checkpoint_path.read_bytes() == before


def test_bad_config_values_are_user_errors():
    with pytest.raises(UserError, match="total_steps must be positive"):
        Learner(TrainConfig(env_id="Pendulum-v1", total_steps=0))
    with pytest.raises(UserError, match="multiple of policy_delay = 2"):
        Learner(TrainConfig(env_id="Pendulum-v1", train_every=101, agent=AgentConfig(td3=True)))


def test_observation_normalisation_is_used_by_the_host_actor():
    learner = Learner(TrainConfig(env_id="Pendulum-v1", normalize_obs=True, **TINY))
    learner.run()
    mean, std = learner.normalizer.stats()
    assert learner.normalizer.count == 600 + 4  # every observation seen: 600 steps and 4 resets (at 0, 200, 400, 600)
    assert np.all(std > 0) and not np.allclose(std, 1.0)
    policy = learner.policy()
    obs = np.array([1.0, 0.0, 0.5], np.float32)
    expected = np.asarray(learner.agent.act(learner.state, obs, (mean, std)))
    np.testing.assert_allclose(policy(obs), expected, rtol=1e-4, atol=1e-5)


def test_resume_drops_rows_written_after_the_checkpoint(tmp_path):
    cfg = TrainConfig(env_id="Pendulum-v1", **{**TINY, "total_steps": 1400, "eval_every": 100, "checkpoint_every": 200})
    Learner(cfg, run_dir=tmp_path / "full").run()
    part = Learner(cfg, run_dir=tmp_path / "part")
    while part.t < 1100:  # last checkpoint at the episode end at 1000; rows at 1100 come after it
        part.step()
    assert part.last_checkpoint_t == 1000 and part.metrics.rows == 11
    del part  # a crash: nothing more is written
    resumed = Learner.resume(tmp_path / "part")
    assert resumed.t == 1000 and resumed.metrics.rows == 10
    resumed.run()
    assert (tmp_path / "full" / "episodes.csv").read_bytes() == (tmp_path / "part" / "episodes.csv").read_bytes()
    full, part = (without_wall_times(tmp_path / name / "metrics.csv") for name in ("full", "part"))
    assert full == part and len(full) == 14


def test_the_profile_accounts_for_the_run_and_survives_a_resume(tmp_path):
    import json

    from acganirl.rl.profile import COMPONENTS

    config = TrainConfig(env_id="Pendulum-v1", **{**TINY, "checkpoint_every": 200})
    learner = Learner(config, run_dir=str(tmp_path / "run"))
    result = learner.run()
    report = json.loads((tmp_path / "run" / "profile.json").read_text())
    assert set(report["seconds"]) == {*COMPONENTS, "other"} and all(v >= 0 for v in report["seconds"].values())
    assert report["wall_time_s"] == pytest.approx(result.wall_time_s)
    # "other" closes the gap; the final checkpoint is written after the wall time was taken
    assert result.wall_time_s * (1 - 1e-9) <= sum(report["seconds"].values()) <= 1.1 * result.wall_time_s
    assert 1 - 1e-9 <= sum(report["share"].values()) <= 1.1
    assert report["seconds"]["policy_update"] > 0 and report["seconds"]["env"] > 0  # 4 update calls, 600 steps
    resumed = Learner.resume(str(tmp_path / "run"))
    assert resumed.profile.seconds["policy_update"] == pytest.approx(report["seconds"]["policy_update"])


def test_a_demo_share_fills_that_part_of_every_batch_with_demonstration_transitions():
    """demo_share 0.25 of a batch of 16: the first 4 pairs of every batch are demonstrations, the rest replay."""
    from acganirl.rl.buffer import ReplayBuffer

    n = 50
    demos = ReplayBuffer.of_transitions(np.full((n, 3), 7.0), np.full((n, 1), 0.5), np.arange(n, dtype=np.float32),
                                        np.full((n, 3), 8.0), np.zeros(n))
    learner = Learner(TrainConfig(env_id="Pendulum-v1", seed=0, demo_share=0.25, **TINY), demonstrations=demos)
    for _ in range(30):
        learner.step()
    batch = learner.sample_batch(100)
    assert batch["obs"].shape == (100, 1, 16, 3) and learner.agent.demo_rows == 4  # the rows bc_weight clones
    assert np.all(batch["obs"][:, :, :4] == 7.0) and np.all(batch["next_obs"][:, :, :4] == 8.0)
    assert np.all(batch["actions"][:, :, :4] == 0.5) and np.all(np.abs(batch["obs"][:, :, 4:, 0]) <= 1.0)  # cos(theta)
    assert len(np.unique(batch["rewards"][:, :, :4])) > 10  # sampled across the demonstrations, not one of them
    with pytest.raises(UserError, match="demo_share 0.25 needs demonstration transitions"):
        Learner(TrainConfig(env_id="Pendulum-v1", demo_share=0.25, **TINY))
    with pytest.raises(UserError, match=r"demo_share must be in \[0, 1\), got 1"):
        Learner(TrainConfig(env_id="Pendulum-v1", demo_share=1.0, **TINY), demonstrations=demos)
    for share, pairs in ((0.03, 0), (0.97, 16)):  # of a batch of 16: none, or nothing left for the replay
        with pytest.raises(UserError, match=f"^demo_share {share:g} of a batch of 16 is {pairs} demonstration pairs"):
            Learner(TrainConfig(env_id="Pendulum-v1", demo_share=share, **TINY), demonstrations=demos)
