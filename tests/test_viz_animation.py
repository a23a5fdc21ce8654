"""HTML export: key-frame selection and thinning, and the content of the exported page.

The page's meshcat commands are decoded from the HTML and compared with Pinocchio's forward
kinematics computed independently (link frames, not the geometry placements the exporter uses).
The browser side is in test_viz_browser.py.
"""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation, Slerp

from _viz_synthetic import decode_commands, meshcat_servers, sinusoid_log
from dynid import Log, load_robot
from dynid.exceptions import InputError, JointMismatchError, ModelError, SignalError
from dynid.viz import animate, write_html
from dynid.viz.animation import frame_indices, thin_keyframes
from dynid.viz.scene import quaternions_from_rotations

ARM4_GEOMS = (
    "base_link_0",
    "link1_0",
    "link1_1",
    "link2_0",
    "link2_1",
    "link3_0",
    "link3_1",
    "link4_0",
    "link4_1",
)
# Distance of each arm4 point mass from its joint, l_o [m] (models/arm4.urdf, paper's θ).
ARM4_L = {"link1": 0.4, "link2": 0.8, "link3": 0.6, "link4": 0.2}


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


def _animation(commands):
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def _track(clip, name):
    (track,) = [tr for tr in clip["tracks"] if tr["name"] == f".{name}"]
    return np.array([k["time"] for k in track["keys"]]), np.array(
        [k["value"] for k in track["keys"]]
    )


# --- quaternions, frames, thinning -------------------------------------------------------------


def test_quaternions_match_pinocchio_including_half_turns():
    rng = np.random.default_rng(1)
    vecs = rng.normal(size=(200, 3))
    vecs *= (rng.uniform(0, np.pi, 200) / np.linalg.norm(vecs, axis=1))[:, None]
    vecs[:3] = [[np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi]]  # trace = -1: the hard case
    rots = np.array([pin.exp3(v) for v in vecs])
    ours = quaternions_from_rotations(rots)
    ref = np.array([pin.Quaternion(r).coeffs() for r in rots])  # [x, y, z, w]
    sign = np.sign(np.sum(ours * ref, axis=1))[:, None]
    np.testing.assert_allclose(ours, sign * ref, atol=1e-12)
    assert np.all(ours[:, 3] >= 0)


def test_frame_indices_keep_ends_and_respect_fps():
    t = np.arange(0, 2.0005, 0.001)
    idx = frame_indices(t, 30.0)
    assert idx[0] == 0 and idx[-1] == t.size - 1
    assert np.all(np.diff(idx) > 0)
    gaps = np.diff(t[idx[:-1]])
    np.testing.assert_allclose(gaps, 1 / 30, atol=0.001 + 1e-9)
    assert len(idx) == 61 or len(idx) == 62


def test_frame_indices_keep_every_sample_of_a_slow_log():
    t = np.array([0.0, 0.1, 0.25, 0.4, 1.0])
    np.testing.assert_array_equal(frame_indices(t, 30.0), np.arange(5))


def _replay(times, pos, quat, keep):
    """Interpolate the kept keys at every frame as three.js does (scipy's Slerp, np.interp)."""
    p = np.column_stack([np.interp(times, times[keep], pos[keep, i]) for i in range(3)])
    q = Slerp(times[keep], Rotation.from_quat(quat[keep]))(times).as_quat()
    return p, q


@pytest.mark.parametrize("tol", [1e-5, 1e-4, 1e-3, 1e-2])
def test_thinned_keyframes_reproduce_every_frame_within_tolerance(tol):
    rng = np.random.default_rng(int(tol * 1e5))
    times = np.sort(rng.uniform(0, 5, 150))
    times[0], times[-1] = 0.0, 5.0
    pos = np.column_stack([np.sin(times), np.cos(2 * times), 0.1 * times**2])
    rot = Rotation.from_rotvec(np.column_stack([np.sin(times), 0.5 * times, np.zeros_like(times)]))
    quat = rot.as_quat()
    keep = thin_keyframes(times, pos, quat, tol)
    assert keep[0] == 0 and keep[-1] == times.size - 1
    p, q = _replay(times, pos, quat, keep)
    assert np.max(np.linalg.norm(p - pos, axis=1)) <= tol * (1 + 1e-9)
    angle = (Rotation.from_quat(q).inv() * rot).magnitude()
    assert np.max(angle) <= tol * (1 + 1e-6) + 1e-9
    assert len(keep) < times.size or tol < 1e-4


def test_thinning_keeps_two_keys_of_a_fixed_or_uniformly_moving_body():
    times = np.linspace(0, 3, 91)
    fixed = thin_keyframes(times, np.zeros((91, 3)), np.tile([0, 0, 0, 1.0], (91, 1)), 0.0)
    np.testing.assert_array_equal(fixed, [0, 90])
    line = np.column_stack([times, 2 * times, -times])
    quat = Rotation.from_rotvec(np.column_stack([0 * times, 0 * times, 0.3 * times])).as_quat()
    np.testing.assert_array_equal(thin_keyframes(times, line, quat, 1e-9), [0, 90])


