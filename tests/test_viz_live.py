"""Live view: it serves the viewer, plays in real time scaled by speed, and stops cleanly.

"Cleanly" means: the meshcat server process is gone (killed and reaped) and its port is closed,
whether playback ends by a stop event, by Ctrl-C or after one pass, and whether Ctrl-C comes
during start-up, playback or shutdown. Signals are raised at the point under test, from inside
the view (no timers); SIGINT's handler is set explicitly, since pytest may have inherited it
ignored. SIGTERM and signals from outside are tested on the command line (test_viz_cli.py), where
a mistake cannot kill pytest. The browser side of the live view is in test_viz_browser.py.
"""

import io
import signal
import threading
import time
import urllib.error
import urllib.request

import pytest

import dynid.viz.live
import dynid.viz.scene
from _viz_synthetic import meshcat_servers, sinusoid_log
from dynid import load_robot
from dynid.exceptions import InputError, JointMismatchError
from dynid.viz import MeshcatServer, play


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


@pytest.fixture
def sigint():
    """SIGINT raises KeyboardInterrupt during the test, as in a terminal (restored after)."""
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, saved)


@pytest.fixture
def failsafe():
    """A stop event set after 60 s, so that a test whose signal is lost still ends."""
    stop = threading.Event()
    timer = threading.Timer(60.0, stop.set)
    timer.start()
    yield stop
    timer.cancel()


def _closed(url):
    try:
        urllib.request.urlopen(url, timeout=5)
    except urllib.error.URLError as err:
        return isinstance(err.reason, ConnectionRefusedError)
    return False


@pytest.mark.slow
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


@pytest.mark.slow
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


def _interrupt_at_call(server, n):
    """Make the ``n``-th later request to the server raise SIGINT first (in the main thread)."""
    request, calls = server.request, [0]

    def counted(*args, **kwargs):
        calls[0] += 1
        if calls[0] == n:
            signal.raise_signal(signal.SIGINT)
        return request(*args, **kwargs)

    server.request = counted


@pytest.mark.slow
def test_ctrl_c_stops_playback_and_kills_the_server(arm4, sigint, failsafe):
    log = sinusoid_log(arm4, duration=1.0)
    box = {}

    def on_start(server):
        box["pid"], box["url"] = server.pid, server.url
        box["handlers"] = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
        _interrupt_at_call(server, 4 * 9 + 1)  # the first request of frame 5 (9 nodes a frame)

    before = meshcat_servers()
    result = play(arm4, log, on_start=on_start, stop=failsafe, out=io.StringIO())
    assert not failsafe.is_set()
    assert result.interrupted and result.signum == signal.SIGINT
    assert result.frames == 4  # the loop stopped at the signal
    assert box["pid"] not in meshcat_servers() and meshcat_servers() == before
    assert _closed(box["url"])
    # The view handled both signals while it ran, and put the handlers back.
    assert signal.default_int_handler not in box["handlers"]
    assert signal.SIG_DFL not in box["handlers"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


@pytest.mark.slow
def test_an_ignored_sigint_is_left_alone(arm4):
    log = sinusoid_log(arm4, duration=0.3)
    box = {}
    saved = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        play(arm4, log, speed=3.0, loop=False, on_start=lambda s: box.update(
            handler=signal.getsignal(signal.SIGINT)), out=io.StringIO())  # fmt: skip
        assert box["handler"] is signal.SIG_IGN
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, saved)


def _raise_sigint_before(monkeypatch, module, name, box):
    """Replace ``module.name`` by a function that notes a pid, raises SIGINT, then goes on."""
    func = getattr(module, name)

    def wrapper(first, *args, **kwargs):
        box["pid"] = first.pid  # a Popen or a MeshcatServer
        signal.raise_signal(signal.SIGINT)
        return func(first, *args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)


@pytest.mark.parametrize(
    ("module", "name"),
    [
        (dynid.viz.scene, "_read_urls"),  # the server process runs, the viewer does not exist yet
        (dynid.viz.live, "load_scene"),  # the viewer is connected, the robot is being loaded
    ],
)
def test_ctrl_c_during_startup_kills_the_server(arm4, sigint, monkeypatch, module, name):
    log = sinusoid_log(arm4, duration=0.5)
    box = {}
    _raise_sigint_before(monkeypatch, module, name, box)
    before = meshcat_servers()
    with pytest.raises(KeyboardInterrupt):
        play(arm4, log, out=io.StringIO())
    assert box["pid"] not in meshcat_servers() and meshcat_servers() == before
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


@pytest.mark.slow
def test_ctrl_c_during_shutdown_does_not_break_it_off(arm4, sigint, monkeypatch, failsafe):
    log = sinusoid_log(arm4, duration=0.3)
    box = {}
    close = MeshcatServer.close

    def close_interrupted(server):
        box["pid"] = server.pid
        signal.raise_signal(signal.SIGINT)
        close(server)

    monkeypatch.setattr(MeshcatServer, "close", close_interrupted)
    before = meshcat_servers()
    # After a pass that ended by itself, the signal is raised once the server is gone.
    with pytest.raises(KeyboardInterrupt):
        play(arm4, log, speed=3.0, loop=False, out=io.StringIO())
    assert box["pid"] not in meshcat_servers() and meshcat_servers() == before
    # After a Ctrl-C, a second one while shutting down is ignored.
    result = play(arm4, log, on_start=lambda s: _interrupt_at_call(s, 1), stop=failsafe,
                  out=io.StringIO())  # fmt: skip
    assert result.signum == signal.SIGINT and not failsafe.is_set()
    assert box["pid"] not in meshcat_servers() and meshcat_servers() == before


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
