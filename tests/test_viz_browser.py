"""The exported HTML and the live view, in a real headless Chromium (issue 6, section 3).

Needs the Debian package ``chromium`` (``/usr/bin/chromium``, or ``DYNID_CHROMIUM``) and Playwright
from PyPI (the ``test`` extra); ``.ci/run`` installs Chromium. Without either, every test here is
skipped with the reason; a Chromium that is present but fails to start is a failure, not a skip.
"""

import base64
import io
import os
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from _viz_synthetic import meshcat_servers, sinusoid_log
from dynid import load_robot
from dynid.viz import animate, play
from dynid.viz.animation import frame_indices

CHROMIUM = os.environ.get("DYNID_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
# This machine's closed network refuses connections; these keep Chromium from trying.
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]

try:
    from playwright import sync_api
except ImportError as err:  # absent, or installed without its dependencies
    pytest.skip(
        f"Playwright is not usable ({err}); install it with pip install '.[test]'",
        allow_module_level=True,
    )
if not Path(CHROMIUM).is_file():
    pytest.skip(
        f"Chromium not found at {CHROMIUM} (install the Debian package `chromium`, as .ci/run "
        "does, or set DYNID_CHROMIUM)",
        allow_module_level=True,
    )


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser):
    pg = browser.new_page(viewport={"width": 640, "height": 480})
    errors = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    yield pg
    pg.close()
    assert errors == []


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


def _open(page, tmp_path, html):
    path = tmp_path / "view.html"
    path.write_text(html, encoding="utf-8")
    page.goto(path.as_uri())
    page.wait_for_function(
        "() => window.viewer && viewer.animator && viewer.animator.actions.length > 0",
        timeout=60_000,
    )
    page.evaluate("() => viewer.animator.pause()")


def _seek(page, t):
    page.evaluate(f"() => viewer.animator.seek({t!r})")


def _node(page, path):
    """Local position and quaternion [x, y, z, w] of a meshcat node (its parents are identity)."""
    js = "(p) => { const o = viewer.scene_tree.find(p).object; "
    js += "return [o.position.toArray(), o.quaternion.toArray()]; }"
    pos, quat = page.evaluate(js, path)
    return np.array(pos), np.array(quat)


def _image(page):
    from PIL import Image

    url = page.evaluate("() => viewer.capture_image()")
    header, data = url.split(",", 1)
    assert header == "data:image/png;base64"
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"), dtype=float)


