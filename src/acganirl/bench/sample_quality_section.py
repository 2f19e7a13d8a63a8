"""The report's virtual-sample-quality section: ``acganirl samples`` over each env/setting's AC-GAN-IRL and GAN-IRL runs.

For every (env, setting) of the suite with ac-gan-irl or gan-irl runs, a table with the
reference row (the runs' training demonstrations against their held-out demonstrations)
and one row per run: D_vir's statistics for a finished run whose sets load, its status
for a failed or unfinished one, and its one-line error for a finished one whose sets do
not load. Statistics and files are those of :mod:`acganirl.sample_quality`, at a smaller
cost (:data:`PERMUTATIONS`, :data:`MAX_PAIRS`). Each run measured leaves its rows and its
panel of the figure in its own folder (:mod:`acganirl.sample_quality.record`), and a later
build reads them back for a run whose D_vir is gone, as in a committed store (status
``finished, recorded``)::

    OUT/
      sample_quality.csv                       every row of every table, with the run's ids, status and error
      sample-quality/ENV[-SETTING]/            ENV alone when the suite has one setting
        sample_quality.md, .csv, .png          as ``acganirl samples`` writes them, for the runs that load

A run shared by several settings (one config) is loaded and measured once.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

from acganirl.algorithms import VIRTUAL_ALGOS
from acganirl.bench.records import Outcome, write_csv
from acganirl.bench.suites import Suite
from acganirl.run_files import VIRTUAL_DEMOS
from acganirl.shipped_data import DEFAULT_DATA_DIR
from acganirl.tables import markdown_table

PERMUTATIONS = 100
"""Permutations of each MMD test (smallest p-value 1 / 101); ``acganirl samples`` defaults to 200."""
MAX_PAIRS = 1_000
"""Pairs drawn from each set when it holds more; ``acganirl samples`` defaults to 2,000."""
SEED = 0
"""Seed of the draws, the permutations and the classifier."""
FOLDER = "sample-quality"
RECORDED = "finished, recorded"
"""The status of a run whose D_vir is gone and whose row is the one it kept when it was measured."""
TITLE = "Virtual sample quality (D_vir against held-out demonstrations)"
HEADER = ["run", "set", "status", "pairs", "MMD²", "MMD p", "classifier accuracy", "nearest-expert distance",
          "true return", "held-out expert return"]
ID_FIELDS = ["env", "setting", "algo", "seed", "run", "set", "status", "error", "key"]


@dataclass
class Section:
    text: str
    """The section's Markdown ("" when the suite has no ac-gan-irl or gan-irl run)."""
    seconds: float
    runs: int
    """Distinct runs measured."""
    rows: list[dict] = dataclasses.field(default_factory=list)
    """Tidy rows (``OUT/sample_quality.csv``)."""


def sample_quality_section(suite: Suite, outcomes: list[Outcome], out: Path, data_dir: Path = DEFAULT_DATA_DIR,
                           permutations: int = PERMUTATIONS, max_pairs: int = MAX_PAIRS, seed: int = SEED) -> Section:
    """The section (a subsection per env and setting with ac-gan-irl or gan-irl runs) and its files under ``out``."""
    started = time.perf_counter()
    groups = [(env_id, s.name, [o for o in outcomes if o.spec.env_id == env_id and o.spec.setting == s.name
                                and o.spec.algo in VIRTUAL_ALGOS])
              for env_id in suite.envs for s in suite.settings]
    groups = [g for g in groups if g[2]]
    if not groups:
        return Section("", 0.0, 0)
    finished = [o for _, _, group in groups for o in group if o.status == "finished"]
    loaded, errors = load_finished(finished, data_dir)
    parameters = {"permutations": permutations, "max_pairs": max_pairs, "seed": seed}
    records = keep_records(loaded, measure(list(loaded.values()), permutations, max_pairs, seed, errors), parameters,
                           seed)
    recalled = recall_records(finished, records, parameters, errors)
    parts = [f"## {TITLE}", "", reading(permutations, max_pairs)]
    tidy = []
    for env_id, setting, group in groups:
        folder = Path(FOLDER) / (_slug(env_id) + (f"-{_slug(setting)}" if len(suite.settings) > 1 else ""))
        text, rows = group_section(env_id, setting, group, {**records, **recalled}, set(recalled), errors, out, folder)
        parts += ["", text]
        tidy += rows
    write_csv(out / "sample_quality.csv", tidy, ID_FIELDS)
    return Section("\n".join(parts), time.perf_counter() - started, len(records), tidy)


