"""Two bench processes on one store: a run one of them holds or has finished is left alone by the other."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from acganirl.bench.claim import RunClaim, claim_file
from acganirl.bench.jobs import Job, record_attempt
from acganirl.bench.runner import execute_locally
from acganirl.bench.runspec import expand
from acganirl.bench.suites import SMOKE

HOLD = """
import sys, time
from pathlib import Path
from acganirl.bench.claim import RunClaim
held = RunClaim.take(Path(sys.argv[1]))
print("held" if held else "refused", flush=True)
time.sleep(120)
"""


def smoke_job(path: Path) -> Job:
    spec = expand(SMOKE)[0]
    return Job(spec.key, path, [spec])


def attempt(ok: bool = True) -> dict:
    return {"runner": "local", "ok": ok, "error": None if ok else "E", "traceback": None, "wall_time_s": 1.0,
            "peak_rss_mb": 1.0, "resumed_from": None}


@pytest.fixture
def other_process_claim(tmp_path):
    """A second process holding the claim on ``tmp_path / "run"``; yields the folder and the process."""
    run_dir = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(run_dir)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        yield run_dir, holder
    finally:
        holder.kill()
        holder.wait()


def test_a_claim_excludes_a_second_one_until_released_and_leaves_no_file(tmp_path):
    run_dir = tmp_path / "run"
    first = RunClaim.take(run_dir)
    assert first is not None and claim_file(run_dir).is_file()
    assert RunClaim.take(run_dir) is None
    first.release()
    assert not claim_file(run_dir).exists()
    again = RunClaim.take(run_dir)
    assert again is not None
    again.release()


def test_a_run_another_process_holds_is_skipped_and_its_record_untouched(other_process_claim):
    run_dir, holder = other_process_claim
    run_dir.mkdir()
    (run_dir / "config.json").write_text("{}")
    lines = []
    execute_locally([smoke_job(run_dir)], workers=1, retries=0, log=lines.append)
    assert len(lines) == 1 and "another bench process is running it" in lines[0] and f"process {holder.pid}" in lines[0]
    assert sorted(p.name for p in run_dir.iterdir()) == ["config.json"]


def test_a_claim_is_free_again_once_its_process_dies(other_process_claim):
    run_dir, holder = other_process_claim
    assert RunClaim.take(run_dir) is None
    holder.kill()
    holder.wait()
    after = RunClaim.take(run_dir)  # the file stays behind, its lock went with the process
    assert after is not None
    after.release()


def test_a_run_finished_by_another_process_after_planning_is_not_run_again(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    record = {"key": "k", "status": "finished", "attempts": [attempt()]}
    (run_dir / "bench.json").write_text(json.dumps(record))
    for name in ("config.json", "summary.json", "metrics.csv"):
        (run_dir / name).write_text("{}")
    lines = []
    execute_locally([smoke_job(run_dir)], workers=1, retries=0, log=lines.append)
    assert len(lines) == 1 and "another bench process finished it" in lines[0]
    assert json.loads((run_dir / "bench.json").read_text()) == record
    assert not claim_file(run_dir).exists()


def test_an_attempt_is_added_to_the_record_on_disk_not_to_the_one_read_at_planning(tmp_path):
    job = smoke_job(tmp_path / "run")
    job.path.mkdir()
    earlier = dict(attempt(), pid=1)
    (job.path / "bench.json").write_text(json.dumps({"key": job.key, "status": "finished", "attempts": [earlier]}))
    record_attempt(job, attempt(ok=False))
    written = json.loads((job.path / "bench.json").read_text())
    assert [a["ok"] for a in written["attempts"]] == [True, False] and written["attempts"][0]["pid"] == 1
    assert written["status"] == "failed" and json.loads((job.path / "error.json").read_text())["attempts"] == 2
