"""acganirl bench's retrain stage: each finished IRL run's reward retrained from scratch, reused, extended, reported."""

import csv
import dataclasses
import hashlib
import json
import math

import pytest

from acganirl.bench.retrain_stage import retrain_status
from acganirl.bench.run_suite import run_suite
from acganirl.bench.suites import Retrain, load_suite_file, suite_from_dict, suite_to_dict
from acganirl.errors import UserError
from acganirl.normalise import random_return

SMALL = {"hidden": [32, 32], "batch_size": 32}
SUITE = {  # a tiny IRL run and a BC run on InvertedPendulum-v5 (R_random recorded), the IRL run's reward retrained
    "name": "retrain-stage", "preset": "paper", "algos": ["irl", "bc"], "envs": ["InvertedPendulum-v5"], "seeds": [0],
    "per_env": {"InvertedPendulum-v5": {"total_steps": 1_200}},
    "common": {"n_demos": 4, "policy.learning_starts": 200, "policy.eval_every": 200, "policy.eval_episodes": 1,
               "policy.checkpoint_every": 400, "policy.agent": SMALL, "maxent.hidden": [32, 32],
               "maxent.batch_size": 32, "bc.hidden": [32, 32], "bc.steps": 100},
    "retrain": {"steps": 600, "seed": 1},
}


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def attempts(folder):
    return json.loads((folder / "bench.json").read_text())["attempts"]


@pytest.mark.bench
def test_a_suites_retrain_stage_retrains_each_reward_once_extends_it_and_reports_it(tmp_path, capsys):
    store, out = tmp_path / "store", tmp_path / "out"
    report = run_suite(suite_from_dict(SUITE), out, store=store)
    (irl_run,) = store.glob("irl-*")
    folder = irl_run / "retrain-s1"
    assert not list(store.glob("bc-*/retrain-s1"))  # BC learns no reward: no retrain
    result = json.loads((folder / "result.json").read_text())
    assert result["budget"] == 600 and result["interactions"] == 600
    assert [a["ok"] for a in attempts(folder)] == [True] and attempts(folder)[0]["resumed_from"] is None
    check = json.loads((folder / "reward_check.json").read_text())
    evaluations = read_csv(folder / "metrics.csv")
    assert [int(r["interactions"]) for r in evaluations] == [200, 400, 600]

    (row,) = read_csv(out / "retrains.csv")
    final_return = sum(float(r["eval_return_mean"]) for r in evaluations) / 3  # fewer than 5 evaluations: all
    assert row["status"] == "finished" and row["algo"] == "irl" and row["retrain_seed"] == "1"
    assert math.isclose(float(row["final_return"]), final_return)
    assert math.isclose(float(row["r_phi_retrain"]), check["retrain_latest"]["r_phi"])
    for name in ("final", "best", "run_final"):  # normalised by the recorded R_random and the run's expert
        assert math.isfinite(float(row[name]))
    random, expert = random_return("InvertedPendulum-v5"), json.loads((irl_run / "summary.json").read_text())["expert_return"]
    best_return = max(float(r["eval_return_mean"]) for r in evaluations)
    assert math.isclose(float(row["best_return"]), best_return)
    assert math.isclose(float(row["best"]), (best_return - random) / (expert - random))
    text = report.read_text()
    section = text.split("## The learned reward, retrained from scratch")[1].split("\n## ")[0]
    (line,) = [x for x in section.splitlines() if x.startswith("| InvertedPendulum-v5")]
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[:5] == ["InvertedPendulum-v5", "default", "irl", "0", "finished, 600"]
    assert row["learner"] == "policy" and float(row["demo_share"]) == 0.0
    assert cells[7] == f"{float(row['final']):.2f}" and cells[10].startswith(f"{float(row['r_phi_retrain']):.2f} / ")
    assert "retrain-s1" in section and "and 1 retrain (local runner)" in text

    capsys.readouterr()
    run_suite(suite_from_dict(SUITE), out, store=store)  # a second invocation: nothing is run again
    assert ("retrain stage retrain-s1: 1 retrain of finished runs (1 finished); 0 selected runs not finished yet"
            in capsys.readouterr().out)
    assert len(attempts(folder)) == 1

    longer = {**SUITE, "retrain": {"steps": 800, "seed": 1}}  # a larger budget extends the same retrain
    assert retrain_status(folder, 800) == "resumable"
    run_suite(suite_from_dict(longer), out, store=store)
    assert [a["resumed_from"] for a in attempts(folder)] == [None, 600]
    assert read_csv(folder / "metrics.csv")[:3] == evaluations
    assert json.loads((folder / "result.json").read_text())["interactions"] == 800
    assert retrain_status(folder, 800) == "finished"


