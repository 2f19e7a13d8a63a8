"""The algorithm table, the summary.json format, a run folder's status, and what importing the command line loads."""

import json
import subprocess
import sys
import typing
from pathlib import Path

import pytest

from acganirl.algorithms import ALGORITHMS, ALGOS, ROWS, Algo, algorithm
from acganirl.bench.status import run_status
from acganirl.errors import UserError
from acganirl.run_files import BENCH_ERROR, CONFIG, METRICS, SUMMARY
from acganirl.summary import RunSummary

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


def test_the_table_names_every_algorithm_once():
    assert typing.get_args(Algo) == ALGOS == ("ac-gan-irl", "gan-irl", "irl", "bc")
    assert [row.name for row in ROWS] == ["ac-gan-irl", "gan-irl", "irl", "bc", "generator-only"]
    for a in ALGORITHMS:
        own = a.rows[0]
        assert (own.name, own.part, own.phase) == (a.name, "policy", a.phases[-1])
        assert a.makes_virtual == ("virtual" in a.phases)
    assert [a.name for a in ALGORITHMS if a.has_generator] == ["ac-gan-irl"]
    with pytest.raises(UserError, match="unknown algorithm 'gail'"):
        algorithm("gail")


def test_committed_summaries_read_and_write_back_to_the_same_bytes():
    paths = [p for p in RESULTS.rglob(SUMMARY) if "forecast" not in p.parts]
    assert len(paths) >= 40 and {RunSummary.load(p).algo for p in paths} == set(ALGOS)
    for path in paths:
        assert json.dumps(RunSummary.load(path).to_dict(), indent=2) + "\n" == path.read_text(), path


def test_a_file_that_is_not_a_summary_is_a_one_line_error(tmp_path):
    (tmp_path / SUMMARY).write_text(json.dumps({"algo": "irl"}))
    with pytest.raises(UserError, match="is not a run summary"):
        RunSummary.load(tmp_path / SUMMARY)


def test_run_status_follows_the_run_folders_files(tmp_path):
    assert run_status(tmp_path) == "new"
    (tmp_path / BENCH_ERROR).write_text("{}")
    assert run_status(tmp_path) == "failed"
    (tmp_path / BENCH_ERROR).unlink()
    (tmp_path / CONFIG).write_text("{}")
    (tmp_path / SUMMARY).write_text("{}")
    assert run_status(tmp_path) == "resumable"  # the summary is written before metrics.csv
    (tmp_path / METRICS).write_text("")
    assert run_status(tmp_path) == "finished"


def loaded_modules(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", f"import sys; {code}; print(' '.join(sys.modules))"],
                         capture_output=True, text=True, timeout=120, check=True)
    return set(out.stdout.split())


def test_the_command_line_and_the_run_records_import_without_jax():
    modules = loaded_modules("import acganirl.cli, acganirl.algorithms, acganirl.summary, acganirl.bench.status, "
                             "acganirl.pipeline_config, acganirl.shipped_data")
    assert "jax" not in modules and "acganirl.rl.learner" not in modules


def test_the_ray_runner_does_not_import_the_local_runner():
    assert "acganirl.bench.runner" not in loaded_modules("import acganirl.bench.ray_runner")


def test_the_public_imports_still_name_the_config():
    from acganirl import PipelineConfig, run_pipeline
    from acganirl.pipeline import PipelineConfig as FromPipeline, run_pipeline as run_from_pipeline
    from acganirl.pipeline_config import PipelineConfig as Config

    assert PipelineConfig is FromPipeline is Config and run_pipeline is run_from_pipeline


def test_provenance_names_the_machine_a_run_is_timed_on(monkeypatch):
    from acganirl import rundir

    machine = rundir.provenance()["machine"]
    assert isinstance(machine["cpu"], str) and machine["cpu"]
    assert 1 <= machine["cores_usable"] <= machine["cores"]
    assert machine["load_average_1min"] is None or machine["load_average_1min"] >= 0
    monkeypatch.setattr(rundir, "Path", lambda _: Path("/nonexistent/cpuinfo"))
    assert rundir.cpu_model()  # without /proc/cpuinfo it falls back to what platform says
