"""Vehicle forecasting: frames, grid paths, the planner, metrics, files, and the commands end to end."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acganirl.cli import main
from acganirl.errors import UserError
from acganirl.forecast.decoder import plan_polyline
from acganirl.forecast.experiment import DEFAULT_SCENE_FILE, DEFAULT_EXTENTS
from acganirl.forecast.grid import END, GridSpec, expert_path, padded_expert_paths, padded_plans, path_actions
from acganirl.forecast.metrics import (constant_velocity_forecast, ctrv_forecast, forecast_metrics, manoeuvres,
                                       offroad_rate)
from acganirl.forecast.model import RewardTrainConfig, SceneReward, check_reward_config, train_reward
from acganirl.forecast.planning import expected_visitation, plan_log_likelihood, sample_plans, soft_q_values
from acganirl.forecast.predict import SINGLE_GUESSES, kmeans, single_guesses
from acganirl.forecast.scenes import (heading_from_past, load_scene_splits, save_scene_splits, to_target_frame,
                                      to_world_frame)
from acganirl.forecast.virtual import SceneGridEnv, remove_loops
from acganirl.rundir import RunDir

GRID = GridSpec((-10.0, 40.0, -25.0, 25.0), 10)  # 5 m cells; the target sits in row 2, column 5


def test_frame_transforms_are_exact_inverses():
    rng = np.random.default_rng(0)
    points = rng.uniform(-2000, 2000, size=(50, 2))
    for origin, heading in [((1234.5, -876.25), 0.3), ((0.0, 0.0), -2.9), ((-50.0, 7.0), np.pi / 2)]:
        local = to_target_frame(points, origin, heading)
        np.testing.assert_allclose(to_world_frame(local, origin, heading), points, atol=1e-9)
    # heading pi/2 (moving along +y): a point 3 m further along +y is 3 m ahead, one at +x is on the right
    np.testing.assert_allclose(to_target_frame([[-50.0, 10.0], [-49.0, 7.0]], (-50.0, 7.0), np.pi / 2),
                               [[3.0, 0.0], [0.0, -1.0]], atol=1e-12)


def test_heading_reads_the_past_only():
    past = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])
    assert heading_from_past(past) == pytest.approx(np.pi / 4)
    assert heading_from_past(np.zeros((3, 2)), fallback=0.7) == 0.7  # standing still: the recorded heading


def test_expert_path_follows_the_trajectory():
    future = np.array([[4.0, 0.5], [9.0, 3.0], [17.0, 8.0], [26.0, 14.0], [33.0, 21.0]])
    path = expert_path(GRID, future)
    assert path[0] == GRID.start_cell
    moves = path_actions(GRID, path)  # raises unless every step is one cell ahead, back, left or right
    assert len(moves) == len(path) - 1
    rows, cols, inside = GRID.cell_rc(future)
    assert inside.all()
    assert path[-1] == rows[-1] * GRID.size + cols[-1]
    assert set((rows * GRID.size + cols).tolist()) <= set(path.tolist())  # every position's cell is on the path
    # it leaves the grid ahead after 40 m: the path ends at the last position inside (30 m: row 8)
    cut = expert_path(GRID, np.array([[10.0, 0.0], [30.0, 0.0], [55.0, 0.0], [35.0, 0.0]]))
    assert np.divmod(cut, GRID.size)[0].tolist() == [2, 3, 4, 5, 6, 7, 8]


def test_padded_paths_end_with_end_and_pad():
    cells, actions, lengths = padded_expert_paths(GRID, np.array([[[6.0, 0.0], [11.0, 0.0]]]), horizon=6)
    assert lengths.tolist() == [2]
    assert actions[0].tolist() == [0, 0, END, -1, -1, -1, -1]
    assert cells[0, :3].tolist() == [GRID.start_cell, GRID.start_cell + 10, GRID.start_cell + 20]
    assert (cells[0, 3:] == cells[0, 2]).all()


def test_pointwise_layers_shrink_the_encoders_reach():
    """Three 3 x 3 layers see 7 x 7 cells; with the last two per-cell (1 x 1) a cell's rewards depend on its 3 x 3
    neighbourhood only, and those layers are Dense layers on each cell's features."""
    inputs = jax.random.normal(jax.random.PRNGKey(0), (9, 9, 2))
    moved = inputs.at[4, 6].add(1.0)  # two cells right of the centre
    for pointwise, reaches in ((0, True), (2, False)):
        net = SceneReward((4, 4, 4), pointwise_layers=pointwise)
        params = net.init(jax.random.PRNGKey(1), inputs)
        shapes = [params["params"][f"Dense_{i}"]["kernel"].shape for i in range(3)]
        assert shapes == ([(18, 4), (36, 4), (36, 4)] if pointwise == 0 else [(18, 4), (4, 4), (4, 4)])
        (path, goal), (path2, goal2) = net.apply(params, inputs), net.apply(params, moved)
        changed = bool(jnp.abs(path[4, 4] - path2[4, 4]) + jnp.abs(goal[4, 4] - goal2[4, 4]) > 1e-6)
        assert changed == reaches
        assert not np.allclose(path[4, 5], path2[4, 5])  # a neighbour of the moved cell sees it either way
    for bad in (-1, 3):
        with pytest.raises(UserError, match="pointwise_layers must be between 0 and the 2 layers"):
            check_reward_config(RewardTrainConfig(widths=(8, 8), pointwise_layers=bad))


