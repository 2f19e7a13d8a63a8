"""Each run as a Ray task, on an existing cluster (``address``) or on a local Ray started here.

A task runs one attempt in a fresh worker process (``max_calls=1``, so its peak memory
is the run's own) with one CPU. Where the task's node sees the store (the same machine,
or a shared file system at the same path; checked with a token file the driver writes),
the run writes its directory in place. Elsewhere the driver sends the run directory (if
it has one: a resume) as a tar archive, the task works in a temporary folder and sends
the directory back, and the driver puts it in the store. Ray's own retries are off: the
bench's retries resume from the run's checkpoints and are recorded.
"""

from __future__ import annotations

import io
import os
import socket
import tarfile
import tempfile
import uuid
from pathlib import Path

from acganirl.bench.attempt import RETRAIN_TASK, one_line, run_attempt
from acganirl.bench.jobs import Job, claim, replace_dir, report_attempt
from acganirl.errors import UserError

CONNECT_TIMEOUT_S = 10.0
TOKEN_PREFIX = ".bench-token-"


def connect(address: str | None, workers: int) -> None:
    """``ray.init`` on the cluster at ``address`` (its head's host:port, or ``auto``: the cluster ``ray start``
    made on this machine), or a local Ray with ``workers`` CPUs. An unreachable address is a one-line error,
    not the long wait of ``ray.init``."""
    import ray

    if address is None:  # "local": a new Ray of its own, even where a cluster runs on this machine
        ray.init(address="local", num_cpus=workers, include_dashboard=False, log_to_driver=False)
        return
    resolved = cluster_on_this_machine() if address == "auto" else address
    if resolved.startswith("ray://"):
        raise UserError("ray:// (Ray Client) addresses are not supported: run bench on a node of the cluster "
                        "and give the head's host:port (6379 by default) or auto")
    host, _, port = resolved.rpartition(":")
    if not host or not port.isdigit():
        raise UserError(f"Ray address {address!r} is not host:port or auto")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise UserError(f"cannot reach a Ray cluster at {resolved} ({exc.strerror or exc})") from None
    try:
        ray.init(address=resolved, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise UserError(f"cannot connect to a Ray cluster at {resolved}: {' '.join(str(exc).split())[:300]}") from None


def cluster_on_this_machine() -> str:
    """What ``auto`` means to Ray: ``RAY_ADDRESS``, else the address ``ray start`` wrote on this machine."""
    if os.environ.get("RAY_ADDRESS"):
        return os.environ["RAY_ADDRESS"]
    record = Path(os.environ.get("RAY_TMPDIR") or tempfile.gettempdir()) / "ray" / "ray_current_cluster"
    try:
        return record.read_text().strip()
    except OSError:
        raise UserError("--address auto: no Ray cluster was started on this machine (ray start --head)") from None


def execute_on_ray(jobs: list[Job], retries: int, address: str | None, workers: int, log) -> None:
    import ray

    connect(address, workers)
    tokens = {}
    try:
        for root in {job.path.parent for job in jobs}:
            root.mkdir(parents=True, exist_ok=True)
            tokens[root] = (root / f"{TOKEN_PREFIX}{uuid.uuid4().hex}", uuid.uuid4().hex)
            tokens[root][0].write_text(tokens[root][1])
        task = ray.remote(num_cpus=1, max_calls=1, max_retries=0)(ray_attempt)
        pending, claims = {}, {}

        def submit(job: Job, number: int) -> None:
            held = claim(job, log)
            if held is None:
                return
            claims[job.key] = held
            token_file, token = tokens[job.path.parent]
            packed = pack(job.path) if job.path.is_dir() and RETRAIN_TASK not in job.config else None
            ref = task.remote(job.config, str(job.path.resolve()), str(token_file.resolve()), token, packed)
            pending[ref] = (job, number)
            log(f"  start {job.label} ({job.status}) as a Ray task")

        for job in jobs:
            submit(job, 1)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            job, number = pending.pop(ready[0])
            try:
                result = ray.get(ready[0])
            except ray.exceptions.RayError as exc:  # the task's worker died, or Ray could not run it
                result = {"attempt": {"runner": "ray", "ok": False, "error": one_line(exc)[:2_000], "traceback": None,
                                      "wall_time_s": None, "peak_rss_mb": None, "resumed_from": None}, "packed": None}
            if result["packed"] is not None:
                with tempfile.TemporaryDirectory(dir=job.path.parent) as tmp:
                    replace_dir(job.path, unpack(result["packed"], Path(tmp)))
            again = report_attempt(job, result["attempt"], number, retries, log)
            claims.pop(job.key).release()
            if again:
                submit(job, number + 1)
    finally:
        for held in claims.values():  # interrupted: the tasks still out are abandoned
            held.release()
        for token_file, _ in tokens.values():
            token_file.unlink(missing_ok=True)
        ray.shutdown()


def ray_attempt(config: dict, run_dir: str, token_file: str, token: str, packed: bytes | None) -> dict:
    """The task: one attempt in place if this node sees the store, else in a temporary copy sent back. A retrain
    reads its run's folder, so it always runs in place: where the store is not seen, it fails naming that folder."""
    if _sees(token_file, token) or RETRAIN_TASK in config:
        return {"attempt": run_attempt(config, run_dir, "ray"), "packed": None}
    with tempfile.TemporaryDirectory() as tmp:
        local = unpack(packed, Path(tmp)) if packed is not None else Path(tmp) / Path(run_dir).name
        attempt = run_attempt(config, str(local), "ray")
        return {"attempt": attempt, "packed": pack(local) if local.is_dir() else None}


def _sees(token_file: str, token: str) -> bool:
    try:
        return Path(token_file).read_text() == token and os.access(Path(token_file).parent, os.W_OK)
    except OSError:
        return False


def pack(path: Path) -> bytes:
    """A directory as a gzipped tar archive whose one top entry is the directory's name."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tar:
        tar.add(path, arcname=path.name)
    return buffer.getvalue()


def unpack(data: bytes, into: Path) -> Path:
    """Extract an archive of :func:`pack` into ``into``; the extracted directory."""
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        names = {member.name.split("/")[0] for member in tar.getmembers()}
        tar.extractall(into, filter="data")
    if len(names) != 1:
        raise ValueError(f"a run archive holds one directory, found {sorted(names)}")
    return into / names.pop()