def reading(permutations: int, max_pairs: int) -> str:
    return ("Each row compares a set of (s, a) pairs with the held-out expert demonstrations that no algorithm saw: "
            "the closer it comes, the nearer MMD² is to 0 with a large permutation p-value, the nearer the "
            "classifier's accuracy is to 0.5 (indistinguishable) and the smaller its mean distance to the nearest "
            "held-out pair, and the training demonstrations' row (other episodes of the same expert) is the "
            "reference to read D_vir's rows against, since pairs of one episode are not independent draws. "
            f"{permutations} permutations (smallest p {1 / (1 + permutations):.3f}), at most {max_pairs:,} pairs "
            "per set; the figures show the training, held-out and virtual pairs on the first two principal axes "
            "of the expert pairs; `acganirl samples RUN_DIR ...` measures the same with more permutations and pairs. "
            f"A run whose D_vir is not in the store (a committed store keeps none) shows the row it kept in "
            f"`RUN/sample_quality.json` when it was measured, with the status `{RECORDED}`.")


def load_finished(outcomes, data_dir: Path = DEFAULT_DATA_DIR) -> tuple[dict, dict[Path, str]]:
    """(run directory -> RunSets, run directory -> one-line error) for each distinct finished run."""
    from acganirl.errors import UserError
    from acganirl.sample_quality import load_run_sets

    loaded, errors = {}, {}
    for o in outcomes:
        if o.path in loaded or o.path in errors:
            continue
        try:
            loaded[o.path] = load_run_sets(o.path, data_dir)
        except UserError as exc:
            errors[o.path] = _one_line(str(exc))
        except Exception as exc:  # noqa: BLE001 - a run that cannot be read must not cost the report
            errors[o.path] = _one_line(f"{type(exc).__name__}: {exc}")
    return loaded, errors


def measure(runs: list, permutations: int, max_pairs: int, seed: int, errors: dict[Path, str]) -> dict:
    """Run directory -> (reference row, D_vir row); one call for all runs (the reference is computed once per
    demonstration set), run by run only if that call fails, so that one run's error stays its own."""
    from acganirl.sample_quality import sample_rows

    if not runs:
        return {}
    try:
        rows = sample_rows(runs, permutations=permutations, max_pairs=max_pairs, seed=seed)
        return {run.run_dir: (rows[2 * i], rows[2 * i + 1]) for i, run in enumerate(runs)}
    except Exception:  # noqa: BLE001
        pass
    measured = {}
    for run in runs:
        try:
            reference, virtual = sample_rows([run], permutations=permutations, max_pairs=max_pairs, seed=seed)
            measured[run.run_dir] = (reference, virtual)
        except Exception as exc:  # noqa: BLE001
            errors[run.run_dir] = _one_line(f"{type(exc).__name__}: {exc}")
    return measured


def keep_records(loaded: dict, measured: dict, parameters: dict, seed: int) -> dict:
    """Run directory -> :class:`~acganirl.sample_quality.record.Record` of each run measured now, also written
    to the run's folder. A run whose panel cannot be drawn keeps its rows, and a folder that cannot be written
    only loses the record."""
    from acganirl.sample_quality.record import Record, write_record
    from acganirl.sample_quality.report import project

    records = {}
    for path, (reference, virtual) in measured.items():
        try:
            projection = project(loaded[path], seed=seed)
        except Exception:  # noqa: BLE001 - the rows stand without the figure
            projection = None
        records[path] = Record(parameters, reference, virtual, projection)
        try:
            write_record(path, records[path])
        except OSError:
            pass
    return records


def recall_records(finished: list[Outcome], records: dict, parameters: dict, errors: dict[Path, str]) -> dict:
    """Run directory -> the record kept in its folder, for each finished run not measured now because its
    D_vir is gone; a record that cannot be read leaves its one-line error."""
    from acganirl.errors import UserError
    from acganirl.sample_quality.record import read_record

    recalled = {}
    for o in finished:
        if o.path in records or o.path in recalled or (o.path / VIRTUAL_DEMOS).is_file():
            continue
        try:
            record = read_record(o.path, parameters)
        except UserError as exc:
            errors[o.path] = f"{errors.get(o.path, '')}; {_one_line(str(exc))}".lstrip("; ")
            continue
        if record is not None:
            recalled[o.path] = record
            errors.pop(o.path, None)
    return recalled