def test_soft_values_by_hand_on_two_by_two():
    path = jnp.array([[-1.0, -2.0], [-0.5, 0.0]])
    goal = jnp.array([[0.0, 1.0], [2.0, -1.0]])
    q, v = soft_q_values(path, goal, horizon=1)
    # t = 1: only END; t = 0 from cell (0, 0): END, ahead to (1, 0), left to (0, 1); back and right leave the grid
    assert float(v[1, 0, 1]) == pytest.approx(1.0)
    expected = np.log(np.exp(0.0) + np.exp(-1.0 + 2.0) + np.exp(-1.0 + 1.0))
    assert float(v[0, 0, 0]) == pytest.approx(expected, rel=1e-6)
    assert float(q[0, 1, 0, 0]) < -1e8 and float(q[0, 3, 0, 0]) < -1e8


def test_loss_gradient_is_the_visitation_difference():
    jax.config.update("jax_enable_x64", True)
    try:
        key = jax.random.PRNGKey(0)
        path = jax.random.normal(key, (10, 10), jnp.float64) * 0.5 - 0.3
        goal = jax.random.normal(jax.random.PRNGKey(1), (10, 10), jnp.float64)
        future = np.array([[4.0, 0.5], [9.0, 3.0], [17.0, 8.0], [26.0, 14.0]])
        cells, actions, lengths = padded_expert_paths(GRID, future[None], horizon=12)
        grads = jax.grad(lambda p, g: plan_log_likelihood(p, g, jnp.asarray(cells[0]), jnp.asarray(actions[0]), 12),
                         argnums=(0, 1))(path, goal)
        moves, ends = expected_visitation(path, goal, GRID.start_cell, 12)
        expert_moves = np.bincount(cells[0, : lengths[0]], minlength=100).reshape(10, 10)
        expert_end = np.zeros(100)
        expert_end[cells[0, lengths[0]]] = 1.0
        np.testing.assert_allclose(grads[0], expert_moves - np.asarray(moves), atol=1e-10)
        np.testing.assert_allclose(grads[1], expert_end.reshape(10, 10) - np.asarray(ends), atol=1e-10)
        assert float(ends.sum()) == pytest.approx(1.0, abs=1e-10)
    finally:
        jax.config.update("jax_enable_x64", False)


