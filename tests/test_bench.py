"""acganirl bench: the smoke suite locally and on a real local Ray cluster, reuse by config, resume after a kill,
failures recorded and retried, one-line errors for bad input."""

import csv
import dataclasses
import json
import math
import os
import pickle
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from acganirl.bench.generator_reuse import generator_key, start_from_generator_phase
from acganirl.bench.keys import Store, config_key
from acganirl.bench.runspec import expand
from acganirl.bench.run_suite import run_suite
from acganirl.bench.runner import blas_threads, cpu_slots
from acganirl.bench.suites import SMOKE, SUITES, Cells, Setting, load_suite_file, suite_from_dict, suite_to_dict
from acganirl.cli import main as cli_main
from acganirl.errors import UserError

SMALL = {"hidden": [32, 32], "batch_size": 32}
PENDULUM_IRL = {  # one small IRL run on Pendulum-v1 (episodes of 200 steps), checkpointed every 400 interactions
    "name": "pendulum-irl", "preset": "paper", "algos": ["irl"], "envs": ["Pendulum-v1"], "seeds": [0],
    "per_env": {"Pendulum-v1": {"total_steps": 6_000}},
    "common": {"n_demos": 4, "policy.learning_starts": 200, "policy.eval_every": 400, "policy.eval_episodes": 1,
               "policy.checkpoint_every": 400, "policy.agent": SMALL, "maxent.hidden": [32, 32],
               "maxent.batch_size": 32},
}


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def attempts(run_dir: Path) -> list[dict]:
    return json.loads((run_dir / "bench.json").read_text())["attempts"]


SAMPLES = "## Virtual sample quality (D_vir against held-out demonstrations)"


def sample_quality_tables(text: str) -> dict[str, str]:
    """The virtual-sample-quality section's subsections, by heading ("ENV, setting `SETTING`")."""
    section = text.split(SAMPLES)[1].split("\n## ")[0]
    return {part.split("\n", 1)[0]: part for part in section.split("\n### ")[1:]}


def table_row(table: str, run: str) -> list[str]:
    (line,) = [line for line in table.splitlines() if line.startswith(f"| {run} ")]
    return [cell.strip() for cell in line.strip("|").split("|")]


def assert_sample_quality(suite, out: Path) -> dict[str, str]:
    """A subsection per env and setting with a reference row and a row of finite statistics for every
    finished ac-gan-irl and gan-irl run, its figure, and every row in sample_quality.csv."""
    virtual = [s for s in expand(suite) if s.algo in ("ac-gan-irl", "gan-irl")]
    tables = sample_quality_tables((out / "report.md").read_text())
    assert set(tables) == {f"{s.env_id}, setting `{s.setting}`" for s in virtual}
    rows = read_csv(out / "sample_quality.csv")
    assert sorted((r["env"], r["setting"], r["key"]) for r in rows if r["set"] == "D_vir") == sorted(
        (s.env_id, s.setting, s.key) for s in virtual)
    for s in virtual:
        table = tables[f"{s.env_id}, setting `{s.setting}`"]
        cells = table_row(table, f"{s.algo} s{s.seed}")
        (row,) = [r for r in rows if r["key"] == s.key and r["setting"] == s.setting]
        if row["status"] == "finished" and not row["error"]:
            assert cells[1:3] == ["D_vir", "finished"]
            mmd2, accuracy = float(cells[4]), float(cells[6])
            assert math.isfinite(mmd2) and 0 <= accuracy <= 1
            assert math.isfinite(float(row["mmd2"])) and 0 <= float(row["classifier_accuracy"]) <= 1
            assert 0 < float(row["mmd_p_value"]) <= 1 and math.isfinite(float(row["nearest_expert_distance"]))
        assert table_row(table, "reference")[1] == "training demos"
        folder = f"sample-quality/{s.env_id}" + (f"-{s.setting.replace('=', '_')}" if len(suite.settings) > 1 else "")
        if any(r["mmd2"] for r in rows if r["setting"] == s.setting and r["set"] == "D_vir"):
            assert f"({folder}/sample_quality.png)" in table
            assert (out / folder / "sample_quality.png").read_bytes()[:4] == b"\x89PNG"
            assert (out / folder / "sample_quality.csv").is_file() and (out / folder / "sample_quality.md").is_file()
    return tables


def assert_every_run_has_a_row(suite, out: Path):
    rows = read_csv(out / "runs.csv")
    expected = {(s.key, row) for s in expand(suite) for row in (["ac-gan-irl", "generator-only"]
                                                                 if s.algo == "ac-gan-irl" else [s.algo])}
    assert {(r["key"], r["row"]) for r in rows} == expected
    for r in rows:
        if r["status"] == "finished":
            assert all(math.isfinite(float(r[k])) for k in ("metric1", "final_return", "best_return", "wall_time_s"))
        else:
            assert r["status"] == "failed" and r["error"], r
    return rows


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """The smoke suite once, on two local worker processes."""
    root = tmp_path_factory.mktemp("smoke")
    started = time.perf_counter()
    report = run_suite(SMOKE, root / "out", store=root / "store", workers=2, retries=0)
    return root, report, time.perf_counter() - started


