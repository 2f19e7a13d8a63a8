"""A run killed with SIGKILL and resumed ends bitwise equal to an uninterrupted run."""

import os
import pickle
import signal
import subprocess
import sys
import time

import jax
import numpy as np
from conftest import without_wall_times

TOTAL = 6_000
ARGS = ["--env-id", "Pendulum-v1", "--total-steps", str(TOTAL), "--learning-starts", "400", "--train-every", "200",
        "--eval-every", "1000", "--eval-episodes", "2", "--checkpoint-every", "200", "--hidden", "32", "32",
        "--batch-size", "32", "--td3", "--no-progress", "--seed", "3"]


def _train(*extra, wait=True):
    cmd = [sys.executable, "-m", "acganirl", "rl", *extra]
    if wait:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _checkpoint(run_dir):
    with open(run_dir / "checkpoint.pkl", "rb") as f:
        return pickle.load(f)


def test_sigkill_then_resume_matches_uninterrupted_run(tmp_path):
    full, killed = tmp_path / "full", tmp_path / "killed"
    done = _train(*ARGS, "--run-dir", str(full))
    assert done.returncode == 0, done.stderr

    proc = _train(*ARGS, "--run-dir", str(killed), wait=False)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        ckpt = killed / "checkpoint.pkl"
        if ckpt.exists() and _checkpoint(killed)["t"] >= 1000:
            break
        time.sleep(0.05)
    time.sleep(0.2)  # let it run past the checkpoint, writing rows the resume must drop
    assert proc.poll() is None, "the run ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    at_kill = _checkpoint(killed)
    assert 1000 <= at_kill["t"] < TOTAL - 2000 and not at_kill["finished"]
    rows_at_kill = len((killed / "metrics.csv").read_text().splitlines()) - 1
    assert rows_at_kill >= at_kill["metric_rows"]  # (rows after the checkpoint, if any, must be dropped)

    resumed = _train("--resume", str(killed))
    assert resumed.returncode == 0, resumed.stderr

    a, b = _checkpoint(full), _checkpoint(killed)
    assert a["t"] == b["t"] == TOTAL and a["interactions"] == b["interactions"] == TOTAL
    for x, y in zip(jax.tree.leaves(a["agent"]), jax.tree.leaves(b["agent"])):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    for name in ("obs", "actions", "rewards"):
        np.testing.assert_array_equal(a["buffer"][name], b["buffer"][name])
    assert without_wall_times(full / "metrics.csv") == without_wall_times(killed / "metrics.csv")
    assert (full / "episodes.csv").read_bytes() == (killed / "episodes.csv").read_bytes()
    assert len((full / "metrics.csv").read_text().splitlines()) == 1 + TOTAL // 1000
