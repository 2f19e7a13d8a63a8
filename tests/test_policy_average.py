"""TrainConfig.policy_average: the actor's moving average is the run's policy; the online actor explores."""

import csv

import jax
import numpy as np
import pytest
from conftest import without_wall_times

from acganirl.config import AgentConfig, TrainConfig
from acganirl.errors import UserError
from acganirl.rl.learner import ONLINE_RETURN, Learner

TINY = dict(env_id="Pendulum-v1", total_steps=600, learning_starts=200, train_every=100, eval_every=300,
            eval_episodes=1, agent=AgentConfig(hidden=(16, 16), batch_size=16, td3=True), progress=False)


def leaves(tree):
    return [np.asarray(x) for x in jax.tree.leaves(tree)]


def test_one_call_blends_the_average_with_the_rate_compounded_over_its_actor_steps():
    learner = Learner(TrainConfig(policy_average=0.01, **TINY))
    while learner.t < 200:
        learner.step()  # the first call is at t = 200, inside the last step
    before = leaves(learner.actor_average)
    learner.train(100)  # TD3: 100 critic steps, 50 actor steps
    rate = 1 - (1 - 0.01) ** 50
    for avg, old, online in zip(leaves(learner.actor_average), before, leaves(learner.state.actor_params)):
        np.testing.assert_allclose(avg, old + rate * (online - old), rtol=1e-5, atol=1e-7)
    assert not np.allclose(leaves(learner.actor_average)[0], leaves(learner.state.actor_params)[0])


def test_the_average_is_evaluated_and_saved_and_the_online_actor_explores(tmp_path):
    learner = Learner(TrainConfig(policy_average=0.05, **TINY), run_dir=tmp_path / "run")
    learner.run()
    obs = np.array([[1.0, 0.0, 0.5]], np.float32)
    averaged = learner.agent.actor.apply(learner.actor_average, obs)
    online = learner.agent.actor.apply(learner.state.actor_params, obs)
    np.testing.assert_allclose(learner.policy()(obs), averaged, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(learner.online_policy()(obs), online, rtol=1e-4, atol=1e-5)
    assert not np.allclose(averaged, online, atol=1e-4)
    mean = learner.online_policy()(obs)
    noise_density = learner.noise.log_prob_batch(np.zeros_like(mean))
    np.testing.assert_allclose(learner.behaviour_log_prob(obs, mean), noise_density, rtol=1e-5)
    with open(tmp_path / "run" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and all(np.isfinite(float(row[ONLINE_RETURN])) for row in rows)


def test_without_the_average_nothing_changes():
    learner = Learner(TrainConfig(**TINY))
    assert learner.actor_average is None and learner.online_policy() is learner.policy()
    learner.run()
    assert ONLINE_RETURN not in learner.evaluations[-1]


def test_without_the_online_evaluation_the_run_learns_the_same(tmp_path):
    both = Learner(TrainConfig(policy_average=0.05, **TINY), run_dir=tmp_path / "both")
    both.run()
    averaged_only = Learner(TrainConfig(policy_average=0.05, evaluate_online=False, **TINY), run_dir=tmp_path / "one")
    averaged_only.run()
    for a, b in zip(leaves((both.actor_average, both.state.actor_params, both.state.critic_params)),
                    leaves((averaged_only.actor_average, averaged_only.state.actor_params,
                            averaged_only.state.critic_params))):
        np.testing.assert_array_equal(a, b)
    rows, rows_one = without_wall_times(tmp_path / "both" / "metrics.csv"), without_wall_times(tmp_path / "one" / "metrics.csv")
    assert all(ONLINE_RETURN not in row for row in rows_one)
    assert [{k: v for k, v in row.items() if k != ONLINE_RETURN} for row in rows] == rows_one


def test_a_resumed_run_repeats_the_uninterrupted_one_average_included(tmp_path):
    cfg = TrainConfig(policy_average=0.05, **{**TINY, "total_steps": 1400, "eval_every": 100, "checkpoint_every": 200})
    full = Learner(cfg, run_dir=tmp_path / "full")
    full.run()
    part = Learner(cfg, run_dir=tmp_path / "part")
    while part.t < 1100:
        part.step()
    del part
    resumed = Learner.resume(tmp_path / "part")
    resumed.run()
    for a, b in zip(leaves(full.actor_average), leaves(resumed.actor_average)):
        np.testing.assert_array_equal(a, b)
    assert without_wall_times(tmp_path / "full" / "metrics.csv") == without_wall_times(tmp_path / "part" / "metrics.csv")


@pytest.mark.parametrize("rate", [0.0, 1.5, -0.1])
def test_a_rate_outside_the_unit_interval_is_a_user_error(rate):
    with pytest.raises(UserError, match="policy_average must be in"):
        Learner(TrainConfig(policy_average=rate, **TINY))
