"""Independent tasks run serially or on Dask: a local cluster started for them, or a running one."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TypeVar

from optiloc.errors import InputError

__all__ = ["CONNECT_S", "local_cluster", "run_tasks", "separate_cluster"]

Item = TypeVar("Item")
_LOCAL_WORKERS = {
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1},
}
"""A local cluster's workers: single-threaded, without Dask's statistical profiler (it samples every
worker's stack each 10 ms) and without its ``MALLOC_TRIM_THRESHOLD_`` (returning freed memory to the
system at once costs numpy's many small arrays page faults); measured on a 100-point sweep on 2 cores:
1.58x serial with Dask's defaults, 1.71x without them. (Not ``NUMBA_NUM_THREADS``: Dask leaves a
pre-spawn variable in this process's environment too, where numba, its threads already running,
refuses it at its next compilation; :func:`_one_thread` limits each task instead.)"""
CONNECT_S = 5.0
"""Seconds a scheduler address has to answer."""


def local_cluster(workers: int) -> Any:
    """A ``distributed.LocalCluster`` of ``workers`` single-threaded processes configured as
    :data:`_LOCAL_WORKERS` (close it when done)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(_LOCAL_WORKERS):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")


_CONFIGURED = (
    "import sys, dask; from distributed.cli.{module} import main; from optiloc._parallel import _LOCAL_WORKERS; "
    "dask.config.set(_LOCAL_WORKERS); sys.argv[0] = {name!r}; main()"
)
"""A Dask command-line program run with :data:`_LOCAL_WORKERS` set (as :func:`local_cluster` sets it;
after ``distributed`` is imported, whose defaults would merge back into a dictionary set before)."""


@contextmanager
def separate_cluster(workers: int) -> Iterator[str]:
    """The address of a Dask cluster running in processes of its own (``dask scheduler`` and ``dask
    worker --nworkers``, configured as :func:`local_cluster`'s workers), stopped on exit."""
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from distributed import Client

    with tempfile.TemporaryDirectory() as folder:
        file = str(Path(folder) / "scheduler.json")
        commands = (
            ("dask_scheduler", "--scheduler-file", file, "--port", "0", "--dashboard-address", ":0"),
            ("dask_worker", "--scheduler-file", file, "--nworkers", str(workers), "--nthreads", "1", "--no-dashboard"),
        )
        processes: list[subprocess.Popen[bytes]] = []
        try:
            for module, *arguments in commands:
                program = _CONFIGURED.format(module=module, name=module.replace("_", "-"))
                processes.append(subprocess.Popen([sys.executable, "-c", program, *arguments],
                                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))  # fmt: skip
            with Client(scheduler_file=file, timeout=60) as client:
                client.wait_for_workers(workers, timeout=60)
                address = str(client.scheduler.address)
            yield address
            with Client(address, timeout=10) as client:
                client.shutdown()  # the scheduler and its workers, at once (a signal waits on their timeouts)
        finally:
            for process in processes:
                process.terminate()
            for process in processes:
                try:
                    process.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()


def _one_thread(function: Callable[[Item], Any], item: Item) -> Any:
    """``function(item)`` with numba's parallel loops on one thread: a Dask task shares the cores with
    the other tasks and workers, on which the idle OpenMP threads of its loops would spin. Measured on
    80 design points on 2 cores: each worker spent 6.1-7.4 s of CPU so against 7.6-7.8 s with two."""
    import numba

    numba.set_num_threads(1)  # this thread's: the task's
    return function(item)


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
    Dask's distributed scheduler [1]_: a ``LocalCluster`` of ``workers`` single-threaded processes
    (:data:`_LOCAL_WORKERS`), or the cluster behind ``scheduler``; each item is one task, whose
    compiled loops run on one thread (:func:`_one_thread`).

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
        futures = client.map(functools.partial(_one_thread, function), list(items), pure=False)
        index_of = {future.key: index for index, future in enumerate(futures)}
        for future in as_completed(futures):
            finished(index_of[future.key], future.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return [results[index] for index in range(len(items))]
