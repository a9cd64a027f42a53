"""One BLAS thread on every Dask worker of an audit (selfcal/audit/_dask_blas.py)."""

from __future__ import annotations

from typing import Any

import pytest

distributed = pytest.importorskip("distributed")

from selfcal.audit._dask_blas import register_one_blas_thread  # noqa: E402


def _blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info

    return sorted({int(i["num_threads"]) for i in threadpool_info() if i["user_api"] == "blas"})


def _two_blas_threads() -> None:
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=2, user_api="blas")


def _threads_per_worker(client: Any) -> list[list[int]]:
    return list(client.run(_blas_threads).values())


def test_every_worker_has_one_blas_thread_also_one_that_joins_later() -> None:
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    )
    try:
        with distributed.Client(cluster) as client:
            # control: a worker whose BLAS runs two threads (Dask's nannies start workers with
            # OPENBLAS_NUM_THREADS=1 by default; a deployment may configure otherwise)
            client.run(_two_blas_threads)
            assert _threads_per_worker(client) == [[2]]
            register_one_blas_thread(client)
            assert _threads_per_worker(client) == [[1]]
            cluster.scale(2)
            client.wait_for_workers(2, timeout=60)
            assert _threads_per_worker(client) == [[1], [1]]
    finally:
        cluster.close()