def test_thinning_with_zero_tolerance_keeps_every_curved_frame():
    times = np.linspace(0, 1, 40)
    pos = np.column_stack([times**2, 0 * times, 0 * times])
    quat = np.tile([0, 0, 0, 1.0], (40, 1))
    np.testing.assert_array_equal(thin_keyframes(times, pos, quat, 0.0), np.arange(40))


# --- exported page content ---------------------------------------------------------------------


@pytest.mark.slow
def test_page_holds_one_clip_per_geometry_at_forward_kinematics_poses(arm4):
    log = sinusoid_log(arm4, duration=3.0, t0=5.0)
    before = meshcat_servers()
    html = animate(arm4, log, fps=25.0, thin=0.0, title="a <test>")
    assert meshcat_servers() == before  # the server was shut down
    assert "<title>dynid: a &lt;test&gt;</title>" in html
    clips = _animation(decode_commands(html))
    assert sorted(clips) == sorted(f"/meshcat/robot/visuals/{g}" for g in ARM4_GEOMS)
    model, data = arm4.model, arm4.model.createData()
    for link, length in ARM4_L.items():
        clip = clips[f"/meshcat/robot/visuals/{link}_1"]  # the point mass of the link
        assert clip["fps"] == 25.0
        assert {tr["name"] for tr in clip["tracks"]} == {".position", ".quaternion"}
        frames, pos = _track(clip, "position")
        qframes, quat = _track(clip, "quaternion")
        np.testing.assert_array_equal(frames, qframes)
        assert frames[0] == 0.0
        assert frames[-1] / 25.0 == pytest.approx(log.duration, abs=1e-12)
        times = log.t[0] + frames / 25.0
        rows = np.searchsorted(log.t, times - 1e-9)
        np.testing.assert_allclose(log.t[rows], times, atol=1e-9)  # keys sit on samples
        frame_id = model.getFrameId(link)
        for row, p, qt in zip(rows, pos, quat, strict=True):
            pin.framesForwardKinematics(model, data, log.q[row])
            oMf = data.oMf[frame_id]
            np.testing.assert_allclose(p, oMf.act(np.array([length, 0.0, 0.0])), atol=1e-12)
            ref = pin.Quaternion(oMf.rotation).coeffs()
            assert abs(abs(np.dot(qt, ref)) - 1.0) < 1e-12


def test_base_is_thinned_to_two_keys_and_nothing_is_scaled(arm4):
    log = sinusoid_log(arm4, duration=2.0)
    commands = decode_commands(animate(arm4, log))
    frames, _ = _track(_animation(commands)["/meshcat/robot/visuals/base_link_0"], "position")
    np.testing.assert_allclose(frames, [0.0, 60.0])
    assert not [c for c in commands if c["type"] == "set_property" and c["property"] == "scale"]


def test_ghost_is_translucent_and_follows_the_compared_log(arm4):
    log = sinusoid_log(arm4, duration=2.0)
    other = sinusoid_log(arm4, duration=3.0, phase=1.0, source="other")
    commands = decode_commands(animate(arm4, log, compare=other, thin=0.0))
    clips = _animation(commands)
    assert len(clips) == 2 * len(ARM4_GEOMS)
    ghost_objects = [c for c in commands if c["type"] == "set_object" and "/ghost/" in c["path"]]
    assert len(ghost_objects) == len(ARM4_GEOMS)
    for cmd in ghost_objects:
        (material,) = cmd["object"]["materials"]
        assert material["transparent"] is True and material["opacity"] == pytest.approx(0.35)
    frames, pos = _track(clips["/meshcat/ghost/visuals/link4_1"], "position")
    assert frames[-1] / 30.0 == pytest.approx(other.duration)
    model, data = arm4.model, arm4.model.createData()
    pin.framesForwardKinematics(model, data, other.q[-1])
    np.testing.assert_allclose(
        pos[-1], data.oMf[model.getFrameId("link4")].act(np.array([0.2, 0, 0]))
    )


