"""The pipeline's plumbing on tiny budgets: phases, interaction accounting, outputs, resume, reward export, errors."""

import csv
import dataclasses
import hashlib
import json
import subprocess
import sys
import time

import gymnasium as gym
import jax
import numpy as np
import pytest
from flax import serialization
from conftest import without_wall_times

from acganirl.adversarial.gan import GANConfig
from acganirl.bc import BCConfig
from acganirl.config import TrainConfig
from acganirl.errors import UserError
from acganirl.experts import EXPERT_RECIPES
from acganirl.irl.reward import MaxEntReward
from acganirl.pipeline import Pipeline, PipelineConfig, demo_split, resume_pipeline, run_pipeline
from acganirl.presets import preset_config
from acganirl.retrain_record import overrates
from acganirl.reward_export import LearnedRewardWrapper, expert_learner_config, load_reward, retrain, run_policy_config
from acganirl.rundir import RunDir
from acganirl.shipped_data import DEFAULT_DATA_DIR

TINY = TrainConfig(learning_starts=300, train_every=300, eval_every=600, eval_episodes=1, progress=False)


def tiny(algo: str, **changes) -> PipelineConfig:
    base = PipelineConfig(algo=algo, env_id="Pendulum-v1", total_steps=1_800, generator_steps=600, virtual_steps=300,
                          n_demos=4, generator=TINY, policy=TINY.replace(noise_scale=0.2),
                          gan=GANConfig(steps=200), bc=BCConfig(steps=200))
    return base.replace(**changes)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("algo", ["ac-gan-irl", "gan-irl", "irl"])
def test_every_interaction_is_counted_and_split_by_phase(algo, tmp_path):
    summary = run_pipeline(tiny(algo), tmp_path / "run")
    n = summary["interactions"]
    assert n["total"] == 1_800 == sum(v for k, v in n.items() if k != "total")
    if algo == "ac-gan-irl":
        assert (n["generator"], n["virtual"], n["irl"]) == (600, 300, 900)
        assert "generator" in summary and summary["generator"]["evaluations"] == 1
    elif algo == "gan-irl":
        assert (n["virtual"], n["irl"]) == (0, 1_800)  # the noise GAN takes no environment steps
    else:
        assert n == {"total": 1_800, "irl": 1_800}
    run = tmp_path / "run"
    for name in ("config.json", "summary.json", "metrics.csv", "learning_curve.png", "reward.msgpack",
                 "policy.msgpack", "profile.json", "irl/losses.csv", "irl/checkpoint.pkl"):
        assert (run / name).is_file(), name
    from acganirl.envs import EVAL_SEED_OFFSET, evaluate, make_env
    from acganirl.shipped_data import load_expert

    policy, meta = load_expert(run / "policy.msgpack", "Pendulum-v1")  # the final pi_k, as its last evaluation saw it
    assert evaluate(policy, make_env("Pendulum-v1"), 1, EVAL_SEED_OFFSET).mean == summary["policy"]["final_return"]
    rows = read_csv(run / "metrics.csv")
    irl_rows = [r for r in rows if r["phase"] == "irl"]
    start = n["total"] - n["irl"]
    assert [int(r["interactions"]) - int(r["phase_interactions"]) for r in irl_rows] == [start] * len(irl_rows)
    assert all(np.isfinite(float(r["reward_ess"])) for r in irl_rows)
    losses = read_csv(run / "irl" / "losses.csv")
    assert losses and {"critic_loss", "actor_loss", "reward_loss", "reward_ess"} <= set(losses[0])
    if algo == "ac-gan-irl":
        generator_losses = read_csv(run / "generator" / "losses.csv")
        assert {"disc_loss", "disc_accuracy_expert", "disc_accuracy_generated", "disc_entropy"} <= set(generator_losses[0])
    assert summary["policy"]["metric1"].startswith("not reached within") or summary["policy"]["reached_expert"]


def test_bc_takes_no_interactions(tmp_path):
    summary = run_pipeline(tiny("bc"), tmp_path / "run")
    assert summary["interactions"] == {"total": 0, "bc": 0}
    assert np.isfinite(summary["policy"]["final_return"])


