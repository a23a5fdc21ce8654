"""Progress bars on a terminal: over a long call's named steps, or over many items.

A bar is decoration: it is drawn only on a terminal, and without tqdm (the ``fleet`` extra)
commands run without one.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from dynid._util.optional import optional_import
from dynid.exceptions import MissingDependencyError

if TYPE_CHECKING:
    from tqdm import tqdm as Bar

__all__ = ["Steps", "terminal_bar"]

tqdm = optional_import("tqdm", "fleet", "progress bars need tqdm")


def terminal_bar(enabled: bool, **options: Any) -> Bar | None:
    """A tqdm bar on stderr with ``options``; None unless enabled, on a terminal, with tqdm."""
    if not (enabled and sys.stderr.isatty()):
        return None
    try:
        return tqdm.tqdm(file=sys.stderr, **options)
    except MissingDependencyError:
        return None


class Steps:
    """A tqdm bar over the pipeline's steps, shown once a step has lasted over a second.

    Silent unless ``enabled`` and stderr is a terminal (so logs and pipes stay clean), and
    without tqdm. A timer draws the bar one second into a step, so a long step (the automatic
    filter choice) shows what is running while it runs.

    Args:
        total: number of steps.
        enabled: whether to show anything at all.
        delay: seconds into a step before the bar is drawn.
        timer: ``threading.Timer``-like factory ``(delay, callback)`` (tests pass one that fires
            on demand instead of waiting).
    """

    def __init__(
        self,
        total: int,
        enabled: bool,
        *,
        delay: float = 1.0,
        timer: Callable[[float, Callable[[], None]], threading.Timer] = threading.Timer,
    ) -> None:
        self._lock = threading.Lock()
        self._delay = delay
        self._timer = timer
        self.bar = terminal_bar(
            enabled,
            total=total,
            desc="dynid identify",
            unit="step",
            leave=False,
            bar_format="{desc}: {n}/{total}{postfix} [{elapsed}]",
            delay=1e9,  # drawn by the timer only
        )

    def _show(self) -> None:
        with self._lock:
            if self.bar is not None:
                self.bar.delay = 0
                self.bar.refresh()

    @contextlib.contextmanager
    def step(self, what: str) -> Iterator[None]:
        if self.bar is None:
            yield
            return
        with self._lock:
            self.bar.set_postfix_str(what, refresh=False)
        timer = self._timer(self._delay, self._show)
        timer.daemon = True
        timer.start()
        try:
            yield
        finally:
            timer.cancel()
            with self._lock:
                self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            with self._lock:
                self.bar.close()
            self.bar = None