def _scaled_mesh_robot(tmp_path, relative=False):
    """A one-joint robot whose visual is an STL in millimetres with scale 0.001."""
    stl = tmp_path / "tet.stl"
    corners = [(0, 0, 0), (1000, 0, 0), (0, 1000, 0), (0, 0, 1000)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    lines = ["solid t"]
    for f in faces:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {' '.join(str(c) for c in corners[i])}" for i in f]
        lines += ["endloop", "endfacet"]
    stl.write_text("\n".join([*lines, "endsolid t"]) + "\n")
    urdf = tmp_path / "mm.urdf"
    urdf.write_text(
        f"""<robot name="mm"><link name="base"/>
        <joint name="j" type="revolute"><parent link="base"/><child link="l"/>
        <axis xyz="0 0 1"/><limit lower="-2" upper="2" velocity="1" effort="1"/></joint>
        <link name="l"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
        <visual><origin xyz="0.5 0 0"/>
        <geometry><mesh filename="{stl.name if relative else stl}" scale="0.001 0.001 0.001"/>
        </geometry></visual>
        </link></robot>"""
    )
    return load_robot(urdf)


@pytest.mark.slow
def test_mesh_scale_is_set_once_and_key_frames_stay_unscaled(tmp_path):
    robot = _scaled_mesh_robot(tmp_path)
    log = sinusoid_log(robot, duration=1.0)
    commands = decode_commands(animate(robot, log, mesh_files=True, thin=0.0))
    scales = [c for c in commands if c["type"] == "set_property" and c["property"] == "scale"]
    assert [(c["path"], c["value"]) for c in scales] == [
        ("/meshcat/robot/visuals/l_0", [0.001, 0.001, 0.001])
    ]
    frames, pos = _track(_animation(commands)["/meshcat/robot/visuals/l_0"], "position")
    angle = log.q[np.searchsorted(log.t, frames / 30.0 - 1e-9), 0]
    np.testing.assert_allclose(pos[:, 0], 0.5 * np.cos(angle), atol=1e-12)
    # As triangles (the default) the vertices carry the scale: no scale property, 1 m edges.
    commands = decode_commands(animate(robot, log))
    assert not [c for c in commands if c["type"] == "set_property" and c["property"] == "scale"]
    (obj,) = [c for c in commands if c["type"] == "set_object" and c["path"].endswith("/l_0")]
    (geometry,) = obj["object"]["geometries"]
    vertices = np.frombuffer(geometry["data"]["attributes"]["position"]["array"].data, np.float32)
    assert vertices.max() == pytest.approx(1.0)


def test_relative_mesh_paths_resolve_from_the_urdf_folder(tmp_path):
    robot = _scaled_mesh_robot(tmp_path, relative=True)
    (obj,) = robot.visual_model.geometryObjects
    assert Path(obj.meshPath).resolve() == (tmp_path / "tet.stl").resolve()


def test_unloadable_mesh_is_a_model_error_naming_the_urdf(tmp_path):
    robot = _scaled_mesh_robot(tmp_path, relative=True)
    (tmp_path / "tet.stl").unlink()  # Pinocchio cannot find "tet.stl" any more
    before = meshcat_servers()
    with pytest.raises(ModelError, match=r"mm.urdf: cannot load the visual geometry \(Mesh tet"):
        animate(robot, sinusoid_log(robot, duration=0.2))
    assert meshcat_servers() == before


@pytest.mark.slow
def test_ur5_meshes_come_from_package_uris():
    robot = load_robot("ur5")
    assert "package://example-robot-data/robots/ur_description/meshes" in (
        robot.model_path.read_text()
    )
    geoms = robot.visual_model.geometryObjects
    assert len(geoms) == 7
    for obj in geoms:
        assert obj.meshPath.endswith(".dae") and Path(obj.meshPath).is_file()
    log = sinusoid_log(robot, duration=0.5)
    commands = decode_commands(animate(robot, log))
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    for obj in geoms:
        (geometry,) = objects[f"/meshcat/robot/visuals/{obj.name}"]["object"]["geometries"]
        position = geometry["data"]["attributes"]["position"]
        assert len(position["array"].data) == 12 * obj.geometry.num_vertices  # float32 xyz
    html = animate(robot, log, mesh_files=True)
    files = [c for c in decode_commands(html) if c["type"] == "set_object"]
    assert {c["object"]["object"]["format"] for c in files} == {"dae"}


# --- errors --------------------------------------------------------------------------------------


def test_bad_inputs_fail_before_any_server_starts(arm4, tmp_path):
    log = sinusoid_log(arm4, duration=0.5)
    before = meshcat_servers()
    with pytest.raises(InputError, match="fps"):
        animate(arm4, log, fps=0)
    with pytest.raises(InputError, match="thin"):
        animate(arm4, log, thin=-1.0)
    partial = log.select(("joint1", "joint2"))
    with pytest.raises(JointMismatchError, match="joint3"):
        animate(arm4, partial)
    q = log.q.copy()
    q[7, 2] = np.nan
    bad = Log(log.t, log.joint_names, q, log.tau, source="bad.csv")
    with pytest.raises(SignalError, match=r"bad.csv: q_joint3 is not finite at row 7"):
        animate(arm4, bad)
    with pytest.raises(JointMismatchError):
        animate(arm4, log, compare=partial)
    out = tmp_path / "out.html"
    with pytest.raises(SignalError):
        write_html(arm4, bad, out)
    assert not out.exists() and list(tmp_path.iterdir()) == []
    assert meshcat_servers() == before


def test_write_html_refuses_to_overwrite_an_input(arm4, tmp_path):
    log_path = tmp_path / "log.csv"
    log_path.write_text("keep")
    with pytest.raises(InputError, match="overwrite the input"):
        write_html(arm4, sinusoid_log(arm4, duration=0.2), log_path, inputs=[log_path])
    assert log_path.read_text() == "keep"
