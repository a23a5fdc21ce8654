"""How the ``dynid`` process ends (``dynid.cli.entry``): exit code, output, exit handlers, threads.

A finished command exits with its code, after its output is flushed, the exit handlers have run
and every other (non-daemon) thread has ended.
"""

import subprocess
import sys

import pytest


def run(*argv, thread=False, timeout=120):
    program = (
        "import atexit, sys, threading, time\n"
        "from dynid import cli\n"
        "atexit.register(lambda: print('exit handler ran'))\n"
        f"sys.argv = ['dynid', *{list(argv)!r}]\n"
        + (
            "threading.Thread(target=lambda: (time.sleep(0.5), print('thread done'))).start()\n"
            if thread
            else ""
        )
        + "cli.entry()\n"
    )
    return subprocess.run(
        [sys.executable, "-c", program], capture_output=True, text=True, timeout=timeout
    )


def test_a_finished_command_keeps_its_output_handlers_and_exit_code(tmp_path):
    out = tmp_path / "log.csv"
    res = run("simulate", "--urdf", "arm4", "--duration", "0.05", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith(f"wrote {out}: 51 samples x 4 joints")
    assert res.stdout.rstrip().endswith("exit handler ran")
    assert out.read_text().count("\n") == 52  # header + 51 rows, complete


def test_an_error_keeps_its_message_and_exit_code_2(tmp_path):
    res = run("simulate", "--urdf", str(tmp_path / "none.urdf"), "--out", str(tmp_path / "x.csv"))
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"dynid simulate: error: {tmp_path / 'none.urdf'}: no such URDF file"
    ]
    assert "exit handler ran" in res.stdout


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_a_live_thread_is_not_cut_off(tmp_path):
    res = run(
        "simulate", "--urdf", "arm4", "--duration", "0.05", "--out", str(tmp_path / "a.csv"),
        thread=True,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "thread done" in res.stdout and "exit handler ran" in res.stdout
