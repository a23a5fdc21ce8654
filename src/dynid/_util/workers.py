"""Independent calls shared out between this process and spawned worker processes.

:class:`Workers` runs calls ``func(*args)`` on this process and ``jobs - 1`` spawned workers.
This process works too: it has imported everything already, where each worker pays its own
imports (about 2.7 s of CPU for dynid, Pinocchio and scipy on the 2-core development machine).
It takes the next call itself whenever every worker has one, after queueing a second one for
each worker, so that no worker waits for it. Results are reported in the order of the calls as
soon as each and all before it are done.

No worker outlives the context: on any error, Ctrl-C or SIGTERM (which raises
``SystemExit(143)`` inside it, main thread only) the workers are killed before the exception
propagates; a worker whose parent is gone (killed with SIGKILL) ends within half a second.
Workers ignore Ctrl-C (the parent handles it) and run BLAS on one thread, as does this process
inside the context, with one job too: the processes already fill the cores, idle BLAS threads
spinning beside them cost CPU (7 s of 60 on ``dynid paper --quick``), and a result must not
depend on ``jobs`` (BLAS on 2 threads and on 1 differ at ~1e-15 relative).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from types import TracebackType
from typing import TypeVar

from threadpoolctl import threadpool_limits

__all__ = ["Workers", "sigterm_as_exit"]

_R = TypeVar("_R")


def _start_worker() -> None:
    threadpool_limits(limits=1, user_api="blas")
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="dynid-parent-watch", daemon=True).start()


@contextlib.contextmanager
def sigterm_as_exit() -> Iterator[None]:
    """Inside the block, SIGTERM raises ``SystemExit(143)`` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


class Workers:
    """This process and ``jobs - 1`` spawned workers, as a context manager (see the module).

    Args:
        jobs: processes in all, this one included; 1 runs every call here, in order.

    Example:
        >>> with Workers(2) as workers:  # doctest: +SKIP
        ...     squares = workers.map(pow, [(k, 2) for k in range(10)])
    """

    def __init__(self, jobs: int) -> None:
        if not (isinstance(jobs, int) and jobs >= 1):
            raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
        self.jobs = jobs
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> Workers:
        # One BLAS thread here whatever ``jobs`` is: the workers run one, and BLAS results depend
        # on the thread count (~1e-15 relative), so every call gives the same bits on every path.
        self._stack.enter_context(threadpool_limits(limits=1, user_api="blas"))
        if self.jobs > 1:
            self._stack.enter_context(sigterm_as_exit())
            self._pool = self._stack.enter_context(
                concurrent.futures.ProcessPoolExecutor(
                    max_workers=self.jobs - 1,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=_start_worker,
                )
            )
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if error is not None and self._pool is not None:
            # Calls already running would otherwise be waited for.
            procs = getattr(self._pool, "_processes", None) or {}
            for proc in list(procs.values()):
                proc.terminate()
            self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None
        self._stack.close()

    def map(
        self,
        func: Callable[..., _R],
        calls: Sequence[tuple[object, ...]],
        *,
        order: Sequence[int] | None = None,
        before: Callable[[], None] | None = None,
        on_result: Callable[[int, _R], None] | None = None,
    ) -> list[_R]:
        """``[func(*args) for args in calls]``, shared out.

        Args:
            func: a module-level function (workers unpickle it by name).
            calls: the arguments of each call (picklable).
            order: the order in which to start the calls, e.g. the costliest first so that the
                cheap ones fill in at the end (default: as given; ignored with one process,
                which runs them as given).
            before: run here once the workers have their first calls, before this process
                takes any.
            on_result: called with (index, result) in the order of ``calls``, each as soon as
                it and all before it are done.

        Returns:
            The results, in the order of ``calls``.
        """
        results: dict[int, _R] = {}
        reported = 0

        def done(index: int, value: _R) -> None:
            nonlocal reported
            results[index] = value
            while reported in results:
                if on_result is not None:
                    on_result(reported, results[reported])
                reported += 1

        pool = self._pool
        if pool is None:
            if before is not None:
                before()
            for i, args in enumerate(calls):
                done(i, func(*args))
            return [results[i] for i in range(len(calls))]

        ready = list(range(len(calls)) if order is None else order)
        if sorted(ready) != list(range(len(calls))):
            raise ValueError("order must hold every index of calls once")
        flight: dict[concurrent.futures.Future[_R], int] = {}
        workers = self.jobs - 1

        def fill(depth: int) -> None:
            while ready and len(flight) < depth * workers:
                i = ready.pop(0)
                flight[pool.submit(func, *calls[i])] = i

        def collect(block: bool) -> None:
            finished, _ = concurrent.futures.wait(
                list(flight), timeout=None if block else 0, return_when="FIRST_COMPLETED"
            )
            for future in finished:
                done(flight.pop(future), future.result())

        fill(1)
        if before is not None:
            before()
        while len(results) < len(calls):
            collect(block=False)
            fill(1)
            if ready:
                i = ready.pop(0)
                fill(2)  # the workers' next calls, while this process is busy
                done(i, func(*calls[i]))
            elif flight:
                collect(block=True)
        return [results[i] for i in range(len(calls))]
