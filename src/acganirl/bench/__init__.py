"""Suites of runs, made once per resolved config, run locally or on Ray, and reported as the paper's tables and figures.

``acganirl bench --suite NAME`` (:mod:`.command`): :mod:`.suites` (the grids, as data),
:mod:`.runspec` (each cell's resolved config), :mod:`.keys` (config keys and the store),
:mod:`.generator_reuse` (a generator phase made once for runs that vary the IRL phase),
:mod:`.runner` and :mod:`.ray_runner` (attempts, retries), :mod:`.jobs` (the record of
attempts), :mod:`.status` (a run's status), :mod:`.aggregate`,
:mod:`.records`, :mod:`.figures` and :mod:`.report` (the results directory).

``from acganirl.bench import run_suite, named_suite`` imports on first use, so that the
command line does not load matplotlib or Ray to parse its arguments.
"""

_EXPORTS = {"run_suite": "run_suite", "SUITES": "suites", "Setting": "suites", "Suite": "suites",
            "load_suite_file": "suites", "named_suite": "suites"}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'acganirl.bench' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f"acganirl.bench.{_EXPORTS[name]}"), name)