@pytest.mark.bench
def test_smoke_suite_local_runs_every_run_and_writes_the_report(smoke):
    root, report, _ = smoke
    out = root / "out"
    rows = assert_every_run_has_a_row(SMOKE, out)
    assert all(r["status"] == "finished" and float(r["peak_rss_mb"]) > 0 for r in rows)
    evaluations = read_csv(out / "evaluations.csv")
    assert {r["key"] for r in evaluations} == {s.key for s in expand(SMOKE)}
    assert {r["row"] for r in evaluations} == {"ac-gan-irl", "gan-irl", "irl", "bc", "generator-only"}
    losses = read_csv(out / "losses.csv")
    assert {r["phase"] for r in losses} == {"generator", "irl"}
    assert all(math.isfinite(float(r["actor_loss"])) for r in losses)
    text = report.read_text()
    for heading in ("## InvertedPendulum-v5, setting `lr=3e-4`", "## Table 6", "## Table 5", "## Every run"):
        assert heading in text
    for image in ("returns-InvertedPendulum-v5-lr_3e-4.png", "losses-InvertedPendulum-v5.png"):
        assert f"(figures/{image})" in text and (out / "figures" / image).read_bytes()[:4] == b"\x89PNG"
    assert text.index("## Table 5") < text.index(SAMPLES) < text.index("## Failed runs")
    tables = assert_sample_quality(SMOKE, out)
    assert len(tables) == 2 and all(len(table_row(t, "reference")) == 10 for t in tables.values())
    assert all(r["status"] == "finished" and r["mmd2"] for r in read_csv(out / "sample_quality.csv")
               if r["set"] == "D_vir")
    assert "The virtual-sample-quality section took" in text.rsplit("## Every run", 1)[1]
    for r in rows:  # every run's directory is in the results directory
        assert (out / "runs" / Path(r["run_dir"]).name / "summary.json").is_file()
    if hasattr(os, "sched_getaffinity"):  # two workers, each pinned to its slot where there are 2 CPUs or more
        slots = cpu_slots(2)
        allowed = {tuple(sorted(os.sched_getaffinity(0)))} if slots[0] is None else set(slots)
        for run_dir in filter(Path.is_dir, (root / "store").iterdir()):
            assert attempts(run_dir) and all(tuple(a["cpus"]) in allowed for a in attempts(run_dir))


def test_worker_slots_split_the_cpus_in_order_and_pin_nothing_they_cannot_split():
    assert cpu_slots(2, {0, 1}) == [(0,), (1,)]
    assert cpu_slots(2, {4, 0, 2, 1, 3}) == [(0, 1, 2), (3, 4)]  # in order, every CPU in a slot
    assert cpu_slots(3, {9, 2, 5, 7}) == [(2, 5), (7,), (9,)]
    assert cpu_slots(3, {0, 1}) == [None, None, None]  # more workers than CPUs: the OS shares them
    assert cpu_slots(1, {0, 1}) == [None]


def test_a_pinned_worker_starts_with_thread_pools_of_its_slot_and_the_users_settings_stay(monkeypatch):
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    with blas_threads((2, 3)):
        assert os.environ["OPENBLAS_NUM_THREADS"] == "2" and os.environ["OMP_NUM_THREADS"] == "7"
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["OMP_NUM_THREADS"] == "7"
    with blas_threads(None):  # an unpinned worker: nothing set
        assert "OPENBLAS_NUM_THREADS" not in os.environ


@pytest.mark.bench
def test_a_second_invocation_makes_no_new_run(smoke, capsys):
    root, _, _ = smoke
    store = root / "store"
    before = {p.name: len(attempts(p)) for p in store.iterdir() if p.is_dir()}
    run_suite(SMOKE, root / "out-again", store=store, workers=2)
    assert "10 finished (reused)" in capsys.readouterr().out
    assert {p.name: len(attempts(p)) for p in store.iterdir() if p.is_dir()} == before
    assert read_csv(root / "out-again" / "runs.csv") == read_csv(root / "out" / "runs.csv")