def test_a_finished_run_resumes_to_the_same_summary(tmp_path):
    first = run_pipeline(tiny("ac-gan-irl"), tmp_path / "run")
    again = resume_pipeline(tmp_path / "run")
    for key in ("interactions", "policy", "generator"):
        assert again[key] == first[key]


def test_an_interrupted_irl_phase_resumes_with_its_counter(tmp_path):
    """Stop after the IRL phase's first checkpoint, as a crash would; resume continues the counter."""
    config = tiny("ac-gan-irl", total_steps=2_400, policy=TINY.replace(noise_scale=0.2, checkpoint_every=300))
    reference = run_pipeline(config, tmp_path / "reference")
    pipeline = Pipeline(config, tmp_path / "run")
    pipeline.run_generator()
    virtual = pipeline.collect_virtual()

    class Crash(Exception):
        pass

    def crash_after_checkpoint(learner, row):
        if learner.run_dir.has_checkpoint():
            raise Crash

    import acganirl.pipeline as pipeline_module

    original = pipeline_module.Learner.evaluate_and_log

    def evaluate_then_maybe_crash(self, *a, **k):
        row = original(self, *a, **k)
        if self.run_dir.path.name == "irl":
            crash_after_checkpoint(self, row)
        return row

    pipeline_module.Learner.evaluate_and_log = evaluate_then_maybe_crash
    try:
        with pytest.raises(Crash):
            pipeline.run_irl(virtual)
    finally:
        pipeline_module.Learner.evaluate_and_log = original
    resumed = resume_pipeline(tmp_path / "run")
    assert resumed["interactions"] == reference["interactions"]
    assert resumed["policy"]["final_return"] == pytest.approx(reference["policy"]["final_return"])


def test_an_extended_run_trains_as_one_given_the_larger_budget(tmp_path):
    """Raise a finished run's budget with `train --resume DIR --steps N`: its IRL phase continues from
    its checkpoint and ends where a run given N from the start ends (the old budget ends on an
    episode boundary of Pendulum-v1's 200 steps, so no episode is cut)."""
    from acganirl.cli import main as cli_main

    from acganirl.bench.keys import config_key, key_of_run_dir

    config = tiny("ac-gan-irl", total_steps=2_100)  # IRL phase: 1,200 of 2,100
    run_pipeline(config, tmp_path / "run")
    reference = run_pipeline(config.replace(total_steps=2_700), tmp_path / "reference")
    assert cli_main(["train", "--resume", str(tmp_path / "run"), "--steps", "27OO"]) == 2  # a one-line error
    # A process killed right after raising both recorded budgets, before the IRL phase's next
    # checkpoint: its checkpoint still holds the old buffer and says finished. Resuming must go on.
    Pipeline.resume(tmp_path / "run", total_steps=2_700)
    learner_config = tmp_path / "run" / "irl" / "config.json"
    learner_config.write_text(json.dumps({**json.loads(learner_config.read_text()), "total_steps": 1_800}))
    assert not (tmp_path / "run" / "summary.json").exists()  # no summary of the old budget under the new one
    assert cli_main(["train", "--resume", str(tmp_path / "run")]) == 0
    extended = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert extended["interactions"] == reference["interactions"] == {"total": 2_700, "generator": 600, "virtual": 300,
                                                                     "irl": 1_800}
    assert extended["budget"] == 2_700 and extended["budget_extended_from"] == [2_100]
    assert json.loads((tmp_path / "run" / "irl" / "config.json").read_text())["total_steps"] == 1_800
    rows, reference_rows = (read_csv(tmp_path / name / "irl" / "metrics.csv") for name in ("run", "reference"))
    assert [r["interactions"] for r in rows] == [r["interactions"] for r in reference_rows] == ["1500", "2100", "2700"]
    for row, ref in zip(rows, reference_rows):
        for key in ("eval_return_mean", "critic_loss", "actor_loss", "reward_loss"):
            assert float(row[key]) == pytest.approx(float(ref[key]), rel=1e-4, abs=1e-6), key
    assert key_of_run_dir(tmp_path / "run") != config_key(config.replace(total_steps=2_700))  # bench won't reuse it
    assert key_of_run_dir(tmp_path / "reference") == config_key(config.replace(total_steps=2_700))
    with pytest.raises(UserError, match="cannot shrink"):
        Pipeline.resume(tmp_path / "run", total_steps=2_000)
    run_pipeline(tiny("bc"), tmp_path / "bc")
    with pytest.raises(UserError, match="no budget to extend"):
        Pipeline.resume(tmp_path / "bc", total_steps=5_000)


