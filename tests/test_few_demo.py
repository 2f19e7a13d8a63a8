"""The few-demo protocol: its demonstrations, its normalisation and its suite without training, and its preset
end to end on a tiny budget."""

import csv
import dataclasses
import json

import numpy as np
import pytest

from acganirl.bench.runspec import expand
from acganirl.bench.suites import (FEW_DEMO, FEW_DEMO_ENVS, FEW_DEMO_SHARE, FEW_DEMO_SHARE_LN, FEW_DEMO_SUBSAMPLED_LN, SUITES,
                                   Setting, suite_from_dict, suite_to_dict)
from acganirl.config import AgentConfig, MaxEntConfig, TrainConfig
from acganirl.demos import from_episodes
from acganirl.errors import UserError
from acganirl.experts import ExpertLevel
from acganirl.normalise import expert_ratio, measure_random_return, normalised_return, random_return
from acganirl.pipeline_config import PipelineConfig, check_pipeline_config, demo_split, subsample


def _episode(length, start):
    t = np.arange(start, start + length, dtype=np.float32)[:, None]
    flags = np.zeros(length, bool)
    terminated = flags.copy()
    terminated[-1] = True
    return {"obs": t, "actions": np.zeros((length, 1), np.float32), "next_obs": t + 1,
            "rewards": np.ones(length, np.float32), "terminated": terminated, "truncated": flags}


def test_subsample_keeps_one_in_k_from_a_seeded_offset_per_episode():
    demos = from_episodes("Pendulum-v1", [_episode(45, 0), _episode(7, 100)])
    kept, offsets = subsample(demos, 20, seed=3)
    expected = np.random.default_rng([3, 20]).integers(0, 20, size=2)
    first = np.arange(expected[0], 45, 20)
    second = [100 + min(int(expected[1]), 6) + k for k in range(0, 7 - min(int(expected[1]), 6), 20)]
    assert offsets == expected.tolist()
    assert kept.obs[:, 0].tolist() == [*first.tolist(), *second]
    assert kept.next_obs[:, 0].tolist() == (kept.obs[:, 0] + 1).tolist()  # each pair keeps its own s'
    assert kept.lengths.tolist() == [len(first), len(second)]
    assert subsample(demos, 20, seed=3)[1] == offsets  # a function of the seed


def test_one_strong_episode_and_the_sets_level():
    config = PipelineConfig(env_id="Hopper-v5", demo_set="Hopper-v5-strong", n_demos=1, expert_level="set")
    train, heldout, split = demo_split(config)
    assert train.n_episodes == 1 and heldout.n_episodes == 8
    assert split["demos"] == "shipped Hopper-v5-strong"
    assert split["train_returns"] == pytest.approx([float(train.returns[0])])
    whole, _, _ = demo_split(config.replace(n_demos=32))
    assert split["split_mean_return"] == pytest.approx(float(whole.returns.mean()))
    four, _, record = demo_split(config.replace(n_demos=4, demo_subsample=20))
    assert four.n_transitions == sum(len(range(o, n, 20)) for o, n in zip(record["subsample_offsets"],
                                                                           whole.lengths[:4]))
    assert record["train_returns"] == pytest.approx(whole.returns[:4].tolist())  # the whole episodes' returns


@pytest.mark.parametrize("changes, message", [
    ({"demo_set": "Hopper-v5-strong"}, "holds Hopper-v5 demonstrations, not InvertedPendulum-v5"),
    ({"demo_set": "Nope-v0"}, "no shipped demonstrations named 'Nope-v0'"),
])
def test_a_wrong_demo_set_is_one_line(changes, message):
    with pytest.raises(UserError, match=message):
        demo_split(PipelineConfig(**changes))


@pytest.mark.parametrize("changes, message", [
    ({"demo_subsample": 0}, "demo_subsample must be at least 1"),
    ({"demos": "x.npz", "demo_set": "Hopper-v5-strong"}, "either demos"),
    ({"maxent": MaxEntConfig(input_noise=-0.1)}, "maxent.input_noise is a std: it must be non-negative, got -0.1"),
    ({"maxent": MaxEntConfig(input_noise=float("nan"))}, "maxent.input_noise is a std"),
    ({"maxent": MaxEntConfig(ensemble=0)}, "maxent.ensemble is a number of r_phi networks: at least 1, got 0"),
    ({"policy": TrainConfig(demo_share=1.0)}, r"^policy.demo_share must be in \[0, 1\), got 1.0$"),
    ({"generator": TrainConfig(demo_share=0.001)}, "^generator.demo_share 0.001 of a batch of 256 is 0 demonstration pairs"),
    ({"policy": TrainConfig(agent=AgentConfig(bc_weight=0.4))},
     r"^policy.agent.bc_weight 0.4 clones the batch's demonstration rows: set demo_share > 0$"),
    ({"policy": TrainConfig(demo_share=0.5, agent=AgentConfig(bc_weight=float("nan")))},
     "^policy.agent.bc_weight must be non-negative, got nan$"),
])
def test_bad_few_demo_settings_are_one_line(changes, message):
    with pytest.raises(UserError, match=message):
        check_pipeline_config(PipelineConfig(**changes))