def _reference_log_likelihood(path, goal, cells, actions, horizon):
    """sum_t log pi_t(a_t | s_t) by the definition: time-indexed Q and V from a plain stacked logsumexp."""
    size = goal.shape[0]
    v, qs = goal, []
    for _ in range(horizon):
        pad_row, pad_col = jnp.full((1, size), -1e9, v.dtype), jnp.full((size, 1), -1e9, v.dtype)
        reach = [jnp.concatenate([v[1:], pad_row]), jnp.concatenate([pad_row, v[:-1]]),
                 jnp.concatenate([v[:, 1:], pad_col], 1), jnp.concatenate([pad_col, v[:, :-1]], 1)]
        q = jnp.stack([path + r for r in reach] + [goal])
        qs.insert(0, q)
        v = jax.scipy.special.logsumexp(q, axis=0)
    qs.append(jnp.stack([jnp.full_like(goal, -1e9)] * 4 + [goal]))
    q = jnp.stack(qs)  # [T + 1, 5, G, G]
    log_pi = q - jax.scipy.special.logsumexp(q, axis=1, keepdims=True)
    t = jnp.arange(horizon + 1)
    taken = log_pi[t, jnp.clip(actions, 0, END), cells // size, cells % size]
    return jnp.sum(jnp.where(actions >= 0, taken, 0.0), axis=-1)


def test_plan_likelihood_and_its_gradient_match_the_definition():
    jax.config.update("jax_enable_x64", True)
    try:
        path = jax.random.normal(jax.random.PRNGKey(7), (10, 10), jnp.float64) * 0.5 - 0.3
        goal = jax.random.normal(jax.random.PRNGKey(8), (10, 10), jnp.float64)
        futures = np.array([[[4.0, 0.5], [9.0, 3.0], [17.0, 8.0], [26.0, 14.0]],
                            [[1.0, 0.0], [2.0, -3.0], [2.0, -9.0], [0.0, -12.0]]])
        cells, actions, _ = map(jnp.asarray, padded_expert_paths(GRID, futures, horizon=12))
        ours = lambda p, g: plan_log_likelihood(p, g, cells, actions, 12)  # noqa: E731
        reference = lambda p, g: _reference_log_likelihood(p, g, cells, actions, 12)  # noqa: E731
        np.testing.assert_allclose(ours(path, goal), reference(path, goal), rtol=1e-10)
        weights = jnp.array([1.0, 0.3])  # two plans of one scene, weighted as a training batch weights them
        for a, b in zip(jax.grad(lambda p, g: weights @ ours(p, g), argnums=(0, 1))(path, goal),
                        jax.grad(lambda p, g: weights @ reference(p, g), argnums=(0, 1))(path, goal)):
            np.testing.assert_allclose(a, b, atol=1e-10)
    finally:
        jax.config.update("jax_enable_x64", False)


def test_sampled_plans_match_the_expected_end_distribution():
    path = jnp.full((10, 10), -0.4)
    goal = jax.random.normal(jax.random.PRNGKey(2), (10, 10))
    cells, lengths, _ = sample_plans(jax.random.PRNGKey(3), path, goal, GRID.start_cell, 12, 20_000)
    cells, lengths = np.asarray(cells), np.asarray(lengths)
    steps = np.diff(np.stack(np.divmod(cells, 10), -1), axis=1)
    assert (np.abs(steps).sum(-1) <= 1).all()  # one move at a time, then standing at the end cell
    ends = np.bincount(cells[np.arange(len(cells)), lengths], minlength=100) / len(cells)
    _, expected = expected_visitation(path, goal, GRID.start_cell, 12)
    assert np.abs(ends - np.asarray(expected).ravel()).max() < 0.015


def test_sampled_plans_carry_their_log_likelihood():
    path = jax.random.normal(jax.random.PRNGKey(4), (10, 10)) - 0.5
    goal = jax.random.normal(jax.random.PRNGKey(5), (10, 10))
    sampled = sample_plans(jax.random.PRNGKey(6), path, goal, GRID.start_cell, 12, 64)
    cells, lengths, log_probs = map(np.asarray, sampled)
    paths = [c[: n + 1] for c, n in zip(cells, lengths)]
    padded, actions, _ = padded_plans(paths, [path_actions(GRID, p) for p in paths], 12)
    np.testing.assert_array_equal(padded, cells)
    np.testing.assert_allclose(log_probs, plan_log_likelihood(path, goal, padded, actions, 12), rtol=1e-5, atol=1e-5)
    assert len(set(lengths.tolist())) > 1 and (log_probs < 0).all()


def test_single_guesses_pick_the_mode_the_likeliest_plan_and_the_mean():
    rng = np.random.default_rng(1)
    left = rng.normal((0.0, 3.0), 0.1, (30, 4, 2))
    right = rng.normal((0.0, -3.0), 0.1, (20, 4, 2))
    decoded = jnp.asarray(np.concatenate([left, right]), jnp.float32)
    log_probs = jnp.asarray(np.r_[np.full(30, -5.0), -1.0, np.full(19, -4.0)])  # one right plan is the likeliest
    largest = kmeans(decoded.reshape(50, -1), 2)[0][0].reshape(4, 2)
    guesses = {k: np.asarray(v) for k, v in single_guesses(decoded, log_probs, largest).items()}
    assert set(guesses) == set(SINGLE_GUESSES)
    np.testing.assert_allclose(guesses["largest-cluster"], left.mean(0), atol=1e-5)
    np.testing.assert_allclose(guesses["likeliest-plan"], right[0], atol=1e-6)
    np.testing.assert_allclose(guesses["sample-mean"], np.concatenate([left, right]).mean(0), atol=1e-5)
    assert abs(guesses["sample-mean"][:, 1]).max() < 1.0  # between the two modes: a path neither takes


def test_metrics_by_hand():
    future = np.array([[[1.0, 0.0], [2.0, 0.0]]])
    predictions = np.array([[[[1.0, 3.0], [2.0, 4.0]], [[1.0, 1.0], [2.0, 1.0]]]])  # errors (3, 4) and (1, 1)
    m = forecast_metrics(predictions, future, 2)
    assert m == {"minADE_2": 1.0, "minFDE_2": 1.0, "miss_rate_2": 0.0}
    m1 = forecast_metrics(predictions, future, 1)
    assert m1 == {"minADE_1": 3.5, "minFDE_1": 4.0, "miss_rate_1": 1.0}
    raster = np.zeros((1, 1, 4, 4), np.uint8)
    raster[0, 0, :, :2] = 1  # drivable where y < 0 over extent y in [-2, 2]
    on_road = np.array([[[[0.5, -1.0], [1.0, -1.5]], [[0.5, -1.0], [1.0, 1.0]], [[9.0, 9.0], [9.0, 9.0]]]])
    assert offroad_rate(on_road, raster, (0.0, 2.0, -2.0, 2.0)) == pytest.approx(1 / 3)  # far points: not judged


def test_physics_baselines_are_exact_on_their_own_motion():
    line = np.array([[[-4.0, 0.0], [-2.0, 0.0], [0.0, 0.0]]])
    np.testing.assert_allclose(constant_velocity_forecast(line, 0.5, 3)[0, 0], [[2, 0], [4, 0], [6, 0]])
    angles = np.array([-0.2, -0.1, 0.0])
    arc = np.stack([10 * np.sin(angles), 10 * (1 - np.cos(angles))], -1)[None]  # a left-turning circle of 10 m
    future = np.stack([10 * np.sin(0.1 * np.arange(1, 4)), 10 * (1 - np.cos(0.1 * np.arange(1, 4)))], -1)
    np.testing.assert_allclose(ctrv_forecast(arc, 0.5, 3)[0, 0], future, atol=1e-9)


def test_manoeuvre_labels():
    past = np.array([[[-2.0, 0.0], [-1.0, 0.0], [0.0, 0.0]]] * 3)
    straight = np.stack([np.arange(1.0, 7.0), np.zeros(6)], -1)
    lane_change = np.stack([np.arange(1.0, 7.0), np.minimum(np.arange(6.0), 3.5)], -1)
    turn = np.stack([np.ones(6), np.arange(1.0, 7.0)], -1)
    assert manoeuvres(np.stack([straight, lane_change, turn]), past).tolist() == [0, 1, 2]


def test_kmeans_finds_separated_groups():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0.0, 0.1, (60, 4)), rng.normal(5.0, 0.1, (40, 4))
    means, sizes = kmeans(jnp.asarray(np.concatenate([a, b])), 2)
    assert np.asarray(sizes).tolist() == [60, 40]  # ordered by size
    np.testing.assert_allclose(np.asarray(means), [a.mean(0), b.mean(0)], atol=1e-5)