@pytest.mark.bench
def test_a_retrain_that_fails_is_recorded_in_its_folder_and_reported(tmp_path):
    store, out = tmp_path / "store", tmp_path / "out"
    suite = suite_from_dict({**SUITE, "algos": ["irl"], "retrain": {"steps": 400}})
    run_suite(suite, out, store=store, retries=0)
    (irl_run,) = store.glob("irl-*")
    (irl_run / "reward.msgpack").rename(irl_run / "reward.moved")  # the reward it retrains on is gone
    run_suite(suite_from_dict({**SUITE, "algos": ["irl"], "retrain": {"steps": 400, "seed": 2}}), out, store=store,
              retries=0)
    folder = irl_run / "retrain-s2"
    error = json.loads((folder / "error.json").read_text())["error"]
    assert "no learned reward at" in error and retrain_status(folder, 400) == "failed"
    (row,) = read_csv(out / "retrains.csv")
    assert row["status"] == "failed" and row["error"] == error
    assert f"failed: {error}" in (out / "report.md").read_text()


@pytest.mark.parametrize("retrain, message", [
    (5, "retrain must be a table with steps and an optional seed, learner, demo_share, algos, envs and settings"),
    ({"steps": 100, "learner": "sac"}, "retrain.learner must be one of policy, generator, expert, got 'sac'"),
    ({"steps": 100, "settings": ["4 episodes"]}, "retrain.settings: '4 episodes' is not one of the suite's settings"),
    ({"steps": 100, "envs": ["Hopper-v4"]}, "retrain.envs: 'Hopper-v4' is not one of the suite's envs"),
    ({"steps": 100, "algos": ["gan-irl"]}, "retrain.algos: 'gan-irl' is not one of the suite's algos (irl, bc)"),
    ({"steps": 100, "algos": ["bc"]}, "retrain.algos: bc learns no reward to retrain; choose from irl"),
    ({"steps": 100, "envs": "Hopper-v5"}, "retrain.envs must be a non-empty list of strings"),
    ({"seed": 1}, "retrain.steps must be a positive integer, got None"),
    ({"steps": 0}, "retrain.steps must be a positive integer, got 0"),
    ({"steps": 100, "seed": -1}, "retrain.seed must be a non-negative integer, got -1"),
    ({"steps": 100, "lr": 1e-3}, "retrain has unknown field(s) lr"),
    ({"steps": 100, "demo_share": 1.0}, "retrain.demo_share must be a number in [0, 1), got 1.0"),
    ({"steps": 100, "demo_share": "half"}, "retrain.demo_share must be a number in [0, 1), got 'half'"),
])
def test_a_malformed_retrain_stage_is_one_line(retrain, message):
    with pytest.raises(UserError, match="^[^\n]*$") as info:
        suite_from_dict({**SUITE, "retrain": retrain})
    assert message in str(info.value)


def test_a_retrain_stage_that_selects_no_run_is_refused():
    """Each filter names something of the suite, but no setting makes an IRL run that the stage takes."""
    settings = [{"name": "default"}, {"name": "bc only", "algos": ["bc"], "overrides": {"bc.steps": 50}}]
    with pytest.raises(UserError, match="^[^\n]*retrain stage retrain-s1 selects no run") as info:
        suite_from_dict({**SUITE, "settings": settings, "retrain": {"steps": 100, "settings": ["bc only"]}})
    assert "none of the suite's settings makes a run of its algos on its envs" in str(info.value)
    (stage,) = suite_from_dict({**SUITE, "settings": settings, "retrain": {"steps": 100, "settings": ["default"]}}).retrains
    assert stage.folder == "retrain-s1"


