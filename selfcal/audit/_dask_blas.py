"""One BLAS thread on every Dask worker of an audit, as on the local pool.

A worker plugin (``distributed.WorkerPlugin``) runs its ``setup`` on every worker the scheduler
has, and on every worker that joins later (an adaptive or batch-queue cluster), so a run on a
cluster computes with the same BLAS thread count as ``selfcal audit`` on local processes
(:func:`selfcal.audit._concurrent.one_blas_thread`). Dask's nannies start workers with
``OPENBLAS_NUM_THREADS=1`` by default; the plugin keeps that true on a deployment configured
otherwise, and on workers that are not started by a nanny.
"""

from __future__ import annotations

from typing import Any

from distributed import WorkerPlugin

from selfcal.audit._concurrent import one_blas_thread

__all__ = ["OneBlasThread", "PLUGIN_NAME", "register_one_blas_thread"]

#: The plugin's name on the scheduler (registering it again replaces it).
PLUGIN_NAME = "selfcal-one-blas-thread"


class OneBlasThread(WorkerPlugin):
    """Limits the worker's BLAS / OpenMP libraries to one thread when it starts."""

    def setup(self, worker: Any) -> None:
        one_blas_thread()


def register_one_blas_thread(client: Any) -> None:
    """Register :class:`OneBlasThread` with the scheduler of ``client``."""
    client.register_plugin(OneBlasThread(), name=PLUGIN_NAME)