def test_plan_polyline_spacing():
    centres = jnp.asarray(GRID.centres().reshape(-1, 2))
    start = GRID.start_cell
    cells = jnp.array([start, start + 10, start + 20, start + 20, start + 20])
    line = np.asarray(plan_polyline(centres, cells, 2, n_points=5))
    np.testing.assert_allclose(line[0], [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(line[-1], np.asarray(centres[start + 20]), atol=1e-5)
    corners = np.array([[0.0, 0.0], centres[start + 10], centres[start + 20]])
    first, second = np.linalg.norm(np.diff(corners, axis=0), axis=-1)
    for i, point in enumerate(line):  # evenly spaced by arc length along (0, 0) -> centre -> centre
        s = (first + second) * i / 4
        expected = corners[0] + (corners[1] - corners[0]) * s / first if s <= first else \
            corners[1] + (corners[2] - corners[1]) * (s - first) / second
        np.testing.assert_allclose(point, expected, atol=1e-5)


def test_scene_grid_env_and_loop_removal():
    inputs = np.zeros((2, 3, 3, 2), np.float32)
    env = SceneGridEnv(inputs, start_cell=4, horizon=5)
    env.reset(options={"scene": 1})
    _, _, terminated, _, info = env.step(np.array([1, 0, 0, 0, 0.0]))  # ahead: row 1 -> row 2
    assert info["cell"] == 7 and not terminated
    _, _, terminated, _, info = env.step(np.array([1, 0, 0, 0, 0.0]))  # ahead again would leave: counts as END
    assert terminated and info["action"] == END and info["cell"] == 7
    cells, moves = remove_loops([4, 7, 8, 5, 4, 3], [0, 2, 1, 3, 3])
    assert cells == [4, 3] and moves == [3]


@pytest.fixture(scope="module")
def tiny_scene_file(tmp_path_factory):
    splits = load_scene_splits(DEFAULT_SCENE_FILE)
    rng = np.random.default_rng(0)
    small = {name: s.subset(np.sort(rng.choice(len(s), size=48, replace=False))) for name, s in splits.items()}
    test = splits["test"]
    turning = np.flatnonzero(manoeuvres(test.future, test.past) > 0)[:8]  # the subset table needs some
    small["test"] = test.subset(np.union1d(turning, rng.choice(len(test), size=40, replace=False)))
    path = tmp_path_factory.mktemp("scenes") / "tiny.npz"
    save_scene_splits(path, small)
    return path


def test_embedded_scene_file_holds_every_scenario_and_manoeuvre():
    splits = load_scene_splits(DEFAULT_SCENE_FILE)
    assert sum(len(s) for s in splits.values()) >= 5000
    for scenes in splits.values():
        assert set(scenes.scenario_names) == {"highway", "merge", "roundabout", "intersection"}
        assert set(np.unique(scenes.scenario)) == {0, 1, 2, 3}
        assert scenes.raster is not None and scenes.raster.shape[1:] == (2, 50, 50)
    kinds = np.bincount(manoeuvres(splits["test"].future, splits["test"].past), minlength=3)
    assert kinds[1] > 0 and kinds[2] > 0  # lane changes and turns, not only straight driving
    grid = GridSpec(DEFAULT_EXTENTS["highway-env"], 25)
    assert np.mean(grid.cell_rc(splits["test"].future[:, -1])[2]) >= 0.95


def test_scene_file_errors_are_one_line(tmp_path, tiny_scene_file):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    for path, pattern in [(bad, "not a readable .npz"), (tmp_path / "missing.npz", "does not exist")]:
        with pytest.raises(UserError, match=pattern) as err:
            load_scene_splits(path)
        assert "\n" not in str(err.value)
    splits = load_scene_splits(tiny_scene_file)
    broken = dict(splits)
    future = splits["train"].future.copy()
    future[3, 2, 0] = np.nan
    from dataclasses import replace
    broken["train"] = replace(splits["train"], future=future)
    save_scene_splits(tmp_path / "nan.npz", broken)
    with pytest.raises(UserError, match="future holds NaN"):
        load_scene_splits(tmp_path / "nan.npz")


def test_reward_training_resumes_where_it_stopped(tmp_path, tiny_scene_file):
    from acganirl.forecast.features import scene_inputs

    scenes = load_scene_splits(tiny_scene_file)["train"]
    grid = GridSpec(DEFAULT_EXTENTS["highway-env"], 25)
    inputs = scene_inputs(scenes, grid)
    cells, actions, _ = padded_expert_paths(grid, scenes.future, 40)
    config = RewardTrainConfig(epochs=2, batch_size=16, widths=(8, 8), log_every=1)
    straight, _ = train_reward(inputs, cells[:, None], actions[:, None], config, log=lambda s: None)
    run = RunDir.create(tmp_path / "run", {})
    from dataclasses import replace
    train_reward(inputs, cells[:, None], actions[:, None], replace(config, epochs=1), log=lambda s: None, run=run,
                 checkpoint_every=1)
    messages = []
    resumed, history = train_reward(inputs, cells[:, None], actions[:, None], config, log=messages.append, run=run,
                                    checkpoint_every=1)
    assert messages[0].startswith("resuming reward training at epoch 1")
    for a, b in zip(jax.tree_util.tree_leaves(straight), jax.tree_util.tree_leaves(resumed)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-6)
    assert [row["step"] for row in history] == [1, 2, 3, 4, 5, 6]  # 3 steps per epoch, none repeated
    assert len((run.path / "training.csv").read_text().strip().splitlines()) == 1 + 6


FORECAST_TINY = ["--reward.epochs", "2", "--reward.widths", "8", "8", "--decoder.epochs", "2", "--reward.batch-size", "16"]


def test_forecast_commands_end_to_end(tmp_path, tiny_scene_file, capsys):
    run = tmp_path / "run"
    assert main(["forecast", "train", "--run-dir", str(run), "--data.scenes", str(tiny_scene_file), *FORECAST_TINY]) == 0
    assert (run / "training.csv").is_file()
    recorded = json.loads((run / "config.json").read_text())
    assert (tuple(recorded["extent"]), recorded["grid_size"]) == (DEFAULT_EXTENTS["highway-env"], 25)  # as used
    out = tmp_path / "eval"
    assert main(["forecast", "eval", str(run), "--out", str(out), "--samples", "20"]) == 0
    table = (out / "results.md").read_text()
    for row in ("constant velocity", "CTRV", "| model ", "lane change / turn", "minADE_5"):
        assert row in table
    result = json.loads((out / "eval.json").read_text())
    rows = result["rows"]
    assert len(rows) == 6 and all(np.isfinite(r["minADE_5"]) for r in rows)
    assert "the best single guess (K = 1 above: largest-cluster)" in table
    singles = {(r["subset"], r["method"], r["single_guess"]): r for r in result["single_guess_rows"]}
    assert {g for _, m, g in singles if m == "model"} == set(SINGLE_GUESSES)
    chosen = next(r for r in rows if r["subset"] == "all" and r["method"] == "model")
    assert chosen["minADE_1"] == singles["all", "model", "largest-cluster"]["minADE_1"]
    assert singles["all", "constant velocity", "-"]["minADE_1"] == next(
        r["minADE_1"] for r in rows if r["subset"] == "all" and r["method"] == "constant velocity")
    assert (out / "single_guess.csv").read_text().startswith("subset,method,single_guess,scenes,minADE_1")
    assert (out / "figure5.png").stat().st_size > 10_000
    assert main(["forecast", "eval", str(tmp_path / "nothing"), "--out", str(out)]) == 2
    assert "is not a run directory" in capsys.readouterr().err


def test_virtual_plans_are_valid_grid_paths_and_count_their_interactions(tiny_scene_file):
    from acganirl.config import AgentConfig
    from acganirl.forecast.features import scene_inputs
    from acganirl.forecast.virtual import VirtualConfig, virtual_plans

    scenes = load_scene_splits(tiny_scene_file)["train"]
    grid = GridSpec(DEFAULT_EXTENTS["highway-env"], 25)
    inputs = scene_inputs(scenes, grid)
    cells, actions, _ = padded_expert_paths(grid, scenes.future, 40)
    base = VirtualConfig()
    config = VirtualConfig(train=base.train.replace(total_steps=400, learning_starts=200, train_every=100,
                                                    agent=AgentConfig(hidden=(16, 16), batch_size=32)))
    (v_cells, v_actions, v_lengths), info = virtual_plans(inputs, cells, actions, grid.start_cell, 40, config, seed=0)
    assert info["generator_interactions"] == 400 and info["virtual_interactions"] >= len(scenes)
    assert v_cells.shape[0] == v_actions.shape[0] == len(v_lengths) == len(scenes)
    size = grid.size
    for path, n in zip(v_cells, v_lengths):  # n moves: n + 1 cells
        steps = np.abs(np.diff(np.stack(np.divmod(path[: n + 1], size)), axis=1)).sum(0)
        assert np.all(steps == 1)  # every move is to a 4-neighbour
        assert len(set(path[: n + 1].tolist())) == n + 1  # loops were cut


@pytest.mark.slow
def test_forecast_commands_with_virtual_plans(tmp_path, tiny_scene_file):
    common = ["--data.scenes", str(tiny_scene_file), *FORECAST_TINY]
    run, virtual = tmp_path / "run", tmp_path / "run-virtual"
    assert main(["forecast", "train", "--run-dir", str(run), *common]) == 0
    assert main(["forecast", "train", "--run-dir", str(virtual), "--virtual", "--generator.train.total-steps", "600",
                 "--generator.train.learning-starts", "200", "--generator.train.train-every", "100", *common]) == 0
    summary = json.loads((virtual / "summary.json").read_text())
    assert summary["generator"]["generator_interactions"] == 600 and summary["virtual"] is True
    assert (virtual / "virtual_plans.npz").is_file()
    out = tmp_path / "eval"
    assert main(["forecast", "eval", str(run), str(virtual), "--out", str(out), "--samples", "20"]) == 0
    assert "model + virtual" in (out / "results.md").read_text()
    rows = json.loads((out / "eval.json").read_text())["rows"]
    assert len(rows) == 8 and all(np.isfinite(r["minADE_5"]) for r in rows)


def test_highway_recording_is_seeded_and_valid():
    from acganirl.forecast.highway_scenes import SCENARIOS, Scenario, raster_pixel_centres, record_scenario

    short = Scenario(SCENARIOS["merge"].env_id, episodes=1, stride=4, seconds=12.0)
    first, again = record_scenario("merge", short, 0, seed=3), record_scenario("merge", short, 0, seed=3)
    assert len(first) > 0
    first.validate()
    np.testing.assert_array_equal(first.future, again.future)
    np.testing.assert_array_equal(first.raster, again.raster)
    assert first.raster[:, 0].any() and first.raster.max() == 1  # some road around every target
    distance = np.linalg.norm(raster_pixel_centres(), axis=-1)
    row, col = np.unravel_index(distance.argmin(), distance.shape)
    assert first.raster[:, 0, row, col].all()  # the pixel under the target is drivable


def test_sources_without_splits_are_split_without_sharing_recordings(tmp_path):
    from acganirl.forecast.experiment import DataConfig, load_splits

    rng = np.random.default_rng(0)
    for name in ("a", "b", "c"):  # three recordings of walkers: split by recording
        rows = []
        for agent in range(6):
            p, v = rng.uniform(-5, 5, 2), rng.normal(0, 1, 2)
            rows += [f"{t * 10} {agent} {p[0] + v[0] * 0.4 * t:.3f} {p[1] + v[1] * 0.4 * t:.3f}" for t in range(30)]
        (tmp_path / f"{name}.txt").write_text("\n".join(rows) + "\n")
    cache = str(tmp_path / "cache")
    splits = load_splits(DataConfig(text=str(tmp_path), frame_step=10, dt=0.4, n_past=8, n_future=12,
                                    cache_dir=cache), seed=0)
    episodes = [set(np.unique(splits[s].episode).tolist()) for s in ("train", "val", "test")]
    assert all(len(e) == 1 for e in episodes) and len(set.union(*episodes)) == 3
    one = load_splits(DataConfig(text=str(tmp_path / "a.txt"), frame_step=10, dt=0.4, n_past=8, n_future=12,
                                 cache_dir=cache), 0)
    sizes = [len(one[s]) for s in ("train", "val", "test")]  # one recording: 70 / 15 / 15 in cutting order
    assert sum(sizes) == 6 * 10 and sizes == [42, 9, 9]
    with pytest.raises(UserError, match="give one data source"):
        load_splits(DataConfig(text="x", nuscenes="y"), 0)


def test_reward_training_stops_without_progress_and_keeps_the_best_epoch(tiny_scene_file):
    from acganirl.forecast.features import scene_inputs

    splits = load_scene_splits(tiny_scene_file)
    grid = GridSpec(DEFAULT_EXTENTS["highway-env"], 25)
    inputs, val_inputs = scene_inputs(splits["train"], grid), scene_inputs(splits["val"], grid)
    cells, actions, _ = padded_expert_paths(grid, splits["train"].future, 40)
    val_cells, val_actions, _ = padded_expert_paths(grid, splits["val"].future, 40)
    validation = (val_inputs, val_cells[:, None], val_actions[:, None])
    frozen = RewardTrainConfig(epochs=50, batch_size=16, widths=(8, 8), learning_rate=0.0, patience=3)
    _, history = train_reward(inputs, cells[:, None], actions[:, None], frozen, validation=validation,
                              log=lambda s: None)
    val_rows = [h for h in history if h["val_nll"] != ""]
    assert len(val_rows) == 4  # epoch 1 is the lowest; 3 more without a lower one, then it stops
    learning = RewardTrainConfig(epochs=4, batch_size=16, widths=(8, 8), learning_rate=3e-3, patience=0)
    kept, history = train_reward(inputs, cells[:, None], actions[:, None], learning, validation=validation,
                                 log=lambda s: None)
    from acganirl.forecast.model import SceneReward, make_loss
    loss = make_loss(SceneReward((8, 8)), 40)
    kept_nll = float(loss(kept, val_inputs, val_cells[:, None], val_actions[:, None],
                          np.ones((len(val_inputs), 1), np.float32)))
    assert kept_nll == pytest.approx(min(h["val_nll"] for h in history if h["val_nll"] != ""), rel=1e-4)


def test_highway_tracks_never_jump_between_vehicles():
    """Intersection vehicles leave and new ones spawn: a track must stay one vehicle's (no teleport)."""
    from acganirl.forecast.highway_scenes import SCENARIOS, Scenario, record_scenario

    short = Scenario(SCENARIOS["intersection"].env_id, episodes=1, stride=2, seconds=30.0)
    scenes = record_scenario("intersection", short, 0, seed=1)
    track = np.concatenate([scenes.past, scenes.future], axis=1)
    steps = np.linalg.norm(np.diff(track, axis=1), axis=-1)
    assert len(scenes) > 20 and steps.max() < 15.0  # 30 m/s at 0.5 s steps; a jump to another vehicle is far more
