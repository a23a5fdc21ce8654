"""``dynid view`` and ``dynid plot`` from the command line: outputs, messages, refusals."""

import _thread
import threading

import numpy as np
import pytest

from _viz_synthetic import decode_commands, meshcat_servers, sinusoid_log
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
        (["--urdf", "arm4", "--lock", "joint4"], "expected JOINT=POSITION"),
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


def test_view_live_runs_until_ctrl_c_and_shuts_the_server_down(logs, capsys):
    before = meshcat_servers()
    timer = threading.Timer(2.0, _thread.interrupt_main)
    timer.start()
    try:
        code = main(["view", "--urdf", "arm4", str(logs / "arm4.csv"), "--speed", "3"])
    finally:
        timer.cancel()
    out = capsys.readouterr().out
    assert code == 0
    assert "dynid view: open http://127.0.0.1:" in out
    assert "meshcat server shut down" in out
    assert meshcat_servers() == before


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
    assert main(["plot", str(logs / "arm4.csv"), "--out", str(tmp_path / "absent")]) == 2
    assert "no such directory" in capsys.readouterr().err
    assert main(["plot", str(logs / "arm4.csv"), "--out", str(tmp_path), "--quantities", "x"]) == 2
    assert "unknown quantity 'x'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
