"""The few-demo section: a curve's scores by hand, a row's curve over its phases, and the section end to end on
synthetic outcomes (no training): its CSVs, rliable's IQM and interval, and its figure."""

import csv
from pathlib import Path

import numpy as np
import pytest
from rliable import metrics

from acganirl.bench.normalised_section import CurveScores, curve_scores, normalised_section, row_curve
from acganirl.bench.records import Outcome
from acganirl.bench.runspec import RunSpec
from acganirl.bench.suites import Setting, Suite
from acganirl.normalise import random_return
from acganirl.pipeline_config import PipelineConfig
from acganirl.summary import PolicyResult, RunSummary

SETTING = "1 episode"
ENVS = ("Hopper-v5", "Walker2d-v5")
SPREAD = 1000.0
"""Each synthetic run's R_expert is its env's R_random + SPREAD, so that a normalised value n is R_random + SPREAD n."""
X = [1000, 2000, 3000, 4000, 5000, 6000, 7000]
BASE = [0.0, 0.2, 0.4, 0.6, 0.85, 1.0, 0.7]
"""An IRL run's normalised curve before its offset: its last five average 0.71."""
OFFSET = {"Hopper-v5": lambda seed: 0.1 * seed, "Walker2d-v5": lambda seed: -0.4 + 0.05 * seed}
BC = {"Hopper-v5": (0.5, 0.6, 0.95), "Walker2d-v5": (0.2, 0.3, 0.4)}
"""Each bc seed's one normalised evaluation."""


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def make_outcome(algo: str, env_id: str, seed: int, evaluations: list[tuple[str, float, float]],
                 expert_return: float, status: str = "finished", setting: str = SETTING) -> Outcome:
    """An outcome as :func:`~acganirl.bench.records.load_outcomes` reads it: ``evaluations`` are (phase,
    interactions, return) rows of its ``metrics.csv``, as strings."""
    config = PipelineConfig(algo=algo, env_id=env_id, seed=seed)
    key = f"{algo}-{env_id}-{seed}-{setting}"
    spec = RunSpec(algo, env_id, seed, setting, config, key)
    if status != "finished":
        return Outcome(spec, Path("/store") / key, status, error="boom")
    summary = RunSummary(algo=algo, env_id=env_id, seed=seed, budget=7000, expert_return=expert_return,
                         expert_fraction=1.0, eval_every=1000, total_interactions=7000,
                         phase_interactions={}, phase_wall_time_s={},
                         policy=PolicyResult(None, None, False, "not reached within 7000", None, None, 0))
    rows = [{"phase": phase, "interactions": str(x), "eval_return_mean": str(r)} for phase, x, r in evaluations]
    return Outcome(spec, Path("/store") / key, "finished", summary, evaluations=rows)


def irl_outcome(env_id: str, seed: int, status: str = "finished") -> Outcome:
    low = random_return(env_id)
    curve = [("irl", x, low + SPREAD * (n + OFFSET[env_id](seed))) for x, n in zip(X, BASE)]
    return make_outcome("irl", env_id, seed, curve, low + SPREAD, status)


def bc_outcome(env_id: str, seed: int) -> Outcome:
    low = random_return(env_id)
    return make_outcome("bc", env_id, seed, [("bc", 0, low + SPREAD * BC[env_id][seed])], low + SPREAD)


def suite(envs=ENVS) -> Suite:
    return Suite(name="few", algos=("irl", "bc"), envs=envs, seeds=(0, 1, 2), settings=(Setting(SETTING),))


# --- curve_scores ----------------------------------------------------------------------------------
def test_a_curves_scores_by_hand():
    # R_random 10, R_expert 110: normalised 0, 0.5, 0.9, 1.0, 0.8, 0.95, 1.0.
    points = [(0, 10), (100, 60), (300, 100), (400, 110), (600, 90), (700, 105), (1000, 110)]
    scores = curve_scores(points, random_return=10.0, expert_return=110.0)
    assert scores.final == pytest.approx((0.9 + 1.0 + 0.8 + 0.95 + 1.0) / 5)
    assert scores.final_expert_ratio == pytest.approx((100 + 110 + 90 + 105 + 110) / 5 / 110)
    assert scores.best == pytest.approx(1.0)
    trapezoids = (0 + 0.5) / 2 * 100 + (0.5 + 0.9) / 2 * 200 + (0.9 + 1.0) / 2 * 100 + (1.0 + 0.8) / 2 * 200 \
        + (0.8 + 0.95) / 2 * 100 + (0.95 + 1.0) / 2 * 300
    assert trapezoids / 1000 == pytest.approx(0.82) and scores.area == pytest.approx(0.82)
    assert scores.interactions_to_90 == 300  # exactly 0.9 counts