def group_section(env_id: str, setting: str, group: list[Outcome], records: dict, recalled: set[Path],
                  errors: dict[Path, str], out: Path, folder: Path) -> tuple[str, list[dict]]:
    """The subsection of one env and setting; runs whose reference rows agree (one demonstration split) share
    one reference line."""
    from acganirl.sample_quality.report import plot_projections, write_tables

    table, tidy, references = [], [], {}
    for o in group:
        if o.path in records:
            reference = records[o.path].reference
            same = dataclasses.astuple(dataclasses.replace(reference, run_dir="", run=""))
            references.setdefault(same, (reference, []))[1].append(o)
    for reference, runs in references.values():
        label = "reference" + (f" ({', '.join(_run_label(o) for o in runs)})" if len(references) > 1 else "")
        table.append([label, "training demos", "-", *cells(reference)])
        tidy.append({**dataclasses.asdict(reference), **_ids(env_id, setting, runs[0], "", ""), "algo": "",
                     "seed": "", "key": "", "set": "training demos", "run": label})
    for o in group:
        if o.path in records:
            status, error, row = RECORDED if o.path in recalled else "finished", "", records[o.path].virtual
        elif o.status != "finished":
            status, error, row = o.status, o.error or "", None
        else:
            status, error, row = "finished, sets not loaded", errors.get(o.path, "not measured"), None
        status_cell = status if not error else f"{status}: {error}"[:200]
        table.append([_run_label(o), "D_vir", status_cell, *(cells(row) if row else ["-"] * 7)])
        tidy.append({**(dataclasses.asdict(row) if row else {"run_dir": str(o.path)}),
                     **_ids(env_id, setting, o, status, error)})
    parts = [f"### {env_id}, setting `{setting}`", "", markdown_table(table, HEADER)]
    kept = [records[p] for p in dict.fromkeys(o.path for o in group) if p in records]
    target = out / folder
    if not kept:
        for name in ("sample_quality.md", "sample_quality.csv", "sample_quality.png"):  # none of an earlier report
            (target / name).unlink(missing_ok=True)
        return "\n".join(parts + ["", "No run of this setting has virtual samples to measure yet."]), tidy
    try:
        paths = write_tables([row for r in kept for row in (r.reference, r.virtual)], target)
        drawn = [r.projection for r in kept if r.projection is not None]
        figure = target / "sample_quality.png"
        if drawn:
            plot_projections(drawn, figure)
        if figure.is_file():
            paths["figure"] = figure
            parts += ["", f"![{TITLE}, {env_id}, {setting}]({folder.as_posix()}/{figure.name})"]
            undrawn = [r.virtual.run for r in kept if r.projection is None]
            if not drawn:
                parts += ["", "The figure was drawn by an earlier build, while these runs' D_vir was in the store: "
                          "their records keep no pairs."]
            elif undrawn:
                parts += ["", f"Not in the figure (their records keep no pairs): {', '.join(undrawn)}."]
        parts += ["", f"Files: `{folder.as_posix()}/` ({', '.join(p.name for p in paths.values())})."]
    except Exception as exc:  # noqa: BLE001
        parts += ["", f"The files could not be written: {_one_line(f'{type(exc).__name__}: {exc}')}"]
    return "\n".join(parts), tidy


def cells(r) -> list[str]:
    """A :class:`~acganirl.sample_quality.SampleRow` as the cells of ``acganirl samples``' table, from pairs on."""
    def ret(mean, std, n):
        return "-" if mean is None else f"{mean:.1f} ± {std:.1f} ({n} ep.)"

    return [str(r.pairs), f"{r.mmd2:.4f}", f"{r.mmd_p_value:.3f}", f"{r.classifier_accuracy:.3f}",
            f"{r.nearest_expert_distance:.3f}", ret(r.return_mean, r.return_std, r.return_episodes),
            ret(r.heldout_return_mean, r.heldout_return_std, r.heldout_episodes)]


def _run_label(o: Outcome) -> str:
    return f"{o.spec.algo} s{o.spec.seed}"


def _ids(env_id: str, setting: str, o: Outcome, status: str, error: str) -> dict:
    return {"env": env_id, "setting": setting, "algo": o.spec.algo, "seed": o.spec.seed, "key": o.spec.key,
            "status": status, "error": error, "set": "D_vir", "run": _run_label(o)}


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-." else "_" for c in text)