def test_normalised_return_and_the_random_policy_in_the_manifest():
    assert normalised_return([17.6, 3017.6, 1517.6], 17.6, 3017.6).tolist() == pytest.approx([0, 1, 0.5])
    assert expert_ratio([1500.0], 3000.0).tolist() == [0.5]
    with pytest.raises(UserError, match="not above"):
        normalised_return([1.0], 5.0, 5.0)
    for env_id in FEW_DEMO_ENVS:
        assert random_return(env_id) < 100  # measured: Hopper 17.6, HalfCheetah -295.5, Walker2d 1.5, Ant -58.3
    assert measure_random_return("InvertedPendulum-v5")["mean"] == random_return("InvertedPendulum-v5")  # reproducible
    with pytest.raises(UserError, match="acganirl shipped --measure-random Nope-v0"):
        random_return("Nope-v0")


def test_a_steady_level_rejects_a_spread_of_returns():
    level = ExpertLevel("strong", 4000.0, band=None, steady=0.25)
    assert level.accepts([4100.0, 4300.0, 4500.0])
    assert not level.accepts([4100.0, 4300.0, 5500.0])  # spread 1400 > 0.25 * 4633
    assert not level.accepts([3800.0, 3900.0])
    assert level.describe() == "mean >= 4000 and max - min <= 0.25 * mean"


def test_the_few_demo_suite_expands_to_its_protocol():
    specs = expand(FEW_DEMO)
    whole = [s for s in specs if s.setting == "1 episode"]
    subsampled = [s for s in specs if s.setting == "4 episodes, 1 in 20"]
    shared = [s for s in specs if s.setting == FEW_DEMO_SHARE]
    normed = [s for s in specs if s.setting == FEW_DEMO_SHARE_LN]
    normed_subsampled = [s for s in specs if s.setting == FEW_DEMO_SUBSAMPLED_LN]
    assert len(normed) == 3 * 4 * 3 and len(normed_subsampled) == 3 * 2 * 3  # the recommended setting: every cell
    assert {s.env_id for s in subsampled} == {s.env_id for s in normed_subsampled} == {"Hopper-v5", "Walker2d-v5"}
    # The preset as it is: AC-GAN-IRL and BC from one episode, BC from four, everywhere; its other rows where measured.
    rows = lambda specs, algo: {(s.env_id, s.seed) for s in specs if s.algo == algo}  # noqa: E731
    everywhere = {(env_id, seed) for env_id in FEW_DEMO.envs for seed in FEW_DEMO.seeds}
    assert rows(whole, "ac-gan-irl") == rows(whole, "bc") == everywhere
    assert rows(whole, "irl") == {("Hopper-v5", 0), ("Hopper-v5", 1), ("Hopper-v5", 2), ("Walker2d-v5", 0)}
    assert rows(whole, "gan-irl") == {*(("Hopper-v5", seed) for seed in (0, 1, 2)), ("Walker2d-v5", 0), ("Walker2d-v5", 1)}
    assert rows(subsampled, "bc") == {(env_id, seed) for env_id in ("Hopper-v5", "Walker2d-v5") for seed in (0, 1, 2)}
    assert rows(subsampled, "ac-gan-irl") == {("Hopper-v5", 0), ("Walker2d-v5", 0)} and len(subsampled) == 8
    assert rows(shared, "ac-gan-irl") == {("Walker2d-v5", seed) for seed in (0, 1, 2)} and len(shared) == 3
    assert {s.algo for s in normed} == {s.algo for s in normed_subsampled} == {"ac-gan-irl", "irl", "gan-irl"}
    for s in specs:
        c = s.config
        assert c.total_steps == 300_000 and c.expert_level == "set" and c.demo_set == f"{s.env_id}-strong"
        assert (c.n_demos, c.demo_subsample) == ((4, 20) if s in subsampled + normed_subsampled else (1, 1))
        with_share = s in shared + normed + normed_subsampled
        assert (c.generator.demo_share, c.policy.demo_share) == ((0.5, 0.5) if with_share else (0.0, 0.0))
        assert c.generator.agent.critic_layer_norm == c.policy.agent.critic_layer_norm == (s in normed + normed_subsampled)
    assert len({s.key for s in specs}) == len(specs)
    assert SUITES["few-demo"].normalised


