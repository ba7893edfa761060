"""Design sweeps: the grid, a point's row, serial against a two-worker Dask cluster, and the command."""

import csv
import math
import os
import time
from typing import Any

import pytest
from distributed import Client

from optiloc._parallel import separate_cluster
from optiloc.errors import InputError
from optiloc.sweep import SWEEP_COLUMNS, evaluate_point, run_sweep, sweep_grid
from tests.cli._helpers import run, run_json

AREA = (0.0, 0.0, 6.0, 4.0)


def _grid(**changes):
    settings = {"area": AREA, "trials": 15, "step_m": 0.5, **changes}
    return sweep_grid(["square", "hexagon"], [1.0, 1.6], [2.4, 2.8], [120.0], [1.0], **settings)


def _same(first, second):
    return all(
        a[key] == b[key] or (isinstance(a[key], float) and math.isnan(a[key]) and math.isnan(b[key]))
        for a, b in zip(first, second, strict=True) for key in SWEEP_COLUMNS
    )  # fmt: skip


def test_a_point_gives_its_dop_and_its_monte_carlo():
    (point,) = sweep_grid(["square"], [1.0], [2.8], [120.0], [1.0], area=AREA, trials=60, step_m=0.5)
    row = evaluate_point(point)
    assert row["beacons"] == 24 and row["coverage"] == 1.0 and row["trials"] == 60
    assert 0.01 < row["mean_sigma_p_m"] < row["p95_sigma_p_m"] < 0.06
    # the solver's RMSE is the Cramer-Rao bound's, up to the spread of 60 trials
    assert 0.6 < row["rmse_m"] / row["mean_sigma_p_m"] < 1.5
    sparse = evaluate_point(sweep_grid(["square"], [50.0], [2.8], [120.0], [1.0], area=AREA)[0])
    assert sparse["beacons"] < 2 and sparse["coverage"] == 0.0 and math.isnan(sparse["rmse_m"])


def test_a_two_worker_cluster_gives_the_serial_table():
    points = _grid(trials=5)
    serial = run_sweep(points)
    assert [row["index"] for row in serial] == list(range(len(points))) == list(range(8))
    seen: list[dict[str, Any]] = []
    parallel = run_sweep(points, workers=2, on_row=seen.append)
    assert _same(serial, parallel) and sorted(row["index"] for row in seen) == list(range(8))


def _loop_threads(_: int) -> int:
    import numba

    return int(numba.get_num_threads())


def test_a_task_runs_its_compiled_loops_on_one_thread_and_this_process_keeps_its_own():
    """Each Dask task's numba loops use one thread; this process's numba still compiles and runs its
    parallel loops afterwards (a thread count left in its environment would make numba refuse)."""
    import numba
    import numpy as np

    from optiloc._parallel import run_tasks

    threads = numba.get_num_threads()
    assert run_tasks(_loop_threads, [0, 1, 2], workers=2) == [1, 1, 1]
    assert numba.get_num_threads() == threads and os.environ.get("NUMBA_NUM_THREADS") is None

    @numba.njit(parallel=True)
    def total(values):  # compiled now, after the cluster
        sum_ = 0.0
        for i in numba.prange(values.shape[0]):
            sum_ += values[i]
        return sum_

    assert total(np.ones(1000)) == 1000.0


def test_a_cluster_running_in_its_own_processes_gives_the_serial_table():
    points = _grid(trials=3)
    with separate_cluster(1) as address:
        assert address.startswith("tcp://")
        assert _same(run_sweep(points), run_sweep(points, scheduler=address))
        with Client(address) as client:  # its workers configured as a local cluster's: no malloc trim
            assert set(client.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_").values()) == {None}


def test_an_interrupted_sweep_has_handed_over_the_rows_it_finished():
    handed = []

    def keep(row):
        handed.append(row)
        if len(handed) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(_grid(trials=2), on_row=keep)
    assert len(handed) == 3 and all(set(SWEEP_COLUMNS) <= set(row) for row in handed)


@pytest.mark.parametrize(
    ("changes", "message"),
    [({"layouts": ["circle"]}, "circle"), ({"heights_m": [0.5]}, "above the receiver"),
     ({"fovs_deg": [400.0]}, "fields of view"), ({"densities_m": []}, "at least one"), ({"trials": -1}, "trials")],
)  # fmt: skip
def test_bad_sweeps_are_refused(changes, message):
    axes = {"layouts": ["square"], "densities_m": [1.0], "heights_m": [2.8], "fovs_deg": [120.0],
            "sigmas_deg": [1.0], "area": AREA, **changes}  # fmt: skip
    with pytest.raises(InputError, match=message):
        sweep_grid(**axes)


def test_the_command_writes_the_table_and_refuses_a_silent_scheduler(capsys, tmp_path):
    table = tmp_path / "sweep.csv"
    document = run_json(
        capsys, "sweep", "-o", str(table), "--layouts", "square", "--a", "1:1.5:0.5", "--height", "2.8",
        "--fov-deg", "120", "--sigma-deg", "0.5,1", "--trials", "5", "--step", "0.5",
        "--parquet", str(tmp_path / "sweep.parquet"),
    )  # fmt: skip
    assert document["points"] == 4
    import pandas

    parquet, written = pandas.read_parquet(tmp_path / "sweep.parquet"), pandas.read_csv(table)
    pandas.testing.assert_frame_equal(parquet, written, check_dtype=False)
    assert parquet["index"].tolist() == [0, 1, 2, 3]
    with table.open() as file:
        rows = list(csv.DictReader(file))
    assert [int(row["index"]) for row in rows] == [0, 1, 2, 3] and rows[0]["layout"] == "square"
    assert float(rows[1]["p95_sigma_p_m"]) > float(rows[0]["p95_sigma_p_m"])  # 1 deg against 0.5 deg
    started = time.monotonic()
    one = ("--layouts", "square", "--a", "1", "--height", "2.8", "--fov-deg", "120", "--sigma-deg", "1")
    code, _, error = run(capsys, "sweep", "-o", str(tmp_path / "x.csv"), "--scheduler", "tcp://127.0.0.1:9", *one)
    assert code == 2 and len(error.strip().splitlines()) == 1 and "scheduler" in error
    assert time.monotonic() - started < 30
    code, _, error = run(capsys, "sweep", "--a", "1:x:2")
    assert code == 2 and "--a" in error


def test_a_sweep_refuses_what_it_cannot_run():
    with pytest.raises(InputError, match="seed"):
        _grid(seed=-1)
    (dense,) = sweep_grid(["square"], [0.001], [2.8], [120.0], [1.0], area=AREA)
    with pytest.raises(InputError, match="at most"):
        evaluate_point(dense)  # 2.4e7 beacons: refused, not a silent empty row
    with pytest.raises(InputError, match="scheduler"):
        run_sweep(_grid(trials=1), scheduler="no-port")