@pytest.mark.bench
def test_report_only_lists_failed_unfinished_and_unreadable_runs_in_the_sample_quality_section(smoke, tmp_path):
    """A store (links to the smoke runs) where one run failed, one did not run, one lost its D_vir and one lost
    its D_vir but kept the record of its measurement."""
    root, _, _ = smoke
    suite = dataclasses.replace(SMOKE, name="smoke-samples", algos=("ac-gan-irl", "gan-irl"))
    specs = {(s.algo, s.seed, s.setting): s for s in expand(suite)}
    failed, unread, missing, recorded = (specs["ac-gan-irl", 1, "lr=3e-4"], specs["gan-irl", 1, "lr=3e-4"],
                                         specs["ac-gan-irl", 1, "lr=1e-3"], specs["ac-gan-irl", 0, "lr=1e-3"])
    made = Store(root / "store").by_key
    store = tmp_path / "store"
    store.mkdir()
    for spec in specs.values():
        source, target = made[spec.key], store / made[spec.key].name
        if spec is failed:
            target.mkdir()
            shutil.copy(source / "config.json", target)
            (target / "error.json").write_text(json.dumps({"error": "RuntimeError: boom", "attempts": 1}))
        elif spec is unread:
            shutil.copytree(source, target, ignore=shutil.ignore_patterns("virtual_demos.npz", "sample_quality.json"))
        elif spec is recorded:
            assert (source / "sample_quality.json").is_file()  # the smoke suite's report measured it
            shutil.copytree(source, target, ignore=shutil.ignore_patterns("virtual_demos.npz"))
        elif spec is not missing:
            os.symlink(source, target)
    suite_file = tmp_path / "suite.json"
    suite_file.write_text(json.dumps(suite_to_dict(suite)))
    out = tmp_path / "out"
    assert cli_main(["bench", "--suite-file", str(suite_file), "--store", str(store), "--out", str(out),
                     "--report-only"]) == 2  # two runs are not finished
    tables = assert_sample_quality(suite, out)
    first, second = tables["InvertedPendulum-v5, setting `lr=3e-4`"], tables["InvertedPendulum-v5, setting `lr=1e-3`"]
    assert table_row(first, "ac-gan-irl s1")[2] == "failed: RuntimeError: boom"
    assert table_row(first, "gan-irl s1")[2].startswith("finished, sets not loaded: ")
    assert "has no virtual_demos.npz" in table_row(first, "gan-irl s1")[2]
    assert table_row(second, "ac-gan-irl s1")[2] == "not run"
    assert [table_row(first, run)[2] for run in ("ac-gan-irl s0", "gan-irl s0")] == ["finished", "finished"]
    rows = {(r["setting"], r["run"]): r for r in read_csv(out / "sample_quality.csv")}
    assert rows["lr=3e-4", "gan-irl s1"]["error"].count("\n") == 0 and not rows["lr=3e-4", "gan-irl s1"]["mmd2"]
    measured_then = sample_quality_tables((root / "out" / "report.md").read_text())[
        "InvertedPendulum-v5, setting `lr=1e-3`"]
    assert table_row(second, "ac-gan-irl s0")[2] == "finished, recorded"
    assert table_row(second, "ac-gan-irl s0")[3:] == table_row(measured_then, "ac-gan-irl s0")[3:]
    recalled = rows["lr=1e-3", "ac-gan-irl s0"]
    assert recalled["status"] == "finished, recorded" and recalled["mmd2"]
    assert "sample-quality/InvertedPendulum-v5-lr_1e-3/sample_quality.png" in second  # its panel, from the record


@pytest.mark.bench
def test_a_different_setting_makes_one_new_run(smoke):
    root, _, _ = smoke
    store = root / "store"
    before = {p.name for p in store.iterdir() if p.is_dir()}
    suite = dataclasses.replace(SMOKE, name="smoke-variant", algos=("irl", "bc"), seeds=(0,),
                                settings=(SMOKE.settings[0], Setting("bc-200", {"bc.steps": 200}, ("bc",))))
    run_suite(suite, root / "out-variant", store=store)
    new = {p.name for p in store.iterdir() if p.is_dir()} - before
    assert len(new) == 1 and new.pop().startswith("bc-InvertedPendulum-v5-s0-")
    assert_every_run_has_a_row(suite, root / "out-variant")


