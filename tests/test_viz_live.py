"""Live view: it serves the viewer, plays in real time scaled by speed, and stops cleanly.

"Cleanly" means: the meshcat server process is gone (killed and reaped) and its port is closed,
whether playback ends by a stop event, by Ctrl-C or after one pass. The browser side of the live
view is in test_viz_browser.py.
"""

import _thread
import io
import threading
import time
import urllib.error
import urllib.request

import pytest

from _viz_synthetic import meshcat_servers, sinusoid_log
from dynid import load_robot
from dynid.exceptions import InputError, JointMismatchError
from dynid.viz import play


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


def _closed(url):
    try:
        urllib.request.urlopen(url, timeout=5)
    except urllib.error.URLError as err:
        return isinstance(err.reason, ConnectionRefusedError)
    return False


def test_stop_event_ends_playback_and_kills_the_server(arm4):
    log = sinusoid_log(arm4, duration=2.0)
    stop, box = threading.Event(), {}
    out = io.StringIO()

    def on_start(server):
        box["pid"], box["url"] = server.pid, server.url
        assert box["pid"] in meshcat_servers()
        with urllib.request.urlopen(server.url, timeout=10) as reply:  # the viewer page is served
            box["page"] = reply.read().decode()
        threading.Timer(0.8, stop.set).start()

    before = meshcat_servers()
    result = play(arm4, log, speed=2.0, stop=stop, on_start=on_start, out=out)
    assert "MeshCat" in box["page"]
    assert out.getvalue() == f"dynid view: open {box['url']} in a browser (Ctrl-C to stop)\n"
    assert result.url == box["url"] and not result.interrupted
    assert 0.7 < result.wall_time < 3.0
    assert result.log_time == pytest.approx(2.0 * result.wall_time)
    assert result.frames >= 5
    assert box["pid"] not in meshcat_servers() and meshcat_servers() == before
    assert _closed(box["url"])


@pytest.mark.parametrize("speed", [2.0, 4.0])
def test_one_pass_lasts_the_log_duration_divided_by_speed(arm4, speed):
    log = sinusoid_log(arm4, duration=2.0)
    start = time.monotonic()
    result = play(arm4, log, speed=speed, loop=False, out=io.StringIO())
    elapsed = time.monotonic() - start
    assert result.log_time == pytest.approx(log.duration)
    # Real time scaled by speed: the pass takes duration / speed of wall-clock time (plus one
    # frame period; the loaded machine may add some delay, never remove any).
    assert log.duration / speed <= result.wall_time < log.duration / speed + 0.5
    assert elapsed >= result.wall_time
    assert result.frames <= 30 * result.wall_time + 2


def test_ctrl_c_stops_playback_and_kills_the_server(arm4):
    log = sinusoid_log(arm4, duration=1.0)
    box = {}

    def on_start(server):
        box["pid"], box["url"] = server.pid, server.url
        threading.Timer(0.5, _thread.interrupt_main).start()

    before = meshcat_servers()
    result = play(arm4, log, on_start=on_start, out=io.StringIO())
    assert result.interrupted
    assert box["pid"] not in meshcat_servers() and meshcat_servers() == before
    assert _closed(box["url"])


def test_error_during_startup_kills_the_server(arm4):
    log = sinusoid_log(arm4, duration=1.0)
    box = {}

    def on_start(server):
        box["pid"] = server.pid
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        play(arm4, log, on_start=on_start, out=io.StringIO())
    assert box["pid"] not in meshcat_servers()


def test_bad_arguments_fail_before_a_server_starts(arm4):
    log = sinusoid_log(arm4, duration=0.5)
    before = meshcat_servers()
    with pytest.raises(InputError, match="speed"):
        play(arm4, log, speed=0.0)
    with pytest.raises(InputError, match="fps"):
        play(arm4, log, fps=float("nan"))
    with pytest.raises(JointMismatchError):
        play(arm4, log, compare=log.select(("joint1",)))
    assert meshcat_servers() == before