def test_learned_reward_exports_and_wraps_an_env(tmp_path):
    run_pipeline(tiny("irl"), tmp_path / "run")
    reward = load_reward(tmp_path / "run" / "reward.msgpack", env_id="Pendulum-v1")
    env = LearnedRewardWrapper(gym.make("Pendulum-v1"), reward)
    obs, _ = env.reset(seed=0)
    action = env.action_space.sample()
    _, r, _, _, info = env.step(action)
    assert np.isfinite(r) and "true_reward" in info
    assert r == pytest.approx(float(reward(obs, action)), rel=1e-5)
    batch = reward(np.stack([obs, obs]), np.stack([action, action]))
    assert batch.shape == (2,) and batch[0] == pytest.approx(r, rel=1e-5)
    assert r >= 0  # the default softplus output


def test_retrain_takes_the_runs_pi_k_settings_and_a_fresh_policy(tmp_path):
    policy = TINY.replace(noise_scale=0.2, agent=dataclasses.replace(TINY.agent, td3=True), policy_average=0.01,
                          train_every=100)
    run_pipeline(tiny("irl", policy=policy), tmp_path / "run")
    learner, result = retrain(tmp_path / "run", steps=400, seed=3, progress=False)
    cfg = learner.config
    assert cfg.agent.td3 and cfg.policy_average == 0.01 and cfg.train_every == 100 and cfg.noise_scale == 0.2
    assert (cfg.seed, cfg.total_steps, result.interactions) == (3, 400, 400)
    assert learner.reward_params is not None and (tmp_path / "run" / "retrain-s3" / "metrics.csv").is_file()
    assert learner.evaluations  # the comparison below has rows to compare
    check = json.loads((tmp_path / "run" / "retrain-s3" / "reward_check.json").read_text())
    demos, _, _ = demo_split(tiny("irl", policy=policy))
    acted = 400 - TINY.learning_starts  # the random-action steps before learning_starts are not the policy's
    assert check["retrain_latest"]["transitions"] == acted and check["demonstrations"]["transitions"] == len(demos.obs)
    reward = load_reward(tmp_path / "run" / "reward.msgpack")
    latest = learner.buffer.latest(acted)
    assert check["retrain_latest"]["r_phi"] == pytest.approx(float(reward(latest["obs"], latest["actions"]).mean()), rel=1e-5)
    assert check["retrain_latest"]["true_reward"] == pytest.approx(float(latest["rewards"].mean()), rel=1e-6)
    assert check["demonstrations"]["r_phi"] == pytest.approx(float(reward(demos.obs, demos.actions).mean()), rel=1e-5)
    recorded = json.loads((tmp_path / "run" / "retrain-s3" / "reward_from.json").read_text())
    assert recorded["sha256"] == hashlib.sha256((tmp_path / "run" / "reward.msgpack").read_bytes()).hexdigest()
    (tmp_path / "run" / "retrain-s3" / "reward_from.json").unlink()  # as a retrain made before the record
    longer, result = retrain(tmp_path / "run", steps=600, seed=3, progress=False)  # resumes and extends
    assert json.loads((tmp_path / "run" / "retrain-s3" / "reward_from.json").read_text()) == recorded  # recorded now
    assert (longer.config.total_steps, result.interactions) == (600, 600)
    assert [row["interactions"] for row in longer.evaluations[:len(learner.evaluations)]] == \
        [row["interactions"] for row in learner.evaluations]
    with pytest.raises(UserError, match="seed 3, not"):
        retrain(tmp_path / "run", steps=600, seed=4, progress=False, out=tmp_path / "run" / "retrain-s3")
    generator, _ = retrain(tmp_path / "run", steps=200, seed=3, progress=False, learner="generator")
    assert generator.config.train_every == TINY.train_every and generator.config.noise_scale == TINY.noise_scale
    assert generator.run_dir.path.name == "retrain-generator-s3"
    expert, _ = retrain(tmp_path / "run", steps=200, seed=3, progress=False, learner="expert")  # the expert recipe
    recipe, cfg = EXPERT_RECIPES[expert.config.env_id], expert.config
    assert (cfg.train_every, cfg.learning_starts, cfg.agent.td3, cfg.agent.actor_lr) == (
        recipe.train_every, recipe.learning_starts, recipe.td3, recipe.lr)
    assert cfg.policy_average is None and not cfg.normalize_obs and cfg.noise_scale != policy.noise_scale
    assert (cfg.eval_every, cfg.eval_episodes) == (policy.eval_every, policy.eval_episodes)  # evaluated as pi_k is
    assert expert.run_dir.path.name == "retrain-expert-s3"
    mixed, _ = retrain(tmp_path / "run", steps=400, seed=3, progress=False, learner="expert", demo_share=0.5)
    assert mixed.run_dir.path.name == "retrain-expert-demos0.5-s3" and mixed.config.demo_share == 0.5
    assert mixed.demonstrations.size == len(demos.obs) and np.array_equal(mixed.demonstrations.obs, demos.obs)
    resumed, _ = retrain(tmp_path / "run", steps=600, seed=3, progress=False, learner="expert", demo_share=0.5)
    assert resumed.demonstrations.size == len(demos.obs) and resumed.config.total_steps == 600
    with pytest.raises(UserError, match="is a retrain with demo_share 0.5, not 0.25: move it away or retrain into another folder"):
        retrain(tmp_path / "run", steps=600, seed=3, progress=False, learner="expert", demo_share=0.25,
                out=resumed.run_dir.path)
    with pytest.raises(UserError, match="^no expert recipe for Swimmer-v5: retrain with --learner policy or generator$"):
        expert_learner_config(tmp_path / "run", "Swimmer-v5")
    bare = tmp_path / "reward.msgpack"  # a reward file alone has no run settings: DDPG's defaults
    bare.write_bytes((tmp_path / "run" / "reward.msgpack").read_bytes())
    assert run_policy_config(bare) is None
    payload = serialization.msgpack_restore((tmp_path / "run" / "reward.msgpack").read_bytes())
    payload["params"] = jax.tree.map(lambda x: x + 1.0, payload["params"])  # the run's reward replaced in place
    (tmp_path / "run" / "reward.msgpack").write_bytes(serialization.msgpack_serialize(payload))
    with pytest.raises(UserError, match="retrain-s3 was trained on another reward file than .* holds now"):
        retrain(tmp_path / "run", steps=800, seed=3, progress=False)