@pytest.mark.bench
@pytest.mark.ray
def test_smoke_suite_on_a_local_ray_cluster(smoke):
    """The command starts a local Ray; three runs are made again as Ray tasks, the rest reused."""
    root, _, _ = smoke
    store = root / "ray-store"
    shutil.copytree(root / "store", store, symlinks=True)
    seed1 = sorted(p for p in store.iterdir() if "-s1-" in p.name)
    remade = [next(p for p in seed1 if p.name.startswith("ac-gan-irl-")),
              *(p for p in seed1 if p.name.startswith(("irl-", "bc-")))]
    for path in remade:
        shutil.rmtree(path)
    run_suite(SMOKE, root / "out-ray", store=store, runner="ray", workers=2, retries=0)
    rows = assert_every_run_has_a_row(SMOKE, root / "out-ray")
    assert all(r["status"] == "finished" for r in rows)
    for path in remade:
        (attempt,) = attempts(path)
        assert attempt["runner"] == "ray" and attempt["ok"] and attempt["peak_rss_mb"] > 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def ray_cluster():
    """``ray start --head`` in a session of its own, ended by its process group."""
    port = _free_port()
    ray = Path(sys.executable).with_name("ray")
    process = subprocess.Popen([str(ray), "start", "--head", "--block", "--num-cpus", "2", "--port", str(port),
                                "--disable-usage-stats", "--include-dashboard", "false"],
                               start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            assert time.time() < deadline and process.poll() is None, "ray start --head did not come up"
            time.sleep(0.5)
    time.sleep(2)  # the raylet registers after the GCS port opens
    yield f"127.0.0.1:{port}"
    os.killpg(process.pid, signal.SIGTERM)
    try:
        process.wait(5)
    except subprocess.TimeoutExpired:
        pass
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


@pytest.mark.ray
def test_ray_cluster_by_address(ray_cluster, tmp_path):
    suite = dataclasses.replace(SMOKE, name="smoke-bc", algos=("bc",), settings=SMOKE.settings[:1])
    run_suite(suite, tmp_path / "out", store=tmp_path / "store", runner="ray", address=ray_cluster)
    rows = assert_every_run_has_a_row(suite, tmp_path / "out")
    assert all(r["status"] == "finished" for r in rows)
    for row in rows:
        (attempt,) = attempts(Path(row["run_dir"]))
        assert attempt["runner"] == "ray" and attempt["pid"] != os.getpid()
    assert not list((tmp_path / "store").glob(".bench-token-*"))


def test_a_ray_task_that_cannot_see_the_store_works_on_a_copy_sent_back(tmp_path):
    from acganirl.bench.ray_runner import pack, ray_attempt, unpack
    from acganirl.bench.jobs import replace_dir

    spec = next(s for s in expand(SMOKE) if s.algo == "bc")
    result = ray_attempt(dataclasses.asdict(spec.config), str(tmp_path / "store" / spec.name),
                         str(tmp_path / "no-token"), "token", None)
    assert result["attempt"]["ok"] and not (tmp_path / "store").exists()
    target = tmp_path / "store" / spec.name
    replace_dir(target, unpack(result["packed"], tmp_path / "unpacked"))
    assert (target / "summary.json").is_file() and Store(tmp_path / "store").by_key == {spec.key: target}
    assert unpack(pack(target), tmp_path / "again").name == spec.name


@pytest.mark.bench
def test_a_killed_run_resumes_with_its_counter(tmp_path):
    """SIGKILL the bench and its worker after the run's first checkpoint; the next invocation continues from it."""
    suite_file = tmp_path / "suite.json"
    suite_file.write_text(json.dumps(PENDULUM_IRL))
    store, out = tmp_path / "store", tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "acganirl", "bench", "--suite-file", str(suite_file),
                                "--store", str(store), "--out", str(out)], start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline and process.poll() is None and not list(store.glob("*/irl/checkpoint.pkl")):
        time.sleep(0.05)
    assert process.poll() is None, f"the bench ended before it could be killed: {process.stderr.read()}"
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    (run_dir,) = [p for p in store.iterdir() if p.is_dir()]
    at_kill = pickle.loads((run_dir / "irl" / "checkpoint.pkl").read_bytes())
    assert 0 < at_kill["interactions"] < 6_000 and not (run_dir / "summary.json").exists()
    started = json.loads((run_dir / "provenance.json").read_text())["started"]
    rows_at_kill = read_csv(run_dir / "irl" / "metrics.csv")[: at_kill["metric_rows"]]

    assert cli_main(["bench", "--suite-file", str(suite_file), "--store", str(store), "--out", str(out)]) == 0
    (attempt,) = attempts(run_dir)  # the killed attempt left no record; this one resumed
    assert attempt["ok"] and attempt["resumed_from"] == at_kill["interactions"]
    assert json.loads((run_dir / "provenance.json").read_text())["started"] == started  # the same run, not a new one
    irl_rows = read_csv(run_dir / "irl" / "metrics.csv")
    assert irl_rows[: len(rows_at_kill)] == rows_at_kill
    interactions = [int(r["interactions"]) for r in read_csv(run_dir / "metrics.csv")]
    assert interactions == sorted(set(interactions)) and interactions[-1] == 6_000
    assert json.loads((run_dir / "summary.json").read_text())["interactions"]["total"] == 6_000


def test_a_failing_run_is_retried_and_reported_with_its_error(tmp_path, capsys):
    suite_file = tmp_path / "suite.toml"
    suite_file.write_text('name = "broken"\nalgos = ["bc"]\nenvs = ["NoSuchEnv-v0"]\nseeds = [0]\n'
                          '[per_env."NoSuchEnv-v0"]\ntotal_steps = 1000\n')
    out = tmp_path / "out"
    code = cli_main(["bench", "--suite-file", str(suite_file), "--store", str(tmp_path / "store"), "--out", str(out),
                     "--retries", "2"])
    assert code == 2 and "1 run(s) of suite broken failed" in capsys.readouterr().err
    (run_dir,) = [p for p in (tmp_path / "store").iterdir() if p.is_dir()]
    assert [a["ok"] for a in attempts(run_dir)] == [False, False, False]
    error = json.loads((run_dir / "error.json").read_text())
    assert "NoSuchEnv-v0" in error["error"] and error["attempts"] == 3
    (row,) = read_csv(out / "runs.csv")
    assert row["status"] == "failed" and row["error"] == error["error"]
    report = (out / "report.md").read_text()
    table = report.split("## NoSuchEnv-v0")[1].split("## Table 6")[0]
    assert "s0: " + error["error"][:40] in table and error["error"] in report.split("## Failed runs")[1]