def test_a_curve_that_never_reaches_the_threshold_and_one_shorter_than_the_last_five():
    scores = curve_scores([(0, 10), (100, 60), (200, 90)], random_return=10.0, expert_return=110.0)
    assert scores.interactions_to_90 is None
    assert scores.final == pytest.approx((0 + 0.5 + 0.8) / 3)
    assert curve_scores([(0, 10), (100, 60)], 10.0, 110.0, threshold=0.5).interactions_to_90 == 100
    assert curve_scores([(0, 10), (100, 60), (200, 110)], 10.0, 110.0, last=2).final == pytest.approx(0.75)


def test_a_single_evaluation_is_every_score():
    assert curve_scores([(500, 60)], random_return=10.0, expert_return=110.0) == CurveScores(
        final=0.5, best=0.5, area=0.5, interactions_to_90=None, final_expert_ratio=60 / 110)


# --- row_curve -------------------------------------------------------------------------------------
def test_the_ac_gan_irl_row_is_its_generator_then_pi_k_and_generator_only_the_generator_alone():
    o = make_outcome("ac-gan-irl", "Hopper-v5", 0, [("generator", 1000, 5.0), ("generator", 2000, 7.0),
                                                    ("irl", 4000, 1.0), ("irl", 5000, 9.0)], 10.0)
    assert row_curve(o, "ac-gan-irl") == [(1000.0, 5.0), (2000.0, 7.0), (4000.0, 1.0), (5000.0, 9.0)]
    assert row_curve(o, "generator-only") == [(1000.0, 5.0), (2000.0, 7.0)]


def test_the_gan_irl_and_bc_rows():
    gan = make_outcome("gan-irl", "Hopper-v5", 0, [("irl", 1000, 3.0), ("irl", 2000, 4.0)], 10.0)
    assert row_curve(gan, "gan-irl") == [(1000.0, 3.0), (2000.0, 4.0)]
    bc = make_outcome("bc", "Hopper-v5", 0, [("bc", 0, 8.5)], 10.0)
    assert row_curve(bc, "bc") == [(0.0, 8.5)]


# --- the section end to end ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def section(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    outcomes = [make(env_id, seed) for env_id in ENVS for make in (irl_outcome, bc_outcome) for seed in range(3)]
    state = np.random.get_state()
    text = normalised_section(suite(), outcomes, out)
    after = np.random.get_state()
    return out, text, state, after


def test_the_runs_csv_holds_each_runs_scores(section):
    out, _, _, _ = section
    rows = read_csv(out / "normalised.csv")
    assert len(rows) == 12 and list(rows[0])[:5] == ["env", "setting", "row", "algo", "seed"]
    (hopper1,) = [r for r in rows if r["env"] == "Hopper-v5" and r["row"] == "irl" and r["seed"] == "1"]
    low = random_return("Hopper-v5")
    # normalised 0.1, 0.3, 0.5, 0.7, 0.95, 1.1, 0.8 at 1,000 ... 7,000 interactions
    assert float(hopper1["final"]) == pytest.approx((0.5 + 0.7 + 0.95 + 1.1 + 0.8) / 5)
    assert float(hopper1["area"]) == pytest.approx(1000 * (0.1 / 2 + 0.3 + 0.5 + 0.7 + 0.95 + 1.1 + 0.8 / 2) / 6000)
    assert float(hopper1["best"]) == pytest.approx(1.1)
    assert hopper1["interactions_to_90"] == "5000"
    assert float(hopper1["final_expert_ratio"]) == pytest.approx((low + SPREAD * 0.81) / (low + SPREAD))
    assert float(hopper1["random_return"]) == low and float(hopper1["expert_return"]) == low + SPREAD
    (walker0,) = [r for r in rows if r["env"] == "Walker2d-v5" and r["row"] == "irl" and r["seed"] == "0"]
    assert walker0["interactions_to_90"] == "" and float(walker0["final"]) == pytest.approx(0.31)
    (bc2,) = [r for r in rows if r["env"] == "Hopper-v5" and r["row"] == "bc" and r["seed"] == "2"]
    assert bc2["interactions_to_90"] == "0"
    assert float(bc2["final"]) == float(bc2["area"]) == float(bc2["best"])
    assert float(bc2["final"]) == pytest.approx(0.95)


def test_the_per_env_table(section):
    _, text, _, _ = section
    hopper = text.split("### Hopper-v5")[1].split("###")[0]
    (irl,) = [line for line in hopper.splitlines() if line.startswith("| irl ")]
    assert "3/3" in irl and "0.81 ± 0.08" in irl and "5,000 (3 of 3 reached)" in irl and "s2 0.91" in irl
    walker = text.split("### Walker2d-v5")[1].split("###")[0]
    (irl,) = [line for line in walker.splitlines() if line.startswith("| irl ")]
    assert "median unreached (0 of 3 reached)" in irl