def test_the_retrain_stage_reads_from_toml_and_round_trips_through_suite_json(tmp_path):
    path = tmp_path / "suite.toml"
    path.write_text('name = "x"\nalgos = ["irl", "ac-gan-irl"]\nenvs = ["Hopper-v5"]\nseeds = [0]\n[retrain]\nsteps = 300000\n')
    suite = load_suite_file(path)
    assert suite.retrains == (Retrain(steps=300_000, seed=1),)
    assert suite_from_dict(json.loads(json.dumps(suite_to_dict(suite)))).retrains == suite.retrains
    fields = {"steps": 10, "learner": "expert", "algos": ["ac-gan-irl"], "envs": ["Hopper-v5"], "settings": ["default"]}
    wider = {**SUITE, "algos": ["ac-gan-irl", "irl"], "envs": ["Hopper-v5", "Walker2d-v5"]}
    (only,) = suite_from_dict({**wider, "retrain": fields}).retrains
    assert only == Retrain(10, 1, "expert", ("ac-gan-irl",), ("Hopper-v5",), ("default",))
    assert only.applies_to("ac-gan-irl", "Hopper-v5", "default") and not only.applies_to("irl", "Hopper-v5", "default")
    assert not only.applies_to("ac-gan-irl", "Walker2d-v5", "default")
    assert not only.applies_to("ac-gan-irl", "Hopper-v5", "other")
    assert suite_from_dict(json.loads(json.dumps(suite_to_dict(suite_from_dict({**wider, "retrain": fields}))))
                           ).retrains == (only,)
    assert "retrain" not in suite_to_dict(suite_from_dict({**SUITE, "retrain": None}))
    (mixed,) = suite_from_dict({**wider, "retrain": {**fields, "demo_share": 0.5}}).retrains
    assert mixed.demo_share == 0.5 and suite_from_dict(json.loads(json.dumps(suite_to_dict(
        suite_from_dict({**wider, "retrain": {**fields, "demo_share": 0.5}}))))).retrains == (mixed,)


def test_several_retrain_stages_read_from_toml_and_round_trip_and_two_of_one_folder_are_refused(tmp_path):
    path = tmp_path / "suite.toml"
    path.write_text('name = "x"\nalgos = ["irl"]\nenvs = ["Hopper-v5"]\nseeds = [0]\n'
                    '[[retrain]]\nsteps = 100\nlearner = "expert"\n[[retrain]]\nsteps = 200\nlearner = "generator"\n'
                    'demo_share = 0.5\n')
    suite = load_suite_file(path)
    assert suite.retrains == (Retrain(100, learner="expert"), Retrain(200, learner="generator", demo_share=0.5))
    data = json.loads(json.dumps(suite_to_dict(suite)))
    assert isinstance(data["retrain"], list) and suite_from_dict(data).retrains == suite.retrains
    with pytest.raises(UserError, match="^[^\n]*two retrain stages write the same folder 'retrain-expert-s1'"):
        suite_from_dict({**SUITE, "retrain": [{"steps": 100, "learner": "expert"}, {"steps": 200, "learner": "expert"}]})
    with pytest.raises(UserError, match="retrain.steps must be a positive integer"):
        suite_from_dict({**SUITE, "retrain": [{"steps": 100}, {"seed": 2}]})


def test_a_retrain_folders_status_follows_its_files(tmp_path):
    folder = tmp_path / "retrain-s1"
    assert retrain_status(folder, 100) == "new"
    folder.mkdir()
    (folder / "config.json").write_text("{}")
    assert retrain_status(folder, 100) == "resumable"
    (folder / "metrics.csv").write_text("interactions\n")
    (folder / "result.json").write_text(json.dumps({"budget": 100}))
    assert retrain_status(folder, 100) == "finished" and retrain_status(folder, 200) == "resumable"
    (folder / "result.json").write_text("{not json")
    assert retrain_status(folder, 100) == "resumable"
    (folder / "error.json").write_text("{}")
    assert retrain_status(folder, 100) == "failed"


def test_each_retrain_stage_has_its_own_table_of_its_own_retrains(tmp_path):
    """Two stages over the same finished run: each table of the report's section, and each line of retrains.csv,
    is one stage's retrain, read from that stage's folder."""
    from acganirl.bench.keys import Store
    from acganirl.bench.retrain_section import retrain_section
    from acganirl.bench.retrain_stage import stage_jobs
    from acganirl.bench.run_suite import plan
    from acganirl.bench.runspec import expand

    suite = suite_from_dict({**SUITE, "retrain": [{"steps": 600}, {"steps": 600, "learner": "generator",
                                                                   "demo_share": 0.5}]})
    jobs = plan(expand(suite), Store(tmp_path / "store"))
    for job in jobs:  # finished runs
        job.path.mkdir(parents=True)
        (job.path / "summary.json").write_text("{}")
        (job.path / "metrics.csv").write_text("interactions\n")
    retrains = stage_jobs(jobs, suite.retrains)
    assert [r.path.name for r in retrains] == ["retrain-s1", "retrain-generator-demos0.5-s1"]  # the IRL run's only
    for job, value in zip(retrains, (10.0, 700.0)):
        job.path.mkdir()
        (job.path / "metrics.csv").write_text(f"interactions,eval_return_mean\n600,{value}\n")
        (job.path / "result.json").write_text(json.dumps({"budget": 600}))
    (tmp_path / "out").mkdir()
    text = retrain_section(suite, retrains, [], tmp_path / "out")
    first, second = text.split("### `retrain-s1`")[1].split("### `retrain-generator-demos0.5-s1`")
    assert "| 10.0 " in first and "700.0" not in first and "| 700.0 " in second and "| 10.0 " not in second
    rows = read_csv(tmp_path / "out" / "retrains.csv")
    assert [(r["learner"], r["demo_share"], r["final_return"]) for r in rows] == [("policy", "0.0", "10.0"),
                                                                                  ("generator", "0.5", "700.0")]


