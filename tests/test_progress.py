"""The step progress bar of ``dynid identify`` (dynid._util.progress): on a terminal, only late."""

import io
import sys
from typing import ClassVar

from dynid._util.progress import Steps


class Terminal(io.StringIO):
    def isatty(self):
        return True


class ManualTimer:
    """A threading.Timer stand-in that fires only when the test says so (no sleeping)."""

    made: ClassVar[list["ManualTimer"]] = []

    def __init__(self, delay, callback):
        self.delay, self.callback, self.cancelled = delay, callback, False
        ManualTimer.made.append(self)

    daemon = True

    def start(self):
        pass

    def cancel(self):
        self.cancelled = True

    def fire(self):
        if not self.cancelled:
            self.callback()


def test_bar_drawn_only_once_a_step_outlasts_its_delay(monkeypatch):
    tty = Terminal()
    monkeypatch.setattr(sys, "stderr", tty)
    ManualTimer.made.clear()
    steps = Steps(3, enabled=True, delay=1.0, timer=ManualTimer)
    with steps.step("quick"):
        pass
    ManualTimer.made[-1].fire()  # the step ended first: its timer was cancelled
    assert tty.getvalue() == ""
    with steps.step("slow step"):
        assert ManualTimer.made[-1].delay == 1.0
        ManualTimer.made[-1].fire()  # the delay passed while the step runs
    with steps.step("last"):
        pass
    steps.close()
    assert "dynid identify" in tty.getvalue() and "slow step" in tty.getvalue()


def test_silent_when_disabled_or_not_a_terminal(monkeypatch):
    monkeypatch.setattr(sys, "stderr", Terminal())
    assert Steps(3, enabled=False).bar is None
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert Steps(3, enabled=True).bar is None