def test_presets_differ_where_documented():
    paper, tuned = preset_config("paper"), preset_config("tuned")
    assert paper.policy.agent.gamma == paper.generator.agent.gamma == 0.9
    assert tuned.policy.agent.gamma == 0.99 and paper.n_demos == tuned.n_demos == 32
    assert paper.policy.train_every == 200 and tuned.policy.train_every == 1_000


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "acganirl", *args], capture_output=True, text=True, timeout=300)


def assert_one_line_error(proc, message):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = [line for line in proc.stderr.strip().splitlines() if "Location" not in line]
    assert len(lines) == 1 and lines[0].startswith("acganirl: error: ") and message in lines[0], proc.stderr


def test_train_help_names_every_preset():
    from acganirl.presets import PRESETS

    proc = run_cli("train", "--help")
    assert proc.returncode == 0, proc.stderr
    assert "--preset {" + ",".join(PRESETS) + "}" in proc.stdout


def test_train_rejects_bad_input_in_one_line(tmp_path):
    assert_one_line_error(run_cli("train", "--algo", "gail"), "unknown algorithm 'gail'")
    assert_one_line_error(run_cli("train", "--preset", "fast"), "unknown preset 'fast'")
    assert_one_line_error(run_cli("train", "--env", "Hopper-v5", "--demos", "src/acganirl/data/demos/Pendulum-v1.npz",
                                  "--run-dir", str(tmp_path / "r")), "are for Pendulum-v1, not Hopper-v5")
    assert not (tmp_path / "r").exists()
    assert_one_line_error(run_cli("train", "--env", "NoSuchEnv-v0", "--run-dir", str(tmp_path / "r")),
                          "unknown environment")
    assert_one_line_error(run_cli("train", "--steps", "1000", "--generator-steps", "5000",
                                  "--run-dir", str(tmp_path / "r")), "leaves nothing")
    assert_one_line_error(run_cli("reward", str(tmp_path)), "no learned reward")
    assert_one_line_error(run_cli("train", "--resume", str(tmp_path / "nowhere")), "is not a run directory")