def test_keys_ignore_progress_checkpoints_and_the_online_evaluation_but_not_settings():
    spec = expand(SMOKE)[0]
    c = spec.config
    quiet = c.replace(policy=c.policy.replace(progress=True, checkpoint_every=123, evaluate_online=False))
    assert config_key(quiet) == spec.key
    assert config_key(c.replace(policy=c.policy.replace(noise_scale=0.3))) != spec.key
    assert config_key(json.loads(json.dumps(dataclasses.asdict(c)))) == spec.key


def test_the_generator_key_leaves_out_the_irl_phase_and_only_that():
    spec = next(s for s in expand(SMOKE) if s.algo == "ac-gan-irl")
    c = spec.config
    key = generator_key(c)
    irl_phase_only = c.replace(total_steps=3_000, stop_at_expert=True, warm_start=True, critic_warmup_steps=10,
                               probe_share=0.3, policy=c.policy.replace(noise_scale=0.3, train_every=7),
                               maxent=dataclasses.replace(c.maxent, lr=1e-3, grad_penalty=1.0))
    assert generator_key(irl_phase_only) == key and config_key(irl_phase_only) != spec.key
    for changed in (c.replace(seed=5), c.replace(generator_steps=900), c.replace(virtual_steps=100),
                    c.replace(n_demos=3), c.replace(generator=c.generator.replace(noise_scale=0.3)), c.replace(pair_obs_dims=2),
                    c.replace(generator_reward=dataclasses.replace(c.generator_reward, steps_per_update=3))):
        assert generator_key(changed) != key
    assert generator_key(c.replace(algo="gan-irl")) is None and generator_key(c.replace(algo="irl")) is None


def test_a_generator_phase_of_other_settings_is_never_copied(tmp_path):
    spec = next(s for s in expand(SMOKE) if s.algo == "ac-gan-irl")
    source = tmp_path / "other-seed"
    source.mkdir()
    (source / "config.json").write_text(json.dumps(dataclasses.asdict(spec.config.replace(seed=7))))
    with pytest.raises(ValueError, match="other generator settings"):
        start_from_generator_phase(spec.config, tmp_path / "new", source)
    assert not (tmp_path / "new").exists()


@pytest.mark.bench
def test_a_new_run_that_varies_the_irl_phase_starts_from_a_finished_generator_phase(smoke, capsys):
    """Runs that differ from a finished AC-GAN-IRL run in IRL-phase fields only copy its generator phase and
    D_vir; a run of other generator settings makes its own, and a second new run of those settings waits for
    it and copies it."""
    root, _, _ = smoke
    store = root / "store"
    base = SMOKE.settings[0]
    source = Store(store).by_key[next(s.key for s in expand(SMOKE) if s.algo == "ac-gan-irl" and s.seed == 0
                                      and s.setting == base.name)]
    noisy = {**base.overrides, "generator.noise_scale": 0.3}
    suite = dataclasses.replace(SMOKE, name="smoke-generator-reuse", algos=("ac-gan-irl",), seeds=(0,), settings=(
        Setting("r_phi lr", {**base.overrides, "maxent.lr": 1e-3}), Setting("noisy generator", noisy),
        Setting("noisy generator, r_phi lr", {**noisy, "maxent.lr": 1e-3})))
    run_suite(suite, root / "out-reuse", store=store)
    runs = {s.setting: Store(store).by_key[s.key] for s in expand(suite)}
    log = capsys.readouterr().out

    def origin(run: Path):
        path = run / "generator_from.json"
        return Path(json.loads(path.read_text())["run"]) if path.exists() else None

    assert origin(runs["r_phi lr"]) == source and origin(runs["noisy generator"]) is None
    assert origin(runs["noisy generator, r_phi lr"]) == runs["noisy generator"]
    assert f"copied from {source.name}" in log and f"copied from {runs['noisy generator'].name}" in log
    for run, made in ((runs["r_phi lr"], source), (runs["noisy generator, r_phi lr"], runs["noisy generator"])):
        assert (run / "generator" / "metrics.csv").read_text() == (made / "generator" / "metrics.csv").read_text()
        assert (run / "virtual_demos.npz").read_bytes() == (made / "virtual_demos.npz").read_bytes()
        assert (run / "generator" / "provenance.json").read_text() == (made / "generator" / "provenance.json").read_text()
        summary, made_summary = (json.loads((r / "summary.json").read_text()) for r in (run, made))
        assert summary["generator"] == made_summary["generator"]
        assert summary["interactions"] == made_summary["interactions"]  # every phase's, the copied ones counted
        assert summary["interactions"]["total"] == summary["budget"]
        for phase in ("generator", "virtual"):  # the copied phases' clocks count as they ran
            assert summary["wall_time_by_phase_s"][phase] == made_summary["wall_time_by_phase_s"][phase]
        irl_rows = [r for r in read_csv(run / "metrics.csv") if r["phase"] == "irl"]
        assert irl_rows and irl_rows != [r for r in read_csv(made / "metrics.csv") if r["phase"] == "irl"]
    noisy_generator = read_csv(runs["noisy generator"] / "generator" / "metrics.csv")
    assert noisy_generator != read_csv(source / "generator" / "metrics.csv")


