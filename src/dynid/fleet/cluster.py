"""The Dask cluster the fleet and the Monte Carlo run on: local by default, or any scheduler.

:func:`dask_client` yields a ``distributed.Client``: on a ``LocalCluster`` of ``workers``
processes with one thread each (started here, closed on leaving, whatever happens), or connected
to an existing scheduler (``tcp://HOST:8786``), whose workers must have dynid installed and see
the manifest's files under the same paths. :func:`run_tasks` submits one task per call
(``Client.submit``) and hands the results back as they complete (``as_completed``).

Determinism: every worker runs BLAS/OpenMP on one thread (``OMP_NUM_THREADS`` and friends in
the worker's environment; the tasks also limit BLAS with threadpoolctl, for workers of a
cluster started elsewhere), so a result does not depend on which worker computed it.

Ctrl-C (and SIGTERM, turned into ``SystemExit``) leaves the block through the context managers:
the client and the local cluster are closed, its worker processes killed.

Dask (the ``fleet`` extra) is imported when the first cluster starts.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, TypeVar

from dynid._util.optional import optional_import, require
from dynid._util.workers import sigterm_as_exit
from dynid.exceptions import InputError

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["LOCAL_CONFIG", "THREAD_ENV", "dask_client", "run_tasks"]

dask = optional_import("dask", "fleet", "the fleet runs on Dask distributed")
distributed = optional_import("distributed", "fleet", "the fleet runs on Dask distributed")

_R = TypeVar("_R")

#: Environment of local worker processes: numerical libraries on one thread each.
THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
}
#: Dask settings of a local cluster: no statistical profiler in the workers and a slower system
#: monitor (idle, each worker then used 2.5 % of a core instead of 4.5 %, measured here).
LOCAL_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "2s",
}


@contextlib.contextmanager
def dask_client(workers: int = 2, scheduler: str | None = None) -> Iterator[Client]:
    """A Dask client on a new local cluster of ``workers`` processes, or on ``scheduler``.

    Args:
        workers: worker processes of the local cluster (one thread each); ignored with
            ``scheduler``.
        scheduler: address of a running Dask scheduler (``tcp://HOST:8786``).

    Raises:
        InputError: ``workers`` < 1, or the scheduler cannot be reached.
        MissingDependencyError: Dask distributed is not installed.
    """
    require(dask, distributed)
    with contextlib.ExitStack() as stack:
        stack.enter_context(sigterm_as_exit())
        stack.enter_context(dask.config.set(LOCAL_CONFIG))
        if scheduler is not None:
            try:
                client = stack.enter_context(distributed.Client(scheduler, timeout="10s"))
            except (OSError, TimeoutError) as err:
                raise InputError(f"--scheduler {scheduler}: cannot connect ({err})") from None
        else:
            if not (isinstance(workers, int) and workers >= 1):
                raise InputError(f"workers must be an integer >= 1, not {workers!r}")
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    worker_dashboard_address=None,
                    # Shutdown races (a heartbeat to a closed scheduler) log tracebacks at ERROR;
                    # task failures still reach the caller through their futures.
                    silence_logs=logging.CRITICAL,
                    env=dict(THREAD_ENV),
                )
            )
            client = stack.enter_context(distributed.Client(cluster))
        yield client


def run_tasks(
    client: Client,
    func: Callable[..., _R],
    calls: Sequence[tuple[object, ...]],
    on_result: Callable[[int, _R], None],
    on_error: Callable[[int, BaseException], None] | None = None,
) -> None:
    """Submit ``func(*args)`` for every ``args`` of ``calls``; report each as it completes.

    Args:
        client: the Dask client.
        func: a module-level function (workers import it by name).
        calls: the arguments of each call (picklable).
        on_result: called here with (index in ``calls``, result), in completion order.
        on_error: called with (index, exception) for a task that raised (a worker that died,
            say); default: re-raise.
    """
    futures = {client.submit(func, *args, pure=False): i for i, args in enumerate(calls)}
    try:
        for future in distributed.as_completed(futures):
            index = futures[future]
            try:
                value = future.result()
            except Exception as err:
                if on_error is None:
                    raise
                on_error(index, err)
            else:
                on_result(index, value)
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