def test_corrupt_reward_file_is_one_line_error(tmp_path):
    bad = tmp_path / "reward.msgpack"
    bad.write_bytes(b"\x00garbage")
    assert_one_line_error(run_cli("retrain", str(bad)), "is corrupt")


def test_tuned_preset_changes_halfcheetah_only_where_documented():
    cheetah, hopper = preset_config("tuned", env_id="HalfCheetah-v5"), preset_config("tuned", env_id="Hopper-v5")
    assert cheetah.generator.agent.td3 and cheetah.policy.agent.td3 and cheetah.generator_reward.reward_form == "airl"
    assert cheetah.warm_start and cheetah.generator_steps == 35_000
    assert (cheetah.maxent.objective, cheetah.maxent.output, cheetah.maxent.grad_penalty) == ("logistic", "linear", 10.0)
    assert not hopper.generator.agent.td3 and hopper.generator_reward.reward_form == "gail"
    assert preset_config("paper", env_id="HalfCheetah-v5").generator_reward.reward_form == "gail"


def test_warm_start_copies_the_generators_actor_critic_and_pretrains_r_phi(tmp_path, monkeypatch):
    from acganirl.rl.learner import Learner

    seen = {}
    original_run = Learner.run

    def run(self):
        if self.run_dir is not None and self.run_dir.path.name == "irl" and "irl" not in seen:
            seen["irl"] = jax.device_get((self.state, self.reward_params))  # the update donates its input
        return original_run(self)

    monkeypatch.setattr(Learner, "run", run)
    config = tiny("ac-gan-irl", warm_start=True)
    config = config.replace(maxent=dataclasses.replace(config.maxent, warmup_steps=30, steps_per_update=10))
    pipeline = Pipeline(config, tmp_path / "run")
    pipeline.run()
    state, reward_params = seen["irl"]
    generator = pipeline.generator.state
    for name in ("actor_params", "actor_target", "critic_params", "critic_target"):
        for a, b in zip(jax.tree.leaves(getattr(state, name)), jax.tree.leaves(getattr(generator, name))):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    pairs = {"obs": pipeline.demos.obs, "actions": pipeline.demos.actions}
    fresh = MaxEntReward(config.maxent, pairs, pipeline.scaler, config.seed).params  # r_phi before its warm-up
    assert any(not np.allclose(a, b) for a, b in zip(jax.tree.leaves(reward_params), jax.tree.leaves(fresh)))


