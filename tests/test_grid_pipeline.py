"""AC-GAN-IRL, GAN-IRL and IRL on the grid: the env's moves, valid virtual sequences, the mix, tiny runs, errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from acganirl.cli import gridworld
from acganirl.errors import UserError
from acganirl.grid import (GridWorldEnv, MovePairScaler, chain_moves, decode_moves, decode_sequences, encode_cells,
                           make_grid_mdp, mix, mix_weights, move_code, observation_table, snap_cells, valid_steps)
from acganirl.grid.soft_planning import demo_visitation

UP, DOWN, LEFT, RIGHT = range(4)


def test_env_moves_by_the_argmax_and_stays_put_off_the_grid():
    mdp = make_grid_mdp(3)
    cell_reward = np.arange(9, dtype=np.float64)
    env = GridWorldEnv(mdp, cell_reward, length=4)
    obs, info = env.reset(options={"start_cell": 0})  # top-left corner
    np.testing.assert_allclose(obs, [0.0, 0.0])
    obs, reward, terminated, truncated, info = env.step(np.array([0.9, 0.1, -1.0, 0.2]))  # up: off the grid
    assert (info["cell"], info["move"], reward) == (0, UP, -1.0) and not (terminated or truncated)
    obs, reward, _, truncated, info = env.step(np.array([-1.0, 0.0, 0.3, 0.31]))  # right
    assert (info["cell"], info["move"], reward) == (1, RIGHT, 0.0) and not truncated
    np.testing.assert_allclose(obs, [0.0, 0.5])
    _, reward, _, truncated, info = env.step(np.array([0.5, 0.5, 0.5, 0.5]))  # a tie goes to the lowest index: up
    assert (info["cell"], info["move"], reward) == (1, UP, 1.0 - 1.0)
    assert truncated and not terminated  # L - 1 = 3 moves make an episode of 4 cells


def test_env_starts_from_its_start_cells_and_reads_its_observation_table():
    mdp = make_grid_mdp(4)
    env = GridWorldEnv(mdp, np.zeros(16), length=5, start_cells=[5, 10], observations=observation_table(mdp))
    starts = {env.reset(seed=seed)[1]["cell"] for seed in range(20)}
    assert starts == {5, 10}
    features = np.random.default_rng(0).uniform(size=(4, 4, 3))
    table = observation_table(mdp, "features", features)
    assert table.shape == (16, 3 * 5)
    np.testing.assert_allclose(table[0, 3:6], features[0, 0])  # up from the corner bumps: its own features
    np.testing.assert_allclose(table[0, 6:9], features[1, 0])  # down


def test_move_codes_cells_and_the_discriminators_action_scaling():
    mdp = make_grid_mdp(5)
    codes = move_code([UP, RIGHT])
    np.testing.assert_array_equal(codes, [[1, -1, -1, -1], [-1, -1, -1, 1]])
    np.testing.assert_array_equal(decode_moves(codes), [UP, RIGHT])
    states = np.arange(25)
    np.testing.assert_array_equal(snap_cells(mdp, encode_cells(mdp, states)), states)
    assert snap_cells(mdp, np.array([-3.0, 7.0])) == 4  # clipped into the grid: row 0, col 4
    scaler = MovePairScaler.from_data(np.zeros((3, 2)), -np.ones(4), np.ones(4))
    np.testing.assert_array_equal(np.asarray(scaler.actions(np.array([[0.2, 0.9, -0.4, 0.85]]))), [[-1, 1, -1, -1]])


def test_chained_and_decoded_sequences_are_valid_cell_sequences():
    mdp = make_grid_mdp(4)
    trajectories = chain_moves(mdp, [0, 15], [[UP, RIGHT, RIGHT], [DOWN, LEFT, UP]])
    np.testing.assert_array_equal(trajectories.states, [[0, 0, 1, 2], [15, 15, 14, 10]])
    assert valid_steps(mdp, trajectories.states).all()
    assert not valid_steps(mdp, np.array([[0, 2, 3]]))[0, 0]  # a jump of two cells
    rng = np.random.default_rng(0)
    samples = {"obs": rng.normal(0.5, 1.0, (20, 2)), "actions": rng.uniform(-1, 1, (20, 4 * 6))}
    decoded = decode_sequences(mdp, samples)
    assert decoded.states.shape == (20, 7) and valid_steps(mdp, decoded.states).all()


@pytest.mark.parametrize("share", [0.0, 0.3, 1.0])
def test_mixing_weights_give_the_virtual_share_at_every_step(share):
    real = np.tile(np.arange(5), (10, 1))
    virtual = np.tile(np.arange(5) + 10, (40, 1))
    states, weights = mix(real, virtual, share)
    assert states.shape == (50, 5) and weights.sum() == pytest.approx(1.0)
    assert weights[10:].sum() == pytest.approx(share)
    visits = np.asarray(demo_visitation(states, 16, weights))  # [L, S]
    np.testing.assert_allclose(visits[:, 10:].sum(axis=1), share, atol=1e-6)
    np.testing.assert_allclose(mix_weights(10, 0, 0.5), 0.1)  # no virtual trajectories: the demonstrations alone


EXPECTED_FILES = {"config.json", "provenance.json", "reward.csv", "reward.npy", "true_reward.csv",
                  "demonstrations.npy", "metrics.json", "figure4.png"}


@pytest.mark.parametrize("algo", ["ac-gan-irl", "gan-irl", "irl"])
def test_tiny_run_of_each_algorithm_writes_its_run_directory(tmp_path, algo, capsys):
    run_dir = tmp_path / algo
    gridworld(algo=algo, size=6, demos=3, length=8, seed=1, run_dir=run_dir, iterations=20, generator_steps=300,
              gan_steps=40, virtual=4)
    assert "Pearson" in capsys.readouterr().out
    files = {p.name for p in run_dir.iterdir()}
    assert EXPECTED_FILES <= files and (("virtual.npy" in files) == (algo != "irl"))
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for key in ("reward_correlation", "expected_value_difference", "greedy_agreement", "wall_time_s"):
        assert np.isfinite(metrics[key])
    assert np.load(run_dir / "reward.npy").shape == (6, 6)
    assert np.loadtxt(run_dir / "reward.csv", delimiter=",").shape == (6, 6)
    mdp = make_grid_mdp(6)
    if algo == "irl":
        assert metrics["generator_interactions"] == 0
        with pytest.raises(UserError, match="not empty: pass --overwrite"):
            gridworld(algo=algo, size=6, run_dir=run_dir)
        return
    virtual = np.load(run_dir / "virtual.npy")
    assert virtual.shape == (4, 8) and virtual.min() >= 0 and virtual.max() < 36
    assert valid_steps(mdp, virtual).all()
    assert metrics["virtual"]["valid_step_fraction"] == 1.0
    expected = 300 + 4 * 7 if algo == "ac-gan-irl" else 0  # adversarial training + D_vir's moves; the GAN takes none
    assert metrics["generator_interactions"] == expected


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "acganirl", "gridworld", *args], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("args, message", [
    (["--algo", "bc"], "unknown algorithm 'bc'"),
    (["--size", "1"], "grid size must be at least 2"),
    (["--algo", "gan-irl", "--virtual-share", "1.5"], "the virtual share must lie in [0, 1]"),
])
def test_bad_input_is_a_one_line_error(tmp_path, args, message):
    run_dir = tmp_path / "run"
    proc = run_cli(*args, "--run-dir", str(run_dir))
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("acganirl: error: ") and message in lines[0], proc.stderr
    assert not run_dir.exists()