def test_the_aggregate_is_rliables_iqm_with_an_interval_around_it(section):
    out, text, _, _ = section
    rows = {(r["row"], r["metric"]): r for r in read_csv(out / "normalised_aggregate.csv")}
    assert set(rows) == {("irl", "IQM"), ("irl", "mean"), ("bc", "IQM"), ("bc", "mean")}
    finals = np.array([[0.71, 0.31], [0.81, 0.36], [0.91, 0.41]])  # seeds x (Hopper, Walker2d)
    iqm = rows[("irl", "IQM")]
    assert metrics.aggregate_iqm(finals) == pytest.approx(0.5725)  # the middle four of six: (.36 + .41 + .71 + .81) / 4
    assert float(iqm["point"]) == pytest.approx(metrics.aggregate_iqm(finals))
    assert float(rows[("irl", "mean")]["point"]) == pytest.approx(0.585)
    bc_finals = np.array([BC[e] for e in ENVS]).T
    assert float(rows[("bc", "IQM")]["point"]) == pytest.approx(metrics.aggregate_iqm(bc_finals))
    for r in rows.values():
        assert float(r["ci_low"]) <= float(r["point"]) <= float(r["ci_high"])
        assert r["runs_per_task"] == "3" and r["tasks"] == "Hopper-v5;Walker2d-v5" and r["setting"] == SETTING
    assert float(iqm["ci_low"]) < float(iqm["point"]) < float(iqm["ci_high"])
    assert "3 (seeds 0, 1, 2)" in text


def test_the_figure_is_written_and_the_global_rng_restored(section):
    out, text, before, after = section
    assert (out / "figures" / "normalised-1_episode.png").stat().st_size > 10_000
    assert "(figures/normalised-1_episode.png)" in text
    assert all(np.array_equal(a, b) for a, b in zip(before, after))


def test_the_bootstrap_is_reproducible(section, tmp_path):
    out, _, _, _ = section
    outcomes = [make(env_id, seed) for env_id in ENVS for make in (irl_outcome, bc_outcome) for seed in range(3)]
    np.random.seed(123)
    normalised_section(suite(), outcomes, tmp_path)
    assert (tmp_path / "normalised_aggregate.csv").read_text() == (out / "normalised_aggregate.csv").read_text()


def test_the_aggregate_takes_the_seeds_finished_on_every_task_and_names_the_tasks_left_out(tmp_path):
    outcomes = [irl_outcome("Hopper-v5", seed) for seed in range(3)]
    outcomes += [irl_outcome("Walker2d-v5", seed, status="failed" if seed == 1 else "finished") for seed in range(3)]
    outcomes += [make_outcome("irl", "Pendulum-v1", 0, [("irl", 1000, -900.0)], -150.0)]  # no R_random recorded
    text = normalised_section(suite(envs=(*ENVS, "Pendulum-v1")), outcomes, tmp_path)
    rows = {r["metric"]: r for r in read_csv(tmp_path / "normalised_aggregate.csv")}
    assert rows["IQM"]["runs_per_task"] == "2" and rows["IQM"]["tasks"] == "Hopper-v5;Walker2d-v5"
    finals = np.array([[0.71, 0.31], [0.91, 0.41]])  # seeds 0 and 2
    assert float(rows["IQM"]["point"]) == pytest.approx(metrics.aggregate_iqm(finals))
    assert "no random-policy return recorded for Pendulum-v1" in text
    (line,) = [line for line in text.split("### Over tasks")[1].splitlines() if line.startswith("| irl ")]
    assert "2 (seeds 0, 2)" in line and line.rstrip(" |").endswith("Pendulum-v1")
    assert "2/3" in text.split("### Walker2d-v5")[1].split("###")[0]


def test_one_task_gives_the_per_task_table_only_and_no_finished_run_no_section(tmp_path):
    text = normalised_section(suite(envs=("Hopper-v5",)), [irl_outcome("Hopper-v5", seed) for seed in range(2)],
                              tmp_path)
    assert "per task only (1 task)" in text and read_csv(tmp_path / "normalised_aggregate.csv") == []
    assert normalised_section(suite(), [irl_outcome("Hopper-v5", 0, status="failed")], tmp_path / "none") == ""


def test_one_common_seed_gives_the_aggregate_without_an_interval(tmp_path):
    outcomes = [irl_outcome(env_id, 0) for env_id in ENVS]
    text = normalised_section(suite(), outcomes, tmp_path)
    rows = {r["metric"]: r for r in read_csv(tmp_path / "normalised_aggregate.csv")}
    finals = np.array([[0.71, 0.31]])  # seed 0 on (Hopper, Walker2d)
    assert float(rows["IQM"]["point"]) == pytest.approx(metrics.aggregate_iqm(finals))
    assert rows["IQM"]["ci_low"] == rows["IQM"]["ci_high"] == "" and rows["IQM"]["runs_per_task"] == "1"
    (line,) = [line for line in text.split("### Over tasks")[1].splitlines() if line.startswith("| irl ")]
    assert f"{metrics.aggregate_iqm(finals):.2f} (one seed: no interval)" in line and "[" not in line
    assert (tmp_path / "figures" / "normalised-1_episode.png").stat().st_size > 10_000