def test_critic_warmup_refits_the_copied_critic_before_pi_k_acts(tmp_path, monkeypatch):
    from acganirl.rl.learner import Learner

    seen = {}
    original_run = Learner.run

    def run(self):
        if self.run_dir is not None and self.run_dir.path.name == "irl" and "irl" not in seen:
            seen["irl"] = (jax.device_get(self.state), self.counter.count, self.wall_time_before)
        return original_run(self)

    original_warm_up = Learner.warm_up_critic

    def warm_up(self, *args, **kwargs):
        before, start = self.profile.seconds["policy_update"], time.perf_counter()
        out = original_warm_up(self, *args, **kwargs)
        seen["warm-up"] = (time.perf_counter() - start, self.profile.seconds["policy_update"] - before)
        return out

    monkeypatch.setattr(Learner, "run", run)
    monkeypatch.setattr(Learner, "warm_up_critic", warm_up)
    config = tiny("ac-gan-irl", warm_start=True, critic_warmup_steps=1_500)
    config = config.replace(maxent=dataclasses.replace(config.maxent, warmup_steps=30, steps_per_update=10))
    pipeline = Pipeline(config, tmp_path / "run")
    summary = pipeline.run()
    state, count, clock = seen["irl"]
    assert clock > 0  # the warm start's seconds are on the IRL phase's clock
    generator = pipeline.generator.state
    for a, b in zip(jax.tree.leaves(state.actor_params), jax.tree.leaves(generator.actor_params)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))  # the actor is still the generator's
    assert any(not np.allclose(a, b) for a, b in zip(jax.tree.leaves(state.critic_params),
                                                      jax.tree.leaves(generator.critic_params)))
    assert int(state.critic_opt[0].count) == 1_500 and int(state.actor_opt[0].count) == 0
    assert count == 600 + 300 and summary["interactions"]["total"] == 1_800  # the warm-up takes no env step
    elapsed, profiled = seen["warm-up"]
    assert profiled >= 0.8 * elapsed  # the profile holds the warm-up's compute, not only its dispatch
    with pytest.raises(UserError, match="set warm_start too"):
        run_pipeline(tiny("ac-gan-irl", critic_warmup_steps=10), tmp_path / "refused")


def test_warm_start_needs_matching_actor_critics(tmp_path):
    config = tiny("ac-gan-irl", warm_start=True)
    config = config.replace(policy=config.policy.replace(agent=dataclasses.replace(config.policy.agent, td3=True)))
    with pytest.raises(UserError, match="same actor-critic settings"):
        run_pipeline(config, tmp_path / "run")
    assert not (tmp_path / "run").exists()  # refused before the generator spent anything


def test_warm_start_replay_continues_the_generators_data_and_resumes_bit_for_bit(tmp_path, monkeypatch):
    from acganirl.rl.learner import Learner

    policy = TINY.replace(noise_scale=0.2, checkpoint_every=300)
    config = tiny("ac-gan-irl", total_steps=2_400, warm_start=True, warm_start_replay=True, policy=policy)
    config = config.replace(maxent=dataclasses.replace(config.maxent, warmup_steps=30, steps_per_update=10))
    seen = {}
    original_run, original_evaluate = Learner.run, Learner.evaluate_and_log

    def run(self):
        if self.run_dir is not None and self.run_dir.path.name == "irl" and "irl" not in seen:
            seen["irl"] = (self.buffer.size, self.buffer.capacity, self.config.learning_starts,
                           self.buffer.obs[:self.buffer.size].copy())
        return original_run(self)

    monkeypatch.setattr(Learner, "run", run)
    pipeline = Pipeline(config, tmp_path / "reference")
    reference = pipeline.run()
    size, capacity, learning_starts, obs = seen["irl"]
    assert (size, capacity, learning_starts) == (600, 600 + 1_500, 0)  # 600 generator steps, 1,500 left for pi_k
    np.testing.assert_array_equal(obs, pipeline.generator.buffer.obs[:600])
    assert reference["interactions"]["total"] == 2_400  # the copied transitions are not counted twice
    with pytest.raises(UserError, match="set warm_start too"):
        run_pipeline(tiny("ac-gan-irl", warm_start_replay=True), tmp_path / "refused")

    class Crash(Exception):
        pass

    def evaluate_then_crash(self):
        row = original_evaluate(self)
        if self.run_dir.path.name == "irl" and self.run_dir.has_checkpoint():
            raise Crash
        return row

    monkeypatch.setattr(Learner, "evaluate_and_log", evaluate_then_crash)
    with pytest.raises(Crash):
        run_pipeline(config, tmp_path / "run")
    monkeypatch.setattr(Learner, "evaluate_and_log", original_evaluate)
    resumed = resume_pipeline(tmp_path / "run")
    assert resumed["policy"]["final_return"] == pytest.approx(reference["policy"]["final_return"])
    full, part = (without_wall_times(tmp_path / name / "irl" / "metrics.csv") for name in ("reference", "run"))
    assert full == part