def test_built_in_suites_expand():
    paper, lr = expand(SUITES["paper"]), expand(SUITES["lr"])
    assert len(paper) == 4 * 3 * 5 and len(lr) == 3 * 3 * 5
    budgets = {s.env_id: s.config.total_steps for s in paper}
    assert budgets == {"InvertedPendulum-v5": 10_000, "Hopper-v5": 20_000, "HalfCheetah-v5": 30_000}
    shared = {s.key for s in paper} & {s.key for s in lr}  # lr=3e-4 is the paper suite's AC-GAN-IRL
    assert shared == {s.key for s in lr if s.setting == "lr=3e-4"} and len(shared) == 15
    assert {s.config.generator.agent.actor_lr for s in lr} == {1e-3, 3e-4, 1e-4}


def test_a_suite_file_in_toml_gives_the_same_runs_as_the_same_suite_in_json(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('name = "pendulum-irl"\npreset = "paper"\nalgos = ["irl"]\nenvs = ["Pendulum-v1"]\nseeds = [0]\n'
                    '[per_env."Pendulum-v1"]\ntotal_steps = 6000\n[common]\nn_demos = 4\n'
                    '"policy.learning_starts" = 200\n'
                    '"policy.eval_every" = 400\n"policy.eval_episodes" = 1\n"policy.checkpoint_every" = 400\n'
                    '"maxent.hidden" = [32, 32]\n"maxent.batch_size" = 32\n[common.policy.agent]\nhidden = [32, 32]\n'
                    'batch_size = 32\n')
    assert [s.key for s in expand(load_suite_file(toml))] == [s.key for s in expand(suite_from_dict(PENDULUM_IRL))]
    as_data = json.loads(json.dumps(suite_to_dict(SMOKE)))  # a results directory's suite.json runs the same suite
    assert [s.key for s in expand(suite_from_dict(as_data))] == [s.key for s in expand(SMOKE)]


def test_the_documented_suite_files_read_as_suites(tmp_path):
    """The suite files of the README and of the suites module's docstring are suites as written."""
    import textwrap

    import acganirl.bench.suites as suites_module

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    examples = {"README": readme.split("```toml\n")[1].split("```")[0],
                "docstring": textwrap.dedent(suites_module.__doc__.split("has the same fields::\n\n")[1]
                                             .split("\n\n")[0])}
    for where, text in examples.items():
        (tmp_path / f"{where}.toml").write_text(text)
        suite = load_suite_file(tmp_path / f"{where}.toml")
        assert suite.name == "pendulum" and suite.envs == ("Pendulum-v1",), where
        (stage,) = suite.retrains
        assert (stage.steps, stage.algos, stage.settings) == (20_000, ("ac-gan-irl",), ("lr=1e-3",)), where
        assert suite.settings[0].seeds == (0, 1), where
        assert suite.settings[1].parts == (Cells(("ac-gan-irl",)), Cells(("irl",), seeds=(0,))), where


def test_a_setting_in_parts_runs_the_cells_of_each_part_and_no_other():
    suite = suite_from_dict({
        "name": "parts", "algos": ["ac-gan-irl", "irl", "bc"], "envs": ["Hopper-v5", "Walker2d-v5"], "seeds": [0, 1, 2],
        "settings": [{"name": "all"}, {"name": "some", "overrides": {"n_demos": 1},
                                       "parts": [{"algos": ["bc"]}, {"algos": ["irl"], "envs": ["Hopper-v5"], "seeds": [0, 2]}]},
                     {"name": "two seeds", "algos": ["irl"], "seeds": [1]}]})
    cells = {(s.setting, s.algo, s.env_id, s.seed) for s in expand(suite)}
    assert {c for c in cells if c[0] == "some"} == {
        *(("some", "bc", env, seed) for env in ("Hopper-v5", "Walker2d-v5") for seed in (0, 1, 2)),
        ("some", "irl", "Hopper-v5", 0), ("some", "irl", "Hopper-v5", 2)}
    assert {c for c in cells if c[0] == "two seeds"} == {("two seeds", "irl", env, 1) for env in ("Hopper-v5", "Walker2d-v5")}
    assert len({c for c in cells if c[0] == "all"}) == 18
    assert suite_from_dict(json.loads(json.dumps(suite_to_dict(suite)))) == suite


@pytest.mark.parametrize("setting, message", [
    ({"name": "s", "seeds": [3]}, r"settings\[0\] makes no run: none of the suite's algos, envs and seeds \(bc; Hopper-v5; 0, 1\)"),
    ({"name": "s", "envs": ["Hoper-v5"]}, r"settings\[0\] makes no run"),
    ({"name": "s", "seeds": "0"}, r"settings\[0\].seeds must be a non-empty list of integers"),
    ({"name": "s", "algos": ["bc", "gail"]}, r"settings\[0\].algos: 'gail' is not one of the algos \(ac-gan-irl, "),
    ({"name": "s", "algos": ["bc"], "parts": [{"seeds": [0]}]}, r"settings\[0\] gives parts and its own algos: give one"),
    ({"name": "s", "parts": []}, r"settings\[0\].parts must be a non-empty list"),
    ({"name": "s", "parts": [{"seed": [0]}]}, r"settings\[0\].parts\[0\] must be a table of algos, envs and seeds"),
    ({"name": "s", "parts": [{"seeds": [0]}, {"envs": ["Hopper-v5"], "seeds": [5]}]}, r"settings\[0\].parts\[1\] makes no run"),
])
def test_bad_setting_cells_are_one_line(setting, message):
    with pytest.raises(UserError, match=message):
        suite_from_dict({"name": "bad", "algos": ["bc"], "envs": ["Hopper-v5"], "seeds": [0, 1], "settings": [setting]})


@pytest.mark.parametrize("argv, message", [
    (["--suite", "nope"], "unknown suite 'nope'"),
    (["--suite", "smoke", "--runner", "spark"], "unknown runner 'spark'"),
    (["--suite", "smoke", "--runner", "ray", "--address", "127.0.0.1:1"], "cannot reach a Ray cluster at 127.0.0.1:1"),
    (["--suite", "smoke", "--suite-file", "x.toml"], "give one of --suite NAME or --suite-file FILE"),
    (["--suite-file", "MISSING.toml"], "cannot read suite file MISSING.toml"),
])
def test_bad_input_is_one_line(argv, message, tmp_path, capsys):
    assert cli_main(["bench", *argv, "--store", str(tmp_path / "store"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acganirl: error: ") and message in err and err.count("\n") == 1


@pytest.mark.parametrize("text, message", [
    ("name = 'x'\nalgos = ['irl']\nenvs = ['Pendulum-v1']\nseeds = [0", "is not valid TOML"),
    ("name = 'x'\nalgos = ['dqn']\nenvs = ['Pendulum-v1']\nseeds = [0]", "unknown algorithm 'dqn'"),
    ("name = 'x'\nalgos = ['irl']\nenvs = ['Pendulum-v1']\nseeds = [0]\nbudget = 3", "unknown suite field(s) budget"),
    ("name = 'x'\nalgos = ['irl']\nenvs = ['Pendulum-v1']\nseeds = [0]\n[common]\n'policy.nois_scale' = 0.3",
     "unknown config field 'policy.nois_scale' (did you mean 'policy.noise_scale'?)"),
    ("name = 'x'\nalgos = ['irl']\nenvs = ['Pendulum-v1']\nseeds = [0]\n[common]\n'policy.td3' = true",
     "unknown config field 'policy.td3' (did you mean 'policy.agent.td3'?)"),
    ("name = 'x'\nalgos = ['irl']\nenvs = ['Pendulum-v1']\nseeds = [0]\n[common]\n'policy.eval_every' = 'often'",
     "policy.eval_every = 'often' does not fit its type int"),
    ("name = 'x'\nalgos = ['ac-gan-irl']\nenvs = ['Pendulum-v1']\nseeds = [0]\n[common]\ntotal_steps = 100",
     "leaves nothing of total_steps=100"),
])
def test_a_malformed_suite_file_is_one_line(text, message, tmp_path):
    path = tmp_path / "suite.toml"
    path.write_text(text)
    with pytest.raises(UserError, match="^[^\n]*$") as info:
        expand(load_suite_file(path))
    assert message in str(info.value)


def test_the_figures_band_is_a_bootstrap_interval_of_the_mean_within_the_runs_values():
    import numpy as np

    from acganirl.bench.figures import mean_band

    # three runs evaluated at 0, 100, 200; the third has no value at 0 (it starts later) and one held value
    curves = [[(0, 0.0), (100, 1000.0), (200, 1000.0)], [(0, 10.0), (100, 0.0), (200, 1000.0)], [(100, 1000.0)]]
    x, mean, low, high = mean_band(curves)
    np.testing.assert_array_equal(x, [0, 100, 200])
    np.testing.assert_allclose(mean, [5.0, 2000 / 3, 1000.0])
    assert 0.0 <= low[0] <= mean[0] <= high[0] <= 10.0
    assert 0.0 <= low[1] < mean[1] < high[1] <= 1000.0  # a t-interval over these three would pass 1000
    assert low[2] == high[2] == 1000.0
    single_x, single_mean, single_low, _ = mean_band([[(0, 3.0)]])
    assert single_mean[0] == 3.0 and np.isnan(single_low[0])  # one run: no band


COMMITTED = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "mujoco"


def test_wall_seconds_to_the_expert_are_the_runs_clock_at_metric_one(tmp_path):
    """The committed few-demo Hopper-v5 runs: each row's wall seconds to the expert is the run's clock at the
    evaluation of that row's policy that gave its metric 1."""
    store = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "few-demo" / "store"
    suite = dataclasses.replace(SUITES["few-demo"], algos=("ac-gan-irl",), envs=("Hopper-v5",),
                                settings=SUITES["few-demo"].settings[:1])
    run_suite(suite, tmp_path / "out", store=store, report_only=True)
    rows = read_csv(tmp_path / "out" / "runs.csv")
    checked = 0
    for row in rows:
        metrics = read_csv(Path(row["run_dir"]) / "metrics.csv")
        phase = "irl" if row["row"] == "ac-gan-irl" else "generator"
        if row["interactions_to_expert"] == "":
            assert row["wall_s_to_expert"] == ""
            continue
        reached = int(row["interactions_to_expert"])
        at = next(m for m in metrics if m["phase"] == phase and int(m["interactions"]) == reached)
        earlier = [float(m["eval_return_mean"]) for m in metrics
                   if m["phase"] == phase and int(m["interactions"]) < reached]
        assert float(at["eval_return_mean"]) >= float(row["expert_return"]) > max(earlier, default=-math.inf)
        assert float(row["wall_s_to_expert"]) == float(at["wall_time_s"]) < float(row["wall_time_s"])
        checked += 1
    assert checked >= 3  # pi_k on seeds 0 and 1, the generator on seed 0
    assert "wall s to expert" in (tmp_path / "out" / "report.md").read_text()


def test_the_report_of_committed_runs_is_rebuilt_from_their_summaries(tmp_path, capsys):
    """The quick tier's report test: the committed Hopper-v5 runs (80,000 interactions, 3 seeds, four
    algorithms) reused by config key and reported, with metric 1 as their summary.json files give it."""
    store = tmp_path / "store"
    for run in sorted(COMMITTED.glob("*-Hopper-v5-s[0-2]")):
        shutil.copytree(run, store / run.name)
    suite = tmp_path / "suite.toml"
    suite.write_text('name = "committed-hopper"\npreset = "tuned"\nalgos = ["ac-gan-irl", "gan-irl", "irl", "bc"]\n'
                     'envs = ["Hopper-v5"]\nseeds = [0, 1, 2]\n[per_env."Hopper-v5"]\ntotal_steps = 80000\n')
    assert cli_main(["bench", "--suite-file", str(suite), "--report-only", "--store", str(store),
                     "--out", str(tmp_path / "out")]) == 0
    assert "12 finished (reused)" in capsys.readouterr().out
    rows = read_csv(tmp_path / "out" / "runs.csv")
    assert {r["row"] for r in rows} == {"ac-gan-irl", "gan-irl", "irl", "bc", "generator-only"}
    assert all(r["status"] == "finished" for r in rows) and len(rows) == 15  # 12 runs, 3 generator-only rows
    reached = []
    for seed in range(3):
        summary = json.loads((COMMITTED / f"ac-gan-irl-Hopper-v5-s{seed}" / "summary.json").read_text())
        (row,) = [r for r in rows if r["row"] == "ac-gan-irl" and r["seed"] == str(seed)]
        assert int(row["interactions_to_expert"]) == summary["policy"]["interactions_to_expert"]
        assert float(row["final_return"]) == summary["policy"]["final_return"]
        reached.append(summary["policy"]["interactions_to_expert"])
        assert row["wall_s_to_expert"] == ""  # these metrics.csv files predate the run's clock column
    bc = [r for r in rows if r["row"] == "bc"]
    assert all((r["wall_s_to_expert"] == "") != (r["reached"] == "True") for r in bc)  # BC: its whole run
    mean, spread = sum(reached) / 3, math.sqrt(sum((x - sum(reached) / 3) ** 2 for x in reached) / 3)
    line = next(l for l in (tmp_path / "out" / "report.md").read_text().splitlines() if l.startswith("| ac-gan-irl "))
    assert f"{mean:.0f} +- {spread:.0f}" in line and "3/3" in line


def test_table_5_has_no_row_for_a_setting_that_does_not_apply_to_the_env(tmp_path):
    """A setting limited to some envs (the few-demo suite's subsampled ones) gets Table 5 rows on those envs only."""
    from acganirl.bench.records import Outcome
    from acganirl.bench.report import learning_rate_section

    suite = dataclasses.replace(SUITES["few-demo"], algos=("ac-gan-irl",), seeds=(0,),
                                settings=(Setting("1 episode", {"n_demos": 1}),
                                          Setting("4 episodes", {"n_demos": 4}, envs=("Hopper-v5",))))
    outcomes = [Outcome(spec, tmp_path / spec.key, "not run") for spec in expand(suite)]
    assert len(outcomes) == 4 + 1
    text = learning_rate_section(suite, outcomes, ["1 episode", "4 episodes"], tmp_path)
    rows = [line for line in text.splitlines() if line.startswith("| ") and "-v5" in line]
    assert len(rows) == 5 and "0/0" not in text
    assert sum("4 episodes" in line for line in rows) == 1 and all("0/1" in line for line in rows)
