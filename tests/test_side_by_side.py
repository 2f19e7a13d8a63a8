"""benchmarks/side_by_side.py: when a run reaches the expert, what its clock says, and what it writes."""

import csv
import importlib.util
import json
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "side_by_side.py"


def load_script():
    spec = importlib.util.spec_from_file_location("side_by_side", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def bench_out(tmp_path: Path) -> Path:
    run = tmp_path / "store" / "ac-gan-irl-Hopper-v5-s0"
    run.mkdir(parents=True)
    write_csv(run / "metrics.csv", [
        {"phase": "generator", "interactions": 2000, "eval_return_mean": 900.0, "wall_time_s": 5.0},
        {"phase": "irl", "interactions": 4000, "eval_return_mean": 300.0, "wall_time_s": 9.0},
        {"phase": "irl", "interactions": 6000, "eval_return_mean": 700.0, "wall_time_s": 12.0}])
    (run / "profile.json").write_text(json.dumps({"generator": {"seconds": {"evaluation": 1.0}},
                                                  "irl": {"seconds": {"evaluation": 2.0}},
                                                  "virtual": {"wall_time_s": 0.1}}))
    out = tmp_path / "out"
    out.mkdir()
    write_csv(out / "runs.csv", [
        {"env": "Hopper-v5", "setting": "default", "row": "ac-gan-irl", "seed": 0, "status": "finished",
         "run_dir": str(run), "expert_return": 600.0, "interactions_to_expert": 6000, "wall_s_to_expert": 12.0,
         "final_return": 700.0, "interactions_total": 10000, "wall_time_s": 15.0},
        {"env": "Hopper-v5", "setting": "default", "row": "irl", "seed": 1, "status": "failed",
         "run_dir": "", "expert_return": "", "interactions_to_expert": "", "wall_s_to_expert": "",
         "final_return": "", "interactions_total": "", "wall_time_s": ""}])
    return out


def test_a_peer_reaches_the_expert_at_its_first_evaluation_at_or_above_acganirls_target(tmp_path, monkeypatch):
    out, peers = bench_out(tmp_path), tmp_path / "peers"
    peers.mkdir()
    write_csv(peers / "gail-Hopper-v4-s0.csv", [
        {"interactions": 4096, "eval_return_mean": 599.9, "eval_return_std": 0, "wall_time_s": 3.0, "eval_s": 0.5},
        {"interactions": 8192, "eval_return_mean": 600.0, "eval_return_std": 0, "wall_time_s": 6.0, "eval_s": 0.5},
        {"interactions": 12288, "eval_return_mean": 450.0, "eval_return_std": 0, "wall_time_s": 10.0, "eval_s": 1.0}])
    (peers / "notes.csv").write_text("not,a,peer,run\n")  # a name that is not PEER-ENV-sSEED.csv is left alone
    monkeypatch.setattr(sys, "argv", ["side_by_side.py", "--bench-out", str(out), "--peers", str(peers),
                                      "--out", str(tmp_path / "result")])
    load_script().main()

    with open(tmp_path / "result" / "side_by_side.csv", newline="") as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"acganirl ac-gan-irl", "gail"}  # the failed run is not a row
    gail, ours = rows["gail"], rows["acganirl ac-gan-irl"]
    assert (gail["env"], gail["expert_return"]) == ("Hopper-v4", "600.0")  # the -v5 run's target
    assert (gail["interactions_to_expert"], gail["wall_s_to_expert"]) == ("8192", "6.0")
    assert (gail["final_return"], gail["wall_s_total"]) == ("450.0", "10.0")
    assert gail["return_at_acganirl_budget"] == "600.0"  # the evaluation at 8,192, the last at or before 10,000
    assert float(gail["eval_share"]) == 2.0 / 10.0
    assert (ours["interactions_to_expert"], ours["wall_s_to_expert"], ours["final_return"]) == ("6000", "12.0", "700.0")
    assert float(ours["eval_share"]) == 3.0 / 15.0  # every phase's evaluation seconds over the run's wall time
    table = (tmp_path / "result" / "side_by_side.md").read_text()
    assert ("| Hopper-v5 | gail | 1/1 | 8,192 (mean 8,192 +- 0) | 6 (mean 6 +- 0) | 450 +- 0 | 600 +- 0 | 12,288 | 10 "
            "| 20% |") in table
    assert (tmp_path / "result" / "side_by_side.png").stat().st_size > 10_000


def test_acganirls_curve_is_its_rows_own_phase(tmp_path):
    script = load_script()
    run = bench_out(tmp_path).parent / "store" / "ac-gan-irl-Hopper-v5-s0"
    assert script.acganirl_curve(run, "ac-gan-irl") == [(4000.0, 300.0, 9.0), (6000.0, 700.0, 12.0)]
    assert script.acganirl_curve(run, "generator-only") == [(2000.0, 900.0, 5.0)]
    assert script.acganirl_curve(run, "bc") == []


def test_a_suites_setting_names_the_method_and_the_default_does_not(tmp_path):
    out = bench_out(tmp_path)
    with open(out / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    rows.append(dict(rows[0], setting="utd=0.5", seed=1))
    write_csv(out / "runs.csv", rows)
    methods = [r["method"] for r in load_script().acganirl_runs(out, None)]
    assert methods == ["acganirl ac-gan-irl", "acganirl ac-gan-irl (utd=0.5)"]