def _mass_pose(robot, q, link, length):
    """World position and orientation of the point mass at distance ``length`` along ``link``."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    oMf = data.oMf[robot.model.getFrameId(link)]
    return oMf.act(np.array([length, 0.0, 0.0])), pin.Quaternion(oMf.rotation).coeffs()


def _assert_same_rotation(qa, qb, atol=1e-6):
    np.testing.assert_allclose(qa, np.sign(np.dot(qa, qb)) * qb, atol=atol)


# three.js keeps key-frame values in Float32Array: poses match to float32 precision.
F32 = 1e-6


@pytest.mark.slow
def test_exported_arm4_page_plays_the_log_in_chromium(page, arm4, tmp_path):
    log = sinusoid_log(arm4, duration=4.0)
    _open(page, tmp_path, animate(arm4, log, thin=0.0))
    geoms = [g.name for g in arm4.visual_model.geometryObjects]
    roots = page.evaluate("() => viewer.animator.actions.map(a => a.getRoot().name)")
    assert sorted(roots) == sorted(geoms)  # one animation track set per visual geometry
    tracks = page.evaluate(
        "() => viewer.animator.actions.map(a => a.getClip().tracks.map(t => t.name).sort())"
    )
    assert all(t == [".position", ".quaternion"] for t in tracks)
    assert page.evaluate("() => viewer.animator.duration") == pytest.approx(log.duration, 1e-12)

    images = []
    keys = frame_indices(log.t, 30.0)  # the samples used as key frames
    for row in (keys[0], keys[37], keys[89], keys[-1]):
        t = float(log.t[row] - log.t[0])
        _seek(page, t)
        for link, length in (("link2", 0.8), ("link4", 0.2)):
            pos, quat = _node(page, ["meshcat", "robot", "visuals", f"{link}_1"])
            ref_pos, ref_quat = _mass_pose(arm4, log.q[row], link, length)
            np.testing.assert_allclose(pos, ref_pos, atol=F32)
            _assert_same_rotation(quat, ref_quat)
        images.append(_image(page))
    first = images[0]
    assert first.shape == (480, 640, 3)
    assert first.std() > 5.0  # not a blank canvas: background gradient, grid and robot
    robot_orange = np.sum((first[..., 0] > 180) & (first[..., 2] < 90))
    assert robot_orange > 100  # the orange point masses are in view
    moved = np.mean(np.any(np.abs(images[0] - images[2]) > 30, axis=-1))
    assert moved > 0.002  # the robot moved between the frames


@pytest.mark.slow
def test_seek_between_key_frames_interpolates_the_motion(page, arm4, tmp_path):
    log = sinusoid_log(arm4, duration=2.0)
    _open(page, tmp_path, animate(arm4, log, fps=30.0))
    t = 1.0 + 0.5 / 30  # halfway between two key frames
    _seek(page, t)
    pos, _ = _node(page, ["meshcat", "robot", "visuals", "link4_1"])
    ref, _ = _mass_pose(arm4, log.q[np.searchsorted(log.t, t)], "link4", 0.2)
    # Linear interpolation over 1/30 s of a motion at up to 0.5 Hz: chord error below 2 mm.
    assert np.linalg.norm(pos - ref) < 2e-3


@pytest.mark.slow
def test_ghost_robot_is_translucent_and_plays_the_compared_log(page, arm4, tmp_path):
    log = sinusoid_log(arm4, duration=2.0)
    other = sinusoid_log(arm4, duration=2.0, phase=1.5)
    _open(page, tmp_path, animate(arm4, log, compare=other, thin=0.0))
    assert page.evaluate("() => viewer.animator.actions.length") == 18
    material = page.evaluate(
        "() => { const m = viewer.scene_tree.find(['meshcat', 'ghost', 'visuals', 'link2_1', "
        "'<object>']).object.material; return [m.transparent, m.opacity]; }"
    )
    assert material == [True, pytest.approx(0.35)]
    row = 1500
    _seek(page, float(log.t[row]))
    ghost, _ = _node(page, ["meshcat", "ghost", "visuals", "link3_1"])
    robot, _ = _node(page, ["meshcat", "robot", "visuals", "link3_1"])
    np.testing.assert_allclose(ghost, _mass_pose(arm4, other.q[row], "link3", 0.6)[0], atol=F32)
    np.testing.assert_allclose(robot, _mass_pose(arm4, log.q[row], "link3", 0.6)[0], atol=F32)


@pytest.mark.slow
def test_ur5_meshes_load_and_render(page, tmp_path):
    ur5 = load_robot("ur5")
    log = sinusoid_log(ur5, duration=1.0)
    _open(page, tmp_path, animate(ur5, log))
    counts = page.evaluate(
        "(names) => names.map(n => viewer.scene_tree.find(['meshcat', 'robot', 'visuals', n, "
        "'<object>']).object.geometry.attributes.position.count)",
        [g.name for g in ur5.visual_model.geometryObjects],
    )
    assert counts == [g.geometry.num_vertices for g in ur5.visual_model.geometryObjects]
    image = _image(page)
    grey = np.sum(np.all(image > 170, axis=-1) & (np.ptp(image, axis=-1) < 20))
    assert grey > 200  # the light grey arm is drawn


@pytest.mark.slow
def test_live_view_streams_the_log_to_chromium_and_shuts_down(page, arm4):
    log = sinusoid_log(arm4, duration=3.0)
    ready, stop = threading.Event(), threading.Event()
    box = {}

    def on_start(server):
        box["pid"], box["url"] = server.pid, server.url
        ready.set()

    def run():
        box["result"] = play(arm4, log, speed=1.0, stop=stop, on_start=on_start, out=io.StringIO())

    before = meshcat_servers()
    thread = threading.Thread(target=run)
    thread.start()
    try:
        assert ready.wait(30)
        page.goto(box["url"])
        path = ["meshcat", "robot", "visuals", "link4_1"]
        page.wait_for_function(
            "(p) => viewer.scene_tree.find(p).object.position.lengthSq() > 0", arg=path
        )
        first, _ = _node(page, path)
        time.sleep(0.5)
        second, _ = _node(page, path)
    finally:
        stop.set()
        thread.join(30)
    assert not thread.is_alive()
    assert np.linalg.norm(second - first) > 1e-3  # the pose is updated while playing
    # Every streamed pose is the arm's pose at some time of the log.
    reach = np.array([_mass_pose(arm4, q, "link4", 0.2)[0] for q in log.q])
    for pos in (first, second):
        assert np.min(np.linalg.norm(reach - pos, axis=1)) < 2e-3
    assert box["result"].frames > 5
    assert box["pid"] not in meshcat_servers() and meshcat_servers() == before
