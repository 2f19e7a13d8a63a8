"""Virtual sample quality: the two-sample statistics on known distributions, the held-out split, the samples command."""

import csv
import dataclasses
import json

import numpy as np
import pytest

from acganirl.cli import main
from acganirl.config import to_dict
from acganirl.demos import from_episodes
from acganirl.pipeline import Pipeline, PipelineConfig, demo_split
from acganirl.rundir import write_json
from acganirl.sample_quality.two_sample import Standardiser, classifier_accuracy, mean_nearest_distance, mmd_test


def gaussian(n, shift=0.0, seed=0, dim=4):
    return np.random.default_rng(seed).normal(size=(n, dim)) + shift


def test_mmd_is_near_zero_and_not_significant_within_one_distribution():
    result = mmd_test(gaussian(400, seed=1), gaussian(400, seed=2), permutations=200)
    assert abs(result.mmd2) < 0.01 and result.p_value > 0.05


def test_mmd_is_large_and_significant_against_a_shifted_distribution():
    result = mmd_test(gaussian(400, seed=1), gaussian(400, shift=0.5, seed=2), permutations=200)
    assert result.mmd2 > 0.03 and result.p_value < 0.01


def test_classifier_is_at_chance_within_one_distribution_and_right_on_separated_ones():
    same = classifier_accuracy(gaussian(1_000, seed=1), gaussian(1_000, seed=2))
    apart = classifier_accuracy(gaussian(1_000, seed=1), gaussian(1_000, shift=3.0, seed=2))
    assert 0.4 < same < 0.6 and apart > 0.95


def test_nearest_distance_by_hand():
    x = np.array([[0.0, 0.0], [3.0, 4.0]])
    reference = np.array([[0.0, 1.0], [3.0, 0.0], [10.0, 10.0]])
    assert mean_nearest_distance(x, reference) == pytest.approx((1.0 + 4.0) / 2)


def test_standardiser_uses_the_reference_statistics_and_floors_a_constant_dimension():
    reference = np.array([[1.0, 5.0], [3.0, 5.0]])
    standardise = Standardiser.fit(reference)
    np.testing.assert_allclose(standardise(reference), [[-1.0, 0.0], [1.0, 0.0]])
    assert standardise(np.array([[2.0, 5.1]]))[0, 1] == pytest.approx(10.0)  # 0.1 / MIN_STD


def user_demos(tmp_path, n_episodes):
    rng = np.random.default_rng(0)
    episodes = []
    for _ in range(n_episodes):
        obs = rng.normal(size=(11, 3))
        episodes.append({"obs": obs[:-1], "next_obs": obs[1:], "actions": rng.uniform(-2, 2, (10, 1)),
                         "rewards": -np.ones(10), "terminated": [False] * 10, "truncated": [False] * 9 + [True]})
    return from_episodes("Pendulum-v1", episodes).save(tmp_path / "my_demos.npz")


def test_a_users_file_holds_out_episodes_by_seed_and_the_run_records_them(tmp_path):
    config = PipelineConfig(algo="irl", env_id="Pendulum-v1", demos=str(user_demos(tmp_path, 10)), n_demos=4, seed=3)
    train, heldout, split = demo_split(config)
    assert (train.n_episodes, heldout.n_episodes) == (4, 2)  # 20% of 10 held out
    assert not set(split["train"]) & set(split["heldout"]) and demo_split(config)[2] == split
    Pipeline(config, tmp_path / "run")
    assert json.loads((tmp_path / "run" / "split.json").read_text()) == split
    assert demo_split(config.replace(n_demos=10))[1].n_episodes == 0  # every episode trains


def fake_run(tmp_path, algo="ac-gan-irl"):
    """A run directory as the pipeline leaves it, with D_vir made of perturbed training pairs."""
    config = PipelineConfig(algo=algo, env_id="Pendulum-v1", n_demos=4, virtual_steps=400)
    train, _, split = demo_split(config)
    run = tmp_path / f"{algo}-run"
    run.mkdir()
    write_json(run / "config.json", to_dict(config))
    write_json(run / "split.json", split)
    rng = np.random.default_rng(0)
    np.savez_compressed(run / "virtual_demos.npz", obs=train.obs[:400] + 0.05 * rng.normal(size=(400, 3)),
                        actions=train.actions[:400])
    write_json(run / "virtual.json", {"interactions": 400, "n_pairs": 400, "returns": [-150.0, -160.0],
                                      "lengths": [200, 200]})
    return run


def test_samples_command_writes_the_table_and_the_figure(tmp_path, capsys):
    run, out = fake_run(tmp_path), tmp_path / "out"
    assert main(["samples", str(run), "--out", str(out), "--permutations", "50", "--max-pairs", "300"]) == 0
    assert "D_vir" in capsys.readouterr().out
    with open(out / "sample_quality.csv", newline="") as f:
        reference, virtual = list(csv.DictReader(f))
    assert (reference["set"], virtual["set"]) == ("training demos", "D_vir")
    assert (int(reference["pairs"]), int(virtual["pairs"]), int(virtual["return_episodes"])) == (800, 400, 1)
    assert float(virtual["return_mean"]) == -150.0  # the last episode may have been cut by virtual_steps
    assert 0.0 <= float(virtual["classifier_accuracy"]) <= 1.0 and float(virtual["nearest_expert_distance"]) > 0
    assert (out / "sample_quality.md").read_text().startswith("| run ")
    assert (out / "sample_quality.png").stat().st_size > 10_000


@pytest.mark.parametrize("case, message", [
    ("missing", "does not exist"),
    ("irl", "ran irl, which makes no virtual samples"),
    ("corrupt", "virtual_demos.npz is corrupt"),
])
def test_samples_bad_input_is_one_line(tmp_path, capsys, case, message):
    run = tmp_path / "absent" if case == "missing" else fake_run(tmp_path, algo="irl" if case == "irl" else "gan-irl")
    if case == "corrupt":
        (run / "virtual_demos.npz").write_bytes(b"PK\x03\x04 not a zip")
    assert main(["samples", str(run), "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("acganirl: error: ") and message in lines[0], lines


def test_a_record_gives_back_the_rows_and_the_panel_it_kept_and_only_for_its_parameters(tmp_path):
    from acganirl.errors import UserError
    from acganirl.sample_quality import load_run_sets, sample_rows
    from acganirl.sample_quality.record import Record, read_record, write_record
    from acganirl.sample_quality.report import project

    run_dir = fake_run(tmp_path)
    run = load_run_sets(run_dir)
    reference, virtual = sample_rows([run], permutations=20, max_pairs=200)
    parameters = {"permutations": 20, "max_pairs": 200, "seed": 0}
    projection = project(run, max_points=300)
    write_record(run_dir, Record(parameters, reference, virtual, projection))
    moved = tmp_path / "moved"
    run_dir.rename(moved)
    record = read_record(moved, parameters)
    assert record.virtual == dataclasses.replace(virtual, run_dir=str(moved))
    assert record.reference == dataclasses.replace(reference, run_dir=str(moved))
    assert record.projection.label == projection.label and record.projection.explained == projection.explained
    for name, points in projection.points.items():
        assert points.shape == (300, 2) and np.abs(record.projection.points[name] - points).max() <= 5e-4
    assert read_record(moved, {**parameters, "permutations": 200}) is None
    assert read_record(tmp_path, parameters) is None  # no record
    (moved / "sample_quality.json").write_text('{"parameters": ')
    with pytest.raises(UserError, match="sample_quality.json is not a sample-quality record"):
        read_record(moved, parameters)
