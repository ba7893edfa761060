"""Independent tasks run serially or on Dask: a local cluster started for them, or a running one."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TypeVar

from optiloc.errors import InputError

__all__ = ["CONNECT_S", "local_cluster", "run_tasks", "separate_cluster", "worker_environment"]

Item = TypeVar("Item")
_LOCAL_WORKERS = {
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1},
}
"""A local cluster's workers: without Dask's statistical profiler (it samples every worker's stack each
10 ms) and without its ``MALLOC_TRIM_THRESHOLD_`` (returning freed memory to the system at once costs
numpy's many small arrays page faults); measured on a 100-point sweep on 2 cores: 1.58x serial with
Dask's defaults, 1.71x without them."""
CONNECT_S = 5.0
"""Seconds a scheduler address has to answer."""


def worker_environment() -> dict[str, str]:
    """:data:`_LOCAL_WORKERS` as the environment variables that configure Dask's command-line scheduler
    and workers (``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``, ...)."""
    return {"DASK_" + key.upper().replace(".", "__").replace("-", "_"): repr(value)
            for key, value in _LOCAL_WORKERS.items()}  # fmt: skip


def local_cluster(workers: int) -> Any:
    """A ``distributed.LocalCluster`` of ``workers`` single-threaded processes configured as
    :data:`_LOCAL_WORKERS` (close it when done)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(_LOCAL_WORKERS):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")


@contextmanager
def separate_cluster(workers: int) -> Iterator[str]:
    """The address of a Dask cluster running in processes of its own (``dask scheduler`` and ``dask
    worker --nworkers``, configured as a local cluster's workers: :func:`worker_environment`),
    stopped on exit."""
    import os
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from distributed import Client

    environment = {**os.environ, **worker_environment()}
    with tempfile.TemporaryDirectory() as folder:
        file = str(Path(folder) / "scheduler.json")
        commands = (
            ["distributed.cli.dask_scheduler", "--scheduler-file", file, "--port", "0", "--dashboard-address", ":0"],
            ["distributed.cli.dask_worker", "--scheduler-file", file, "--nworkers", str(workers), "--nthreads", "1",
             "--no-dashboard"],
        )  # fmt: skip
        processes = [
            subprocess.Popen([sys.executable, "-m", *command], env=environment, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
            for command in commands
        ]  # fmt: skip
        try:
            with Client(scheduler_file=file, timeout=60) as client:
                client.wait_for_workers(workers, timeout=60)
                address = str(client.scheduler.address)
            yield address
        finally:
            for process in reversed(processes):
                process.terminate()
                process.wait(timeout=30)


def run_tasks(
    function: Callable[[Item], Any],
    items: Sequence[Item],
    *,
    workers: int = 1,
    scheduler: str | None = None,
    on_result: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """``function`` of every item, in the items' order; ``on_result(index, result)`` as each finishes.

    Parameters
    ----------
    function : callable
        Picklable (a module-level function) when it runs on Dask.
    items : sequence
    workers : int
        Processes of a local Dask cluster started for these tasks; 1 runs them in this process.
    scheduler : str, optional
        The address of a running Dask scheduler (``tcp://host:8786``) to use instead.
    on_result : callable, optional
        Called in the order the tasks finish: what it was handed survives an interruption.

    Raises
    ------
    InputError
        ``workers`` below 1, or no scheduler answering at ``scheduler`` within :data:`CONNECT_S`.

    Notes
    -----
    Dask's distributed scheduler [1]_: a ``LocalCluster`` of ``workers`` single-threaded processes (the
    solvers' compiled loops keep their own threads out of the way; :data:`_LOCAL_WORKERS`), or the
    cluster behind ``scheduler``; each item is one task.

    References
    ----------
    .. [1] Dask Development Team, *Dask: Library for dynamic task scheduling*, 2016.
       https://dask.org
    """
    if workers < 1:
        raise InputError(f"workers must be at least 1, got {workers}")
    results: dict[int, Any] = {}

    def finished(index: int, result: Any) -> None:
        results[index] = result
        if on_result is not None:
            on_result(index, result)

    if scheduler is None and workers == 1:
        for index, item in enumerate(items):
            finished(index, function(item))
        return [results[index] for index in range(len(items))]
    from distributed import Client, as_completed

    cluster = None
    try:
        if scheduler is None:
            cluster = local_cluster(workers)
            try:
                client = Client(cluster)
            except BaseException:
                cluster.close()
                raise
        else:
            client = Client(scheduler, timeout=CONNECT_S)
    except (OSError, TimeoutError, ValueError) as error:
        if scheduler is None:
            raise InputError(f"a local Dask cluster of {workers} workers did not start: {error}") from None
        raise InputError(f"no Dask scheduler answers at {scheduler} within {CONNECT_S:g} s: {error}") from None
    try:
        futures = client.map(function, list(items), pure=False)
        index_of = {future.key: index for index, future in enumerate(futures)}
        for future in as_completed(futures):
            finished(index_of[future.key], future.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return [results[index] for index in range(len(items))]
