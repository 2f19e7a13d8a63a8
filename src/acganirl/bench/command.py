"""The ``acganirl bench`` command."""

from __future__ import annotations

from pathlib import Path


def bench(
    suite: str | None = None,
    suite_file: Path | None = None,
    out: Path | None = None,
    runner: str = "local",
    workers: int = 1,
    address: str | None = None,
    retries: int = 1,
    store: Path = Path("runs"),
    report_only: bool = False,
    dry_run: bool = False,
) -> None:
    """Run a suite of (algorithm x env x seed x setting) runs, reusing runs already made, and write its report.

    Args:
        suite: a built-in suite: paper, lr, smoke or few-demo.
        suite_file: a suite of your own, TOML or JSON (fields of acganirl.bench.suites.Suite).
        out: the results directory: report.md, figures, CSVs, links to the runs (default results/SUITE).
        runner: local (worker processes) or ray (Ray tasks).
        workers: local: runs at a time, each in its own process; ray without --address: CPUs of the local Ray.
        address: ray: the cluster to use (host:port of its head, or auto); default: start a local Ray.
        retries: further attempts for a failed run, each resuming from its checkpoints.
        store: the folder of run directories, shared by suites and by train (runs are found by their config).
        report_only: run nothing; report what the store holds.
        dry_run: print each run's status (finished, resumable, failed, new) and exit.
    """
    from acganirl.bench.run_suite import run_suite
    from acganirl.bench.suites import load_suite_file, named_suite
    from acganirl.errors import UserError

    if (suite is None) == (suite_file is None):
        raise UserError("give one of --suite NAME or --suite-file FILE")
    chosen = named_suite(suite) if suite is not None else load_suite_file(suite_file)
    report = run_suite(chosen, out or Path("results") / chosen.name, store, runner, workers, retries, address,
                       report_only, dry_run)
    if report is not None:
        unfinished = unfinished_runs(report.parent / "runs.csv")
        if unfinished:
            raise UserError(f"{unfinished} run(s) of suite {chosen.name} failed or did not run; "
                            f"their errors are in {report}")


def unfinished_runs(runs_csv: Path) -> int:
    """Runs (not report rows) of a results directory that are not finished."""
    import csv

    with open(runs_csv, newline="") as f:
        return len({row["key"] for row in csv.DictReader(f) if row["status"] != "finished"})