def test_the_few_demo_suite_retrains_the_recommended_rows_reward_from_one_episode_on_hopper_and_walker(tmp_path):
    """Item 4 of the few-demo protocol as its suite defines it: with every run finished, the first retrain stage
    picks the AC-GAN-IRL runs of the one-episode and the LayerNorm settings on Hopper-v5 and Walker2d-v5, seeds 0-2,
    and nothing else, each retrained by the env's expert recipe with half of every batch from the demonstrations;
    the second the LayerNorm setting's alone, by the run's generator settings with the same share."""
    from acganirl.bench.keys import Store
    from acganirl.bench.run_suite import plan
    from acganirl.bench.runspec import expand
    from acganirl.bench.retrain_stage import retrain_jobs, stage_jobs
    from acganirl.bench.suites import FEW_DEMO, FEW_DEMO_SHARE_LN

    jobs = plan(expand(FEW_DEMO), Store(tmp_path / "store"))
    for job in jobs:  # a finished run's two files
        job.path.mkdir(parents=True)
        (job.path / "summary.json").write_text("{}")
        (job.path / "metrics.csv").write_text("interactions\n")
    expert, generator = FEW_DEMO.retrains
    picked = lambda stage: {(j.specs[0].algo, j.specs[0].env_id, j.specs[0].setting, j.specs[0].seed)  # noqa: E731
                            for j in retrain_jobs(jobs, stage)}
    assert picked(expert) == {("ac-gan-irl", env, setting, seed) for env in ("Hopper-v5", "Walker2d-v5")
                              for setting in ("1 episode", FEW_DEMO_SHARE_LN) for seed in (0, 1, 2)}
    assert picked(generator) == {("ac-gan-irl", env, FEW_DEMO_SHARE_LN, seed) for env in ("Hopper-v5", "Walker2d-v5")
                                 for seed in (0, 1, 2)}
    assert expert.steps == generator.steps == 300_000 and expert.seed == generator.seed == 1
    assert (expert.learner, generator.learner) == ("expert", "generator")
    assert {j.path.name for j in retrain_jobs(jobs, expert)} == {"retrain-expert-demos0.5-s1"}
    assert {j.path.name for j in retrain_jobs(jobs, generator)} == {"retrain-generator-demos0.5-s1"}
    assert len(stage_jobs(jobs, FEW_DEMO.retrains)) == 12 + 6
    (job,) = [j for j in retrain_jobs(jobs, expert)
              if j.specs[0].env_id == "Hopper-v5" and j.specs[0].seed == 0 and j.specs[0].setting == "1 episode"]
    # acganirl retrain --learner expert --demo-share 0.5
    assert job.config == {"retrain": {"steps": 300_000, "seed": 1, "learner": "expert", "demo_share": 0.5}}
    assert job.label.startswith("retrain s1 (expert settings, 0.5 of each batch from the demonstrations) of ")
    alone = dataclasses.replace(expert, demo_share=0.0)  # acganirl retrain --learner expert
    (job,) = [j for j in retrain_jobs(jobs, alone)
              if j.specs[0].env_id == "Hopper-v5" and j.specs[0].seed == 0 and j.specs[0].setting == "1 episode"]
    assert job.path.name == "retrain-expert-s1" and job.config == {"retrain": {"steps": 300_000, "seed": 1, "learner": "expert"}}
    policy = dataclasses.replace(alone, learner="policy")
    assert {j.path.name for j in retrain_jobs(jobs, policy)} == {"retrain-s1"}