def test_the_share_and_layernorm_preset_is_the_suites_layernorm_setting():
    """A run of ``--preset few-demo-share-ln`` with one demonstration is the suite's run of that setting: the
    same resolved config, so the same key, and the benchmarks measured it."""
    from acganirl.bench.keys import config_key
    from acganirl.bench.runspec import apply_overrides
    from acganirl.presets import preset_config

    normed = [s for s in expand(FEW_DEMO) if s.setting == FEW_DEMO_SHARE_LN]
    for s in normed:
        config = preset_config("few-demo-share-ln", algo=s.algo, env_id=s.env_id, seed=s.seed)
        for overrides in (FEW_DEMO.common, FEW_DEMO.per_env[s.env_id], {"n_demos": 1}):
            config = apply_overrides(config, overrides, "test")
        assert config_key(config) == s.key  # the key leaves out only progress and checkpointing
    few = preset_config("few-demo", algo="ac-gan-irl", env_id="Hopper-v5")
    assert few.generator.demo_share == 0 and not few.policy.agent.critic_layer_norm  # the few-demo preset stays


def test_setting_envs_and_normalised_survive_a_suite_file():
    data = suite_to_dict(FEW_DEMO)
    again = suite_from_dict(json.loads(json.dumps(data)))
    assert again == FEW_DEMO
    assert Setting("s", envs=("A-v0",)).applies_to("bc", "A-v0") and not Setting("s", envs=("A-v0",)).applies_to("bc", "B-v0")
    with pytest.raises(UserError, match="normalised must be true or false"):
        suite_from_dict({**data, "normalised": "yes"})


@pytest.mark.parametrize("preset", ["few-demo", "few-demo-share-ln"])
def test_the_few_demo_presets_run_end_to_end_on_one_subsampled_episode(preset, tmp_path):
    from acganirl.pipeline import run_pipeline
    from acganirl.presets import preset_config

    config = preset_config(preset, algo="ac-gan-irl", env_id="InvertedPendulum-v5", demo_set="InvertedPendulum-v5",
                           n_demos=1, demo_subsample=20, expert_level="set",
                           maxent=MaxEntConfig(hidden=(64, 64), batch_size=64, average=0.1, warmup_steps=100))
    assert config.generator.agent.td3 and config.policy.agent.td3 and config.warm_start
    agent = dataclasses.replace(config.generator.agent, hidden=(64, 64), batch_size=64)  # the preset's schedule, small nets
    small = {"agent": agent, "learning_starts": 200, "eval_every": 400, "eval_episodes": 1, "progress": False}
    disc = dataclasses.replace(config.generator_reward.discriminator, hidden=(64, 64), batch_size=64)
    config = config.replace(total_steps=1_600, generator_steps=600, virtual_steps=100,
                            generator=config.generator.replace(**small), policy=config.policy.replace(**small),
                            generator_reward=dataclasses.replace(config.generator_reward, discriminator=disc))
    summary = run_pipeline(config, tmp_path / "run")
    assert summary["interactions"]["total"] == 1_600
    assert summary["expert_return"] == pytest.approx(1000.0)  # the set's level, not the subsampled episode's
    split = json.loads((tmp_path / "run" / "split.json").read_text())
    assert split["demo_subsample"] == 20 and len(split["subsample_offsets"]) == 1
    assert (tmp_path / "run" / "policy.msgpack").is_file()
    with open(tmp_path / "run" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    walls = [float(r["wall_time_s"]) for r in rows]
    assert walls == sorted(walls) and walls[0] > 0  # the run's wall clock, across both phases


def test_a_demo_share_in_both_phases_samples_the_runs_training_transitions(tmp_path):
    """generator.demo_share and policy.demo_share: both phases' batches begin with the run's training transitions
    (the subsampled ones, paid by D and by r_phi), and a resumed run samples them again."""
    from acganirl.pipeline import Pipeline

    agent = dataclasses.replace(TrainConfig().agent, hidden=(32, 32), batch_size=32, td3=True)
    small = TrainConfig(agent=agent, learning_starts=200, train_every=100, eval_every=400, eval_episodes=1,
                        progress=False, demo_share=0.25)
    config = PipelineConfig(algo="ac-gan-irl", env_id="InvertedPendulum-v5", n_demos=2, demo_subsample=20,
                            expert_level="set", total_steps=1_000, generator_steps=400, virtual_steps=100,
                            generator=small, policy=small, warm_start=True, warm_start_replay=True,
                            maxent=MaxEntConfig(hidden=(32, 32), batch_size=32, warmup_steps=50))
    pipeline = Pipeline(config, tmp_path / "run")
    pipeline.train()
    demos = pipeline.demos
    assert demos.n_transitions == sum(len(range(o, 1000, 20)) for o in json.loads(
        (tmp_path / "run" / "split.json").read_text())["subsample_offsets"])
    for learner in (pipeline.generator, pipeline.policy_learner):
        assert learner.demonstrations.size == demos.n_transitions
        batch = learner.sample_batch(4)
        first = batch["obs"].reshape(-1, 32, demos.obs.shape[1])[:, :8]
        rows = {tuple(np.round(r, 5)) for r in np.asarray(demos.obs)}
        assert all(tuple(np.round(r, 5)) in rows for r in first.reshape(-1, demos.obs.shape[1]))
    resumed = Pipeline.resume(tmp_path / "run", total_steps=1_200)
    resumed.train()
    assert resumed.policy_learner.demonstrations.size == demos.n_transitions
    assert resumed.counter.count == 1_200