def test_overrated_means_more_r_phi_for_less_true_reward_than_the_demonstrations():
    demos = {"r_phi": 5.39, "true_reward": 3.98}
    assert overrates(demos, {"r_phi": 6.65, "true_reward": 0.99})  # Walker2d-v5's crouch
    assert not overrates(demos, {"r_phi": 4.08, "true_reward": 3.66})  # paid less than the demonstrations
    assert not overrates(demos, {"r_phi": 6.65, "true_reward": 4.50})  # paid more, and worth more
    assert not overrates(demos, {"r_phi": 5.50, "true_reward": 3.91})  # a walk 2% below the demonstration's
    assert overrates(demos, {"r_phi": 5.50, "true_reward": 3.50})  # 12% below
    assert overrates({"r_phi": 1.0, "true_reward": -2.0}, {"r_phi": 1.5, "true_reward": -2.3})  # negative rewards too


def test_a_retrain_whose_demonstrations_moved_keeps_its_result_and_skips_the_check(tmp_path):
    demos = tmp_path / "demos.npz"
    demos.write_bytes((DEFAULT_DATA_DIR / "demos" / "Pendulum-v1.npz").read_bytes())
    run_pipeline(tiny("irl", demos=str(demos), n_demos=4), tmp_path / "run")
    demos.unlink()
    learner, result = retrain(tmp_path / "run", steps=400, seed=3, progress=False)
    assert result.interactions == 400 and (tmp_path / "run" / "retrain-s3" / "result.json").is_file()
    check = json.loads((tmp_path / "run" / "retrain-s3" / "reward_check.json").read_text())
    assert set(check) == {"skipped"} and "demos.npz" in check["skipped"]


def test_an_ensemble_reward_runs_end_to_end_is_exported_and_retrains(tmp_path):
    config = tiny("ac-gan-irl", maxent=dataclasses.replace(tiny("irl").maxent, ensemble=2, hidden=(32, 32)))
    summary = run_pipeline(config, tmp_path / "run")
    assert summary["interactions"]["total"] == config.total_steps
    reward = load_reward(tmp_path / "run" / "reward.msgpack")
    assert reward.heads == 2 and all(leaf.shape[0] == 2 for leaf in jax.tree.leaves(reward.params))
    obs, action = np.zeros((4, 3), np.float32), np.zeros((4, 1), np.float32)
    assert reward(obs, action).shape == (4,) and np.all(np.isfinite(reward(obs, action)))
    before = reward(obs + 0.3, action + 0.2)
    resumed = resume_pipeline(tmp_path / "run")  # the finished run reads its checkpointed ensemble back
    assert resumed["interactions"] == summary["interactions"]
    np.testing.assert_array_equal(load_reward(tmp_path / "run" / "reward.msgpack")(obs + 0.3, action + 0.2), before)
    _, result = retrain(tmp_path / "run", steps=400, seed=3, progress=False)
    assert result.interactions == 400


@pytest.mark.parametrize("algo", ["ac-gan-irl", "gan-irl"])
def test_with_pair_obs_dims_d_and_r_phi_read_only_those_dimensions(algo, tmp_path):
    pipeline = Pipeline(tiny(algo, pair_obs_dims=2), tmp_path / "run")
    pipeline.train()
    assert pipeline.counter.count == 1_800
    if algo == "ac-gan-irl":  # D's first layer takes 2 observation dimensions and the action
        kernel = jax.tree.leaves(pipeline.generator.reward_learner.params)
        assert min(leaf.shape[0] for leaf in kernel if leaf.ndim == 2) == 3
    with np.load(tmp_path / "run" / "virtual_demos.npz") as virtual:  # D_vir keeps the env's width
        assert virtual["obs"].shape[1] == 3
    reward = load_reward(tmp_path / "run" / "reward.msgpack")
    assert reward.scaler.obs_dims == 2
    obs, action = np.zeros((4, 3), np.float32), np.full((4, 1), 0.5, np.float32)
    moved = obs.copy()
    moved[:, 2] = 5.0  # the angular velocity: not read
    np.testing.assert_array_equal(reward(moved, action), reward(obs, action))
    moved[:, 0] = -0.7
    assert not np.array_equal(reward(moved, action), reward(obs, action))
    with pytest.raises(UserError, match="pair_obs_dims=4: the observations have 3 dimensions"):
        Pipeline(tiny(algo, pair_obs_dims=4), tmp_path / "bad")
    assert not (tmp_path / "bad").exists()