def test_a_retrain_folder_without_a_checkpoint_is_started_again_unless_it_holds_a_finished_result(tmp_path):
    """A killed attempt's evaluations without a checkpoint are removed (nothing to go on from); a committed result
    folder (result.json, its checkpoint stripped) is neither deleted nor restarted."""
    from acganirl.bench.retrain_stage import run_retrain, start_clean

    killed = tmp_path / "run" / "retrain-s1"
    killed.mkdir(parents=True)
    (killed / "config.json").write_text("{}")
    (killed / "metrics.csv").write_text("interactions,eval_return_mean\n2000,10.0\n")
    assert retrain_status(killed, 4000) == "resumable"
    start_clean(killed)
    assert not killed.exists()

    committed = tmp_path / "committed" / "retrain-s1"
    committed.mkdir(parents=True)
    (committed.parent / "config.json").write_text("{}")
    (committed / "metrics.csv").write_text("interactions,eval_return_mean\n2000,10.0\n")
    (committed / "result.json").write_text(json.dumps({"budget": 2000}))
    with pytest.raises(UserError, match="holds a finished retrain without its checkpoint") as info:
        run_retrain({"steps": 4000, "seed": 1}, committed)
    assert "\n" not in str(info.value) and (committed / "metrics.csv").is_file() and (committed / "result.json").is_file()
    with pytest.raises(UserError, match="needs its run's folder"):  # a Ray node that does not see the store
        run_retrain({"steps": 4000, "seed": 1}, tmp_path / "elsewhere" / "retrain-s1")


def test_a_retrain_of_a_reward_file_since_replaced_is_not_finished_and_is_set_aside(tmp_path):
    """A retrain records the SHA-256 of the reward file it trains on; once its run's reward file differs (the run was
    extended), the stage does not reuse it: its attempt renames the folder FOLDER.reward-DIGEST, files and all, and
    retrains the run's reward of now. A retrain that recorded none is taken as trained on the run's file."""
    from acganirl.bench.retrain_stage import run_retrain, set_aside_if_reward_changed
    from acganirl.retrain_record import record_reward, reward_changed, reward_digest

    run = tmp_path / "run"
    folder = run / "retrain-s1"
    run.mkdir()
    (run / "config.json").write_text("{}")
    (run / "reward.msgpack").write_bytes(b"r_phi, first")
    first = hashlib.sha256(b"r_phi, first").hexdigest()

    def finished_retrain(record: str | None):
        folder.mkdir()
        (folder / "config.json").write_text("{}")
        (folder / "metrics.csv").write_text("interactions,eval_return_mean\n2000,10.0\n")
        (folder / "result.json").write_text(json.dumps({"budget": 2000}))
        if record is not None:
            (folder / "reward_from.json").write_text(record)

    finished_retrain(None)
    assert retrain_status(folder, 2000) == "finished" and not reward_changed(folder)  # no record: taken as is
    assert set_aside_if_reward_changed(folder) is None and folder.is_dir()
    record_reward(folder, run / "reward.msgpack", reward_digest(run / "reward.msgpack"))
    assert json.loads((folder / "reward_from.json").read_text())["sha256"] == first
    assert retrain_status(folder, 2000) == "finished" and set_aside_if_reward_changed(folder) is None

    (run / "reward.msgpack").write_bytes(b"r_phi, second")
    assert reward_changed(folder) and retrain_status(folder, 2000) == "resumable"
    aside = set_aside_if_reward_changed(folder)
    assert aside == run / f"retrain-s1.reward-{first[:8]}" and not folder.exists()
    assert json.loads((aside / "result.json").read_text()) == {"budget": 2000} and (aside / "metrics.csv").is_file()
    assert set_aside_if_reward_changed(folder) is None  # nothing left there

    finished_retrain(json.dumps({"sha256": first}))  # another of the same reward: a name of its own
    assert set_aside_if_reward_changed(folder) == run / f"retrain-s1.reward-{first[:8]}-2"
    finished_retrain("{not json")
    assert reward_changed(folder) and retrain_status(folder, 2000) == "resumable"  # not taken as finished
    assert set_aside_if_reward_changed(folder) == run / "retrain-s1.reward-unreadable"

    finished_retrain(json.dumps({"sha256": first}))  # an attempt sets it aside before it trains on the run's reward
    with pytest.raises(UserError, match="reward.msgpack is corrupt or not a reward file"):  # (not a real one here)
        run_retrain({"steps": 2000, "seed": 1}, folder)
    assert (run / f"retrain-s1.reward-{first[:8]}-3" / "result.json").is_file()
