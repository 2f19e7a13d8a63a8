"""Bad input on the command line: one line naming the problem, exit code 2, no traceback, nothing left behind."""

import subprocess
import sys

import numpy as np
import pytest

from acganirl.demos import from_episodes


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "acganirl", *args], capture_output=True, text=True, timeout=300, cwd=cwd)


def assert_one_line_error(proc, message):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert "Traceback" not in proc.stderr
    assert len(lines) == 1 and lines[0].startswith("acganirl: error: "), proc.stderr
    assert message in lines[0], lines[0]


@pytest.fixture
def demo_file(tmp_path):
    rng = np.random.default_rng(0)
    states = rng.normal(size=(6, 4))
    episode = {"obs": states[:-1], "next_obs": states[1:], "actions": rng.uniform(-1, 1, (5, 1)), "rewards": np.ones(5),
               "terminated": [False] * 4 + [True], "truncated": [False] * 5}
    return from_episodes("InvertedPendulum-v5", [episode]).save(tmp_path / "demos.npz")


def test_unknown_env_leaves_no_run_dir(tmp_path):
    run_dir = tmp_path / "run"
    assert_one_line_error(run_cli("rl", "--env-id", "NoSuchEnv-v0", "--run-dir", str(run_dir)),
                          "unknown environment 'NoSuchEnv-v0'")
    assert not run_dir.exists()


def test_discrete_action_space(tmp_path):
    assert_one_line_error(run_cli("rl", "--env-id", "CartPole-v1", "--run-dir", str(tmp_path / "r")),
                          "has a Discrete action space")


def test_missing_and_corrupt_demo_files(tmp_path, demo_file):
    assert_one_line_error(run_cli("demos-info", str(tmp_path / "absent.npz")), "does not exist")
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(demo_file.read_bytes()[:100])
    assert_one_line_error(run_cli("demos-info", str(corrupt)), "is corrupt")


def test_demo_file_for_another_env(demo_file):
    assert_one_line_error(run_cli("demos-info", str(demo_file), "--env", "Hopper-v5"),
                          "are for InvertedPendulum-v5, not Hopper-v5")


def test_demo_file_with_nan(tmp_path, demo_file):
    with np.load(demo_file) as data:
        arrays = dict(data)
    arrays["rewards"][2] = np.nan
    bad = tmp_path / "nan.npz"
    np.savez(bad, **arrays)
    assert_one_line_error(run_cli("demos-info", str(bad)), "rewards has 1 non-finite values")


def test_missing_checkpoint_and_missing_run_dir(tmp_path):
    assert_one_line_error(run_cli("rl", "--resume", str(tmp_path / "nowhere")), "is not a run directory")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.json").write_text('{"env_id": "Pendulum-v1"}')
    assert_one_line_error(run_cli("rl", "--resume", str(run_dir)), "no checkpoint in")
    (run_dir / "checkpoint.pkl").write_bytes(b"not a pickle")
    assert_one_line_error(run_cli("rl", "--resume", str(run_dir)), "is corrupt")
    (run_dir / "config.json").write_text('{"env_id": "Pendulum-v1", "no_such_field": 1}')
    assert_one_line_error(run_cli("rl", "--resume", str(run_dir)), "is not a training config")
    (run_dir / "config.json").write_text("{broken")
    assert_one_line_error(run_cli("rl", "--resume", str(run_dir)), "is not valid JSON")


def test_missing_and_corrupt_expert_file(tmp_path):
    assert_one_line_error(run_cli("evaluate", str(tmp_path / "absent.msgpack")), "does not exist")
    corrupt = tmp_path / "bad.msgpack"
    corrupt.write_bytes(b"\x00\x01garbage")
    assert_one_line_error(run_cli("evaluate", str(corrupt)), "is corrupt")


def test_non_empty_run_dir_is_not_overwritten(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "keep.txt").write_text("mine")
    assert_one_line_error(run_cli("rl", "--env-id", "Pendulum-v1", "--run-dir", str(run_dir)), "is not empty")
    assert (run_dir / "keep.txt").read_text() == "mine" and len(list(run_dir.iterdir())) == 1
