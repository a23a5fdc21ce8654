"""``dynid view`` and ``dynid plot`` from the command line: outputs, messages, refusals.

The live view runs in a child process that sets its signal handlers explicitly (a child of pytest
may inherit SIGINT ignored) and reports, through a hook, where it is: each signal is sent once the
child says it has reached the point under test, never after a sleep, and every wait is bounded.
"""

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import dynid
from _viz_synthetic import decode_commands, sinusoid_log
from dynid import load_robot, write_log
from dynid.cli import main


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    arm4 = load_robot("arm4")
    write_log(sinusoid_log(arm4, duration=2.0), d / "arm4.csv")
    write_log(sinusoid_log(arm4, duration=2.0, phase=1.0), d / "arm4_b.npz")
    return d


def test_view_html_writes_a_playable_page(logs, tmp_path, capsys):
    out = tmp_path / "arm4.html"
    code = main(["view", "--urdf", "arm4", str(logs / "arm4.csv"), "--html", str(out)])
    assert code == 0
    message = capsys.readouterr().out
    assert message.startswith(f"dynid view: wrote {out} (") and "2 s of motion" in message
    commands = decode_commands(out.read_text())
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert len(anim["animations"]) == 9
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left behind


def test_view_html_with_a_ghost_and_options(logs, tmp_path):
    out = tmp_path / "cmp.html"
    argv = ["view", "--urdf", "arm4", str(logs / "arm4.csv"), "--compare", str(logs / "arm4_b.npz")]
    assert main([*argv, "--html", str(out), "--fps", "10", "--thin", "0"]) == 0
    (anim,) = [c for c in decode_commands(out.read_text()) if c["type"] == "set_animation"]
    paths = {a["path"] for a in anim["animations"]}
    assert len(paths) == 18 and "/meshcat/ghost/visuals/link4_1" in paths
    clip = next(
        a["clip"] for a in anim["animations"] if a["path"].endswith("robot/visuals/link4_1")
    )
    assert clip["fps"] == 10.0 and len(clip["tracks"][0]["keys"]) == 21  # 2 s at 10 fps


