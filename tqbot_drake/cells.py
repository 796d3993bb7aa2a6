"""Runs independent study cells on worker processes or a Ray cluster, keeping each result.

A cell is a plain dict (it crosses process and machine boundaries); `run_cells` calls
``function(cell, *args)`` for each in a worker and hands every result to ``on_result`` in the
calling process as soon as it arrives, so a study that writes each result atomically there
resumes after a kill from whatever backend ran it.

* ``local``: a `ProcessPoolExecutor` of `workers` processes, each ending with its parent;
* ``ray``: one Ray task per cell (``num_cpus=1``), on the cluster at `address`, or without one on
  a local Ray limited to `workers` CPUs. Each task builds its own Diagram (Drake objects do not
  pickle) and returns the result row; the driver collects them with ``ray.wait``. On a
  cluster, every node needs the same checkout installed (``pip install -e ".[rl]"``); start it
  with ``ray start --head`` on one machine and ``ray start --address HEAD:6379`` on the others.
"""

import contextlib
import ctypes
import json
import os
import signal
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.errors import UserError

BACKENDS = ("local", "ray")


def die_with_parent() -> None:
    """Worker initializer: on Linux, end this process when its parent dies (a killed study or
    training leaves no orphans running work nobody will collect)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of `workers` processes that end with their parent, for `run_cells(pool=...)`:
    a learner that runs cells every generation keeps its workers (and the Diagrams they built)
    from one call to the next."""
    return ProcessPoolExecutor(max_workers=max(1, workers), initializer=die_with_parent)


def run_cells(function, cells, args=(), *, workers: int = 2, backend: str = "local",
              address: str | None = None, on_result=None, pool=None) -> None:
    """Runs ``function(cell, *args)`` for every cell; ``on_result(row)`` gets each result in
    this process, in completion order. ``pool``: a `worker_pool` to run the local backend's
    cells on (kept open); default a new one for this call."""
    if backend not in BACKENDS:
        raise UserError(f"unknown backend {backend!r} (one of {list(BACKENDS)})")
    cells = list(cells)
    if not cells:
        return
    if backend == "local":
        if pool is not None:
            futures = [pool.submit(function, cell, *args) for cell in cells]
            for future in as_completed(futures):
                on_result(future.result())
            return
        with worker_pool(workers) as own:
            futures = [own.submit(function, cell, *args) for cell in cells]
            for future in as_completed(futures):
                on_result(future.result())
        return
    with ray_session(workers, address) as ray:
        remote = ray.remote(num_cpus=1)(function)
        pending = [remote.remote(cell, *args) for cell in cells]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            on_result(ray.get(done[0]))


@contextlib.contextmanager
def ray_session(workers: int, address: str | None = None):
    """Ray, connected for the block: to the cluster at ``address``, or a local Ray limited to
    ``workers`` CPUs (never another local cluster found on the machine); an outer session is
    reused and left running. A learner that runs cells every generation holds one session,
    so its workers (and the Diagrams they built) live from one generation to the next."""
    # Deferred: ray (the optional [rl] extras).
    import ray
    started = not ray.is_initialized()
    if started:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(address="local", num_cpus=max(1, min(workers, os.cpu_count() or 1)),
                     include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def run_study(out, cells, function, args=(), *, key: str = "key", workers: int = 2,
              backend: str = "local", address: str | None = None, progress: bool = True,
              desc: str = "study"):
    """Runs the cells (dicts with a unique ``key``) not already finished under ``out/cells``,
    writing each result there atomically as it arrives; returns (rows in cell order,
    computed count, reused count).

    Each result row carries its cell's fields (``function`` returns ``dict(cell, ...)``), and
    a stored row is reused only while they match the cell: a cell that changed (another
    checkpoint's hash, another start) is computed again, not mistaken for a finished one.
    """

    cell_dir = Path(out) / "cells"
    cell_dir.mkdir(parents=True, exist_ok=True)

    def stored(cell):
        path = cell_dir / f"{cell[key]}.json"
        if not path.exists():
            return None
        row = json.loads(path.read_text())
        return row if all(row.get(k) == v for k, v in cell.items()) else None

    todo = [c for c in cells if stored(c) is None]
    reused = len(cells) - len(todo)
    bar = None
    if progress:
        bar = tqdm(total=len(cells), initial=reused, desc=desc, unit="run")

    def keep(row):
        write_text_atomic(cell_dir / f"{row[key]}.json", json.dumps(row) + "\n")
        if bar is not None:
            bar.update(1)

    try:
        run_cells(function, todo, args, workers=min(workers, max(1, len(todo))),
                  backend=backend, address=address, on_result=keep)
    finally:
        if bar is not None:
            bar.close()
    rows = [json.loads((cell_dir / f"{c[key]}.json").read_text()) for c in cells]
    return rows, len(todo), reused


__all__ = ["run_cells", "run_study", "worker_pool", "ray_session", "die_with_parent", "BACKENDS"]