def test_a_probe_takes_its_share_of_the_irl_phase_and_of_r_phis_samples_and_resumes_bit_for_bit(tmp_path, monkeypatch):
    from acganirl.rl.learner import Learner

    config = tiny("ac-gan-irl", total_steps=2_400, probe_share=0.3, policy=TINY.replace(noise_scale=0.2, checkpoint_every=300))
    drawn = []
    original_recent = MaxEntReward._recent

    def recent(self, buffer, shape):
        drawn.append((id(buffer), shape))
        return original_recent(self, buffer, shape)

    monkeypatch.setattr(MaxEntReward, "_recent", recent)
    pipeline = Pipeline(config, tmp_path / "reference")
    reference = pipeline.run()
    probe = pipeline.policy_learner.reward_learner.probe
    assert reference["interactions"]["total"] == 2_400 and reference["interactions"]["irl"] == 1_500
    assert (pipeline.policy_learner.t, probe.t) == (1_050, 450)  # the phase's 1,500 split 70/30
    assert probe.config.seed != pipeline.policy_learner.config.seed
    own, probes = id(pipeline.policy_learner.buffer), id(probe.buffer)
    assert {(b, s[1]) for b, s in drawn} == {(own, 179), (probes, 77)}  # 30% of each batch of 256 from the probe
    assert sum(b == probes for b, _ in drawn) == 3  # one draw per update call of pi_k
    assert len(read_csv(tmp_path / "reference" / "irl_probe" / "episodes.csv")) > 0
    actor = lambda learner: jax.tree.leaves(learner.state.actor_params)[0]  # noqa: E731
    assert not np.allclose(actor(probe), actor(pipeline.policy_learner))
    with pytest.raises(UserError, match="probe_share is a share of the IRL phase"):
        Pipeline(tiny("ac-gan-irl", probe_share=1.0), tmp_path / "bad")
    with pytest.raises(UserError, match="probe_share needs an IRL phase"):
        Pipeline(tiny("bc", probe_share=0.2), tmp_path / "bad")
    with pytest.raises(UserError, match="probe_share with maxent.objective discriminator"):
        Pipeline(tiny("irl", probe_share=0.2, maxent=dataclasses.replace(config.maxent, objective="discriminator")),
                 tmp_path / "bad")
    with pytest.raises(UserError, match="fewer than its first update at 300"):
        run_pipeline(tiny("irl", total_steps=700, probe_share=0.9), tmp_path / "bad")

    class Crash(Exception):
        pass

    original_evaluate = Learner.evaluate_and_log

    def evaluate_then_crash(self):
        row = original_evaluate(self)
        if self.run_dir.path.name == "irl" and self.run_dir.has_checkpoint():
            raise Crash
        return row

    monkeypatch.setattr(Learner, "evaluate_and_log", evaluate_then_crash)
    with pytest.raises(Crash):
        run_pipeline(config, tmp_path / "run")
    monkeypatch.setattr(Learner, "evaluate_and_log", original_evaluate)
    saved = RunDir.open_existing(tmp_path / "run" / "irl").load_checkpoint()["reward_learner"]["probe"]
    assert saved["episode_length"] > 0  # saved with pi_k, in the middle of the probe's episode
    resumed = resume_pipeline(tmp_path / "run")
    assert resumed["interactions"] == reference["interactions"]
    assert without_wall_times(tmp_path / "run" / "irl" / "metrics.csv") == without_wall_times(
        tmp_path / "reference" / "irl" / "metrics.csv")
    assert read_csv(tmp_path / "run" / "irl_probe" / "episodes.csv") == read_csv(
        tmp_path / "reference" / "irl_probe" / "episodes.csv")
    extended = Pipeline.resume(tmp_path / "run", total_steps=3_000)  # a raised budget is split by the same share
    assert extended.train().total_interactions == 3_000
    probe = extended.policy_learner.reward_learner.probe
    assert (extended.policy_learner.t, probe.t) == (1_470, 630) and probe.buffer.capacity >= 630