@pytest.mark.parametrize(
    ("extra", "pattern"),
    [
        (["--urdf", "ur5"], "joints missing from the log: shoulder_pan_joint"),
        (["--urdf", "arm4", "--fps", "-1"], "fps must be a positive number"),
        (["--urdf", "arm4", "--lock", "joint4"], "'joint4' is not NAME=VALUE"),
        (["--urdf", "arm4", "--lock", "joint4=nan"], "joint4=nan: the value must be finite"),
        (["--urdf", "arm4", "--lock", "joint4=0", "--lock", "joint4=0.1"], "joint4 is given twice"),
        (["--urdf", "arm4", "--lock", "joint4=0,joint4=0"], "joint4 is given twice"),
        (["--urdf", "nosuchrobot"], "not an example-robot-data robot"),
    ],
)
def test_view_bad_input_is_one_line_and_exit_code_2(logs, tmp_path, capsys, extra, pattern):
    out = tmp_path / "x.html"
    code = main(["view", str(logs / "arm4.csv"), "--html", str(out), *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("dynid view: error: ") and pattern in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_view_refuses_to_overwrite_its_input(logs, capsys):
    log = logs / "arm4.csv"
    before = log.read_bytes()
    assert main(["view", "--urdf", "arm4", str(log), "--html", str(log)]) == 2
    assert "would overwrite the input" in capsys.readouterr().err
    assert log.read_bytes() == before


# The child: `dynid` with SIGINT and SIGTERM handled as in a terminal, and a hook that reports the
# server's pid and can hold the start-up (argv[1]): "popen", right after the server process is
# created and before the viewer holds it; "urls", while the server starts; "" for no hold.
CHILD = """
import signal, sys, time
signal.signal(signal.SIGINT, signal.default_int_handler)
signal.signal(signal.SIGTERM, signal.SIG_DFL)
import dynid.viz.scene as scene
hold, start_server, read_urls = sys.argv[1], scene._start_server, scene._read_urls

def say(text):
    print("hook: " + text, flush=True)

def _start_server(*args):
    proc = start_server(*args)
    say(f"server {proc.pid}")
    if hold == "popen":
        say("holding")
        time.sleep(600)
    return proc

def _read_urls(proc, timeout):
    if hold == "urls":
        say("holding")
        time.sleep(600)
    return read_urls(proc, timeout)

scene._start_server, scene._read_urls = _start_server, _read_urls
from dynid.cli import main
sys.exit(main(sys.argv[2:]))
"""

READY = "dynid view: open http://127.0.0.1:"


class LiveView:
    """``dynid view`` (live) in a child process, whose stdout lines are read as they come."""

    def __init__(self, log: Path, hold: str, tmp_path: Path) -> None:
        env = dict(os.environ)
        src = str(Path(dynid.__file__).parents[1])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH")) if p)
        argv = ["view", "--urdf", "arm4", str(log), "--speed", "3"]
        self._err = tmp_path / "stderr.txt"
        with self._err.open("wb") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-c", CHILD, hold, *argv],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=err,
                env=env,
            )
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.server: int | None = None

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._queue.put(line.decode())
        self._queue.put(None)

    def wait_for(self, prefix: str, timeout: float = 120.0) -> None:
        """Read stdout up to a line starting with ``prefix`` (fail after ``timeout`` s)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self._queue.get(timeout=max(deadline - time.monotonic(), 0.0))
            except queue.Empty:
                pytest.fail(f"no {prefix!r} line within {timeout:g} s: {self.lines}")
            if line is None:
                pytest.fail(f"the view exited before a {prefix!r} line: {self.lines}")
            self.lines.append(line)
            if line.startswith("hook: server "):
                self.server = int(line.split()[-1])
            if line.startswith(prefix):
                return

    def finish(self, timeout: float = 60.0) -> tuple[int, str, str]:
        """Exit code, stdout and stderr once the child ends (killed after ``timeout`` s)."""
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.close()
            pytest.fail(f"the view did not stop within {timeout:g} s")
        self._reader.join(timeout=10.0)
        while not self._queue.empty():
            line = self._queue.get()
            if line is not None:
                self.lines.append(line)
        return code, "".join(self.lines), self._err.read_text()

    def close(self) -> None:
        """Kill the child and a server it left behind (after a failure)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self.server is not None and _server_alive(self.server):
            os.kill(self.server, signal.SIGKILL)
        self.proc.stdout.close()


@pytest.fixture
def live_view(tmp_path, logs):
    views = []

    def start(hold=""):
        views.append(LiveView(logs / "arm4.csv", hold, tmp_path))
        return views[-1]

    yield start
    for view in views:
        view.close()


def _server_alive(pid: int) -> bool:
    """Whether process ``pid`` is a running (not zombie) meshcat server, from /proc."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X") and b"meshcat.servers.zmqserver" in cmd


def _server_ends(pid: int, timeout: float = 30.0) -> bool:
    """Whether server ``pid`` is gone within ``timeout`` s (it ends once its owner is gone)."""
    deadline = time.monotonic() + timeout
    while _server_alive(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


@pytest.mark.slow
@pytest.mark.parametrize(
    ("signum", "code", "how"),
    [(signal.SIGINT, 130, "Ctrl-C"), (signal.SIGTERM, 143, "SIGTERM")],
)
def test_view_live_plays_until_a_signal_and_shuts_the_server_down(live_view, signum, code, how):
    view = live_view()
    view.wait_for(READY)
    assert view.server is not None and _server_alive(view.server)
    view.proc.send_signal(signum)
    exit_code, out, err = view.finish()
    assert exit_code == code
    last = out.splitlines()[-1]
    assert last.startswith(f"dynid view: stopped by {how} after ")
    assert last.endswith("s of log); meshcat server shut down")
    assert "Traceback" not in err
    assert not _server_alive(view.server)  # killed and reaped before the view exited


@pytest.mark.slow
@pytest.mark.parametrize(
    ("hold", "signum", "code", "how"),
    [
        ("popen", signal.SIGINT, 130, "Ctrl-C"),
        ("popen", signal.SIGTERM, 143, "SIGTERM"),
        ("urls", signal.SIGINT, 130, "Ctrl-C"),
        ("urls", signal.SIGTERM, 143, "SIGTERM"),
    ],
)
def test_view_live_signal_during_startup_leaves_no_server(live_view, hold, signum, code, how):
    view = live_view(hold)
    view.wait_for("hook: holding")
    assert view.server is not None and _server_alive(view.server)
    view.proc.send_signal(signum)
    exit_code, out, err = view.finish()
    assert exit_code == code
    assert err == f"dynid view: stopped by {how} during start-up\n"
    assert READY not in out
    # With "urls" the view has killed and reaped it; with "popen" the view never held it, and the
    # server ends by itself once the pipe from its owner closes.
    assert _server_ends(view.server, timeout=0.0 if hold == "urls" else 30.0)


@pytest.mark.slow
def test_view_live_killed_leaves_no_server(live_view):
    view = live_view()
    view.wait_for(READY)
    view.proc.kill()  # SIGKILL: no handler, no finally
    exit_code, _, _ = view.finish()
    assert exit_code == -signal.SIGKILL
    assert _server_ends(view.server)


def test_plot_writes_waveforms(logs, tmp_path, capsys):
    assert main(["plot", str(logs / "arm4.csv"), "--out", str(tmp_path), "--urdf", "arm4"]) == 0
    png = tmp_path / "waveforms.png"
    assert capsys.readouterr().out == f"dynid plot: wrote {png}\n"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    with Image.open(png) as img:
        assert img.size[0] > 800 and img.size[1] > 600
        pixels = np.asarray(img.convert("L"), dtype=float)
    assert pixels.std() > 10  # axes, lines and text drawn, not a blank canvas
    assert main(["plot", str(logs / "arm4_b.npz"), "--out", str(tmp_path), "--format", "svg",
                 "--quantities", "q,dq,ddq"]) == 0  # fmt: skip
    assert (tmp_path / "waveforms.svg").read_text().count('<g id="axes_') == 3


def test_plot_errors(logs, tmp_path, capsys):
    out = tmp_path / "absent"
    assert main(["plot", str(logs / "arm4.csv"), "--out", str(out), "--quantities", "x"]) == 2
    assert "unknown quantity 'x'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # no directory made for a plot that failed
