import atexit
import os
import shutil
import tempfile

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")

# One JAX compilation cache for the whole test session, shared by the xdist workers and the
# subprocesses the CLI tests start: many tests build learners of the same shapes, and each
# would otherwise compile the same update again. It starts empty every session, so a run's
# time does not depend on an earlier one.
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="acganirl-tests-jax-cache-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)


def without_wall_times(path):
    """A metrics.csv's rows without the ``wall_time_s`` column: what a resumed run repeats bit for bit."""
    import csv

    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows and all(row.pop("wall_time_s") for row in rows)  # present, and filled in, on every row
    return rows
