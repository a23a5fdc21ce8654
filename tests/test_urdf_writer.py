"""Identified URDF: exact read-back by Pinocchio, nothing else of the file changed, refusals."""

import hashlib
import re

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot
from dynid.exceptions import DynidError, InputError, ModelError
from dynid.model.urdf_writer import (
    body_parameters,
    check_urdf,
    render_identified_urdf,
    write_identified_urdf,
)

FINGERS = {"panda_finger_joint1": 0.01, "panda_finger_joint2": 0.03}

# A small URDF with what real files have: comments (also inside <inertial>), single quotes,
# tabs, namespaced tags, a self-closing moving link without inertial, an inertial without origin,
# a rotated inertial frame, a prismatic joint with <dynamics>, a link fixed between two moving
# joints, transmission / gazebo / ros2_control blocks and a package:// mesh.
EDGE_URDF = """<?xml version='1.0' encoding='UTF-8'?>
<!-- edge: a test robot -->
<robot name='edge' xmlns:xacro="http://www.ros.org/wiki/xacro">
\t<xacro:property name="unused" value="1"/>
\t<link name="base"/>
\t<joint name="j1" type="revolute">
\t\t<parent link="base"/><child link="l1"/>
\t\t<origin xyz="0 0 0.1" rpy="0 0 0"/>
\t\t<axis xyz="0 0 1"/>
\t\t<limit lower="-3" upper="3" effort="10" velocity="2"/>
\t</joint>
\t<link name="l1"/>
\t<joint name="j2" type="prismatic">
\t\t<parent link="l1"/>
\t\t<child link="l2"/>
\t\t<origin xyz="0.2 0 0" rpy="0 0.3 0"/>
\t\t<axis xyz="1 0 0"/>
\t\t<limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>
\t\t<dynamics damping='0.1' />
\t</joint>
\t<link name="l2">
\t\t<inertial>
\t\t\t<!-- from CAD -->
\t\t\t<origin rpy='0.3 -0.2 0.1' xyz='0.01 0 0.2' />
\t\t\t<mass value='1.5'/>
\t\t\t<inertia ixx='0.01' iyy='0.02' izz='0.015' ixy='0' ixz='0' iyz='0'/>
\t\t</inertial>
\t\t<visual><geometry><mesh filename="package://edge/meshes/l2.dae" /></geometry></visual>
\t</link>
\t<joint name="tool_mount" type="fixed">
\t\t<parent link="l2"/>
\t\t<child link="tool"/>
\t\t<origin xyz="0 0.05 0.3" rpy="0.1 0 0"/>
\t</joint>
\t<link name="tool">
\t\t<inertial>
\t\t\t<mass value="0.2"/>
\t\t\t<inertia ixx="1e-4" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="1.5e-4"/>
\t\t</inertial>
\t</link>
\t<joint name="j3" type="revolute">
\t\t<parent link="tool"/>
\t\t<child link="l3"/>
\t\t<origin xyz="0 0 0.1" rpy="0 0 0"/>
\t\t<axis xyz="0 1 0"/>
\t\t<limit lower="-2" upper="2" effort="5" velocity="3"/>
\t</joint>
\t<link name="l3">
\t\t<inertial>
\t\t\t<origin xyz="0 0 0.05"/>
\t\t\t<mass value="0.5"/>
\t\t\t<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="5e-4"/>
\t\t</inertial>
\t</link>
\t<transmission name="t1">
\t\t<type>transmission_interface/SimpleTransmission</type>
\t\t<joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
\t</transmission>
\t<gazebo reference="l2"><material>Gazebo/Orange</material></gazebo>
\t<ros2_control name="sys" type="system">
\t\t<hardware><plugin>mock_components/GenericSystem</plugin></hardware>
\t</ros2_control>
</robot>
"""


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def edge(tmp_path):
    path = tmp_path / "edge.urdf"
    path.write_bytes(EDGE_URDF.encode())
    return path


def random_bodies(robot, seed):
    """Physically consistent bodies: masses, centres of mass and rotated principal inertias."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(1, robot.model.njoints):
        mass = rng.uniform(0.2, 5.0)
        com = rng.normal(0, 0.1, 3)
        a, b = rng.uniform(0.01, 0.05, 2)
        principal = np.array([a, b, rng.uniform(abs(a - b) + 1e-3, a + b)])  # triangle holds
        rot = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        rows.append(pin.Inertia(mass, com, rot @ np.diag(principal) @ rot.T).toDynamicParameters())
    return np.array(rows)


def strip_edits(text):
    """The file without what the writer may change or add: <inertial> blocks, <dynamics> tags,
    its own comments (each with the line break and indentation before it)."""
    text = re.sub(r"(\r?\n[ \t]*)?<inertial\b.*?</inertial>", "", text, flags=re.S)
    text = re.sub(r"(\r?\n[ \t]*)?<inertial\b[^>]*/>", "", text)
    text = re.sub(r"(\r?\n[ \t]*)?<!-- dynid: [^>]*-->", "", text)
    text = re.sub(r"(\r?\n[ \t]*)?<dynamics\b[^>]*/>", "", text)
    # A self-closing link that received an inertial was opened up.
    return re.sub(r'<link name="([^"]+)">\s*</link>', r'<link name="\1"/>', text)


CASES = [
    ("arm4", {}, "merge"),
    ("ur5", {}, "merge"),
    ("ur5", {}, "keep"),
    ("panda", {}, "merge"),
    ("panda", FINGERS, "merge"),
    ("panda", FINGERS, "keep"),
]


@pytest.mark.parametrize(("name", "lock", "mode"), CASES)
def test_written_urdf_reads_back_with_exactly_the_identified_bodies(tmp_path, name, lock, mode):
    robot = load_robot(name, lock=lock)
    # Random bodies that contain the URDF's own (a sum of physical inertias is physical), so
    # that after subtracting fixed or locked links ("keep") what remains is physical too.
    bodies = random_bodies(robot, seed=len(name) + len(lock)) + body_parameters(robot.model)
    friction = np.c_[np.linspace(0.1, 0.9, robot.nq), np.linspace(0.05, 2.0, robot.nq)]
    before = sha(robot.model_path)
    out = write_identified_urdf(
        robot.model_path,
        tmp_path / "identified.urdf",
        robot,
        bodies,
        friction=friction,
        fixed_links=mode,
    )
    back = load_robot(out, lock=lock)
    assert back.joint_names == robot.joint_names
    np.testing.assert_allclose(body_parameters(back.model), bodies, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(back.model.damping, friction[:, 0], rtol=1e-12)
    np.testing.assert_allclose(back.model.friction, friction[:, 1], rtol=1e-12)
    assert sha(robot.model_path) == before
    original = robot.model_path.read_text()
    written = out.read_text()
    assert strip_edits(written) == strip_edits(original)
    assert written.count("package://") == original.count("package://")
    assert written.count("<!--") >= original.count("<!--")


def test_edge_cases_file_round_trip_and_everything_else_byte_identical(tmp_path, edge):
    robot = load_robot(edge)
    assert robot.joint_names == ("j1", "j2", "j3")
    bodies = random_bodies(robot, seed=11)
    out = write_identified_urdf(
        edge, tmp_path / "out.urdf", robot, bodies, friction={"j2": (0.4, 0.7)}
    )
    back = load_robot(out)
    np.testing.assert_allclose(body_parameters(back.model), bodies, rtol=1e-9, atol=1e-9)
    assert back.model.damping[1] == 0.4 and back.model.friction[1] == 0.7
    text = out.read_text()
    assert strip_edits(text) == strip_edits(EDGE_URDF)
    # The self-closing moving link got a full inertial, indented with the file's tabs.
    assert '\t<link name="l1">\n\t\t<inertial>\n\t\t\t<origin xyz="' in text
    # Existing dynamics kept its quotes and spacing; the new attribute was appended.
    assert "<dynamics damping='0.4' friction=\"0.7\" />" in text
    # The rotated inertial frame (rpy) is kept; the comment inside <inertial> too.
    assert "<origin rpy='0.3 -0.2 0.1' xyz='" in text and "<!-- from CAD -->" in text
    # The tool fixed to l2 carried mass: merged into l2 (default), its inertial now a comment.
    assert "<!-- dynid: inertial merged into l2 -->" in text and 'mass value="0.2"' not in text


def test_crlf_files_keep_their_line_endings(tmp_path):
    src = tmp_path / "crlf.urdf"
    src.write_bytes(EDGE_URDF.replace("\n", "\r\n").encode())
    robot = load_robot(src)
    out = write_identified_urdf(src, tmp_path / "out.urdf", robot, random_bodies(robot, 3))
    data = out.read_bytes()
    assert b"\r\n" in data and data.count(b"\n") == data.count(b"\r\n")
    np.testing.assert_allclose(
        body_parameters(load_robot(out).model), random_bodies(robot, 3), atol=1e-9
    )


@pytest.mark.parametrize("name", ["arm4", "ur5", "ur10", "z1", "xarm7", "double_pendulum", "panda"])
def test_writing_a_urdfs_own_parameters_gives_back_the_same_bytes(tmp_path, name):
    robot = load_robot(name)
    out = write_identified_urdf(
        None, tmp_path / "same.urdf", robot, body_parameters(robot.model), fixed_links="keep"
    )
    assert out.read_bytes() == robot.model_path.read_bytes()


def test_merge_and_keep_on_the_panda_hand(tmp_path):
    robot = load_robot("panda", lock=FINGERS)
    bodies = body_parameters(robot.model)
    merged = render_identified_urdf(robot.model_path, robot, bodies)
    kept = render_identified_urdf(robot.model_path, robot, bodies, fixed_links="keep")
    hand = re.search(r'<link name="panda_hand">.*?</link>', merged, re.S).group(0)
    assert "<!-- dynid: inertial merged into panda_link7 -->" in hand
    # Zero-mass fixed links (link8, hand_tcp) and the locked fingers keep their inertials.
    assert merged.count("<inertial>") == robot.model_path.read_text().count("<inertial>") - 1
    assert kept == robot.model_path.read_text()
    # A body lighter than the hand fixed to it cannot be written in "keep" mode, only merged.
    light = bodies.copy()
    light[6] = pin.Inertia(0.5, np.array([0, 0, 0.05]), np.eye(3) * 1e-3).toDynamicParameters()
    with pytest.raises(
        ModelError,
        match=r"panda_link7 .* after subtracting the links fixed to it \(fixed_links='merge'",
    ):
        render_identified_urdf(robot.model_path, robot, light, fixed_links="keep")
    out = tmp_path / "light.urdf"
    write_identified_urdf(None, out, robot, light)
    np.testing.assert_allclose(
        body_parameters(load_robot(out, lock=FINGERS).model), light, atol=1e-9
    )


def test_nan_rows_leave_bodies_as_they_are(tmp_path):
    robot = load_robot("ur5")
    bodies = random_bodies(robot, 5)
    bodies[2] = np.nan
    out = write_identified_urdf(None, tmp_path / "part.urdf", robot, bodies)
    got = body_parameters(load_robot(out).model)
    np.testing.assert_allclose(got[2], body_parameters(robot.model)[2], rtol=1e-12)
    np.testing.assert_allclose(np.delete(got, 2, 0), np.delete(bodies, 2, 0), atol=1e-9)


def params(mass, com, inertia_c):
    """π of Inertia.toDynamicParameters() from m, c and I_C, without Pinocchio's own checks."""
    com = np.asarray(com, dtype=float)
    i_o = inertia_c + mass * (com @ com * np.eye(3) - np.outer(com, com))
    return np.r_[mass, mass * com, i_o[0, 0], i_o[0, 1], i_o[1, 1], i_o[0, 2], i_o[1, 2], i_o[2, 2]]


def nonphysical(kind):
    if kind == "negative mass":
        return params(-1.0, [0, 0, 0.1], np.eye(3) * 0.01)
    if kind == "not positive definite":
        return params(1.0, [0.1, 0, 0], np.diag([0.01, 0.01, -0.001]))
    return params(1.0, [0, 0, 0], np.diag([0.01, 0.01, 0.05]))


def test_a_non_positive_mass_is_always_refused(tmp_path):
    robot = load_robot("arm4")
    bodies = body_parameters(robot.model)
    bodies[1] = nonphysical("negative mass")
    for allow in (False, True):
        with pytest.raises(ModelError, match=r"link2 .*mass -1 kg is not positive; a URDF cannot"):
            write_identified_urdf(
                None, tmp_path / "out.urdf", robot, bodies, allow_nonphysical=allow
            )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("kind", "pattern"),
    [
        ("not positive definite", "not positive semi-definite"),
        ("triangle", "triangle inequality"),
    ],
)
def test_nonphysical_bodies_are_refused_unless_allowed(tmp_path, kind, pattern):
    robot = load_robot("arm4")
    bodies = body_parameters(robot.model)
    bodies[1] = nonphysical(kind)
    out = tmp_path / "out.urdf"
    with pytest.raises(ModelError, match=pattern) as info:
        write_identified_urdf(None, out, robot, bodies)
    assert "link link2 (body of joint joint2)" in str(info.value)
    assert "allow_nonphysical=True" in str(info.value)
    assert list(tmp_path.iterdir()) == []
    write_identified_urdf(None, out, robot, bodies, allow_nonphysical=True)
    np.testing.assert_allclose(body_parameters(load_robot(out).model), bodies, atol=1e-9)


def test_friction_inputs(tmp_path):
    robot = load_robot("arm4")
    bodies = body_parameters(robot.model)
    text = render_identified_urdf(
        robot.model_path, robot, bodies, friction=[[0.5, np.nan], [np.nan, np.nan], [1, 2], [0, 0]]
    )
    assert text.count("<dynamics") == 3 and 'damping="0.5"/>' in text
    with pytest.raises(InputError, match="must be a non-negative"):
        render_identified_urdf(robot.model_path, robot, bodies, friction={"joint1": (-1.0, None)})
    with pytest.raises(InputError, match="unknown joints elbow"):
        render_identified_urdf(robot.model_path, robot, bodies, friction={"elbow": (1.0, 1.0)})
    with pytest.raises(InputError, match=r"shape \(4, 2\)"):
        render_identified_urdf(robot.model_path, robot, bodies, friction=np.ones(4))


def test_shapes_and_values_of_body_params():
    robot = load_robot("arm4")
    flat = body_parameters(robot.model).reshape(-1)
    assert render_identified_urdf(robot.model_path, robot, flat) == robot.model_path.read_text()
    with pytest.raises(InputError, match=r"shape \(4, 10\)"):
        render_identified_urdf(robot.model_path, robot, np.zeros((3, 10)))
    bad = body_parameters(robot.model)
    bad[0, 3] = np.inf
    with pytest.raises(InputError, match=r"row 0 .* NaN or Inf"):
        render_identified_urdf(robot.model_path, robot, bad)


def test_malformed_urdfs_are_model_errors_naming_the_file(tmp_path):
    robot = load_robot("ur5")
    original = robot.model_path.read_bytes()
    bodies = body_parameters(robot.model)
    cases = {
        "truncated.urdf": (original[: len(original) // 2], "not a valid URDF"),
        "garbage.urdf": (bytes(range(256)) * 8, "not a valid URDF"),
        "empty.urdf": (b"", "empty file"),
        "html.urdf": (b"<html><body/></html>", r"root element is <html>, not <robot>"),
    }
    for name, (content, pattern) in cases.items():
        path = tmp_path / name
        path.write_bytes(content)
        before = sha(path)
        with pytest.raises(ModelError, match=pattern) as info:
            write_identified_urdf(path, tmp_path / "out.urdf", robot, bodies)
        assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)
        assert sha(path) == before and not (tmp_path / "out.urdf").exists()
    with pytest.raises(ModelError, match="no such URDF file"):
        write_identified_urdf(tmp_path / "absent.urdf", tmp_path / "out.urdf", robot, bodies)


def test_a_robot_from_another_urdf_is_refused(tmp_path):
    with pytest.raises(ModelError, match="are not those of this URDF"):
        render_identified_urdf(load_robot("arm4").model_path, load_robot("ur5"), np.zeros((6, 10)))


def test_output_never_overwrites_an_input(tmp_path, edge):
    robot = load_robot(edge)
    bodies = random_bodies(robot, 1)
    before = sha(edge)
    with pytest.raises(InputError, match="would overwrite the input"):
        write_identified_urdf(edge, edge, robot, bodies)
    log = tmp_path / "log.csv"
    log.write_text("t,q_j1,tau_j1\n")
    with pytest.raises(InputError, match="would overwrite the input"):
        write_identified_urdf(edge, log, robot, bodies, protect=[log])
    with pytest.raises(DynidError, match="does not exist"):
        write_identified_urdf(edge, tmp_path / "missing_dir" / "out.urdf", robot, bodies)
    assert sha(edge) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["edge.urdf", "log.csv"]


def test_check_urdf_is_a_quiet_one_line_precheck(tmp_path, capfd):
    robot = load_robot("ur5")
    check_urdf(robot.model_path)
    data = robot.model_path.read_bytes()
    truncated = tmp_path / "truncated.urdf"
    truncated.write_bytes(data[: len(data) - 20])
    with pytest.raises(ModelError, match=r"truncated\.urdf: not a valid URDF \(line \d+: ") as info:
        check_urdf(truncated)
    assert "\n" not in str(info.value)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def _extension(robot, bodies, seed):
    """A full model: every joint term on each joint, the bodies ``bodies`` (whole, as lumped)."""
    from dynid.dynamics.terms import TERM_TABLE, JointTerms
    from dynid.model.extension import ModelExtension, body_links

    rng = np.random.default_rng(seed)
    values = {j: {t: float(rng.uniform(0.01, 1.0)) for t in TERM_TABLE} for j in robot.joint_names}
    terms = JointTerms.from_values(robot.joint_names, values, eps=0.03, stribeck_velocity=0.2)
    links = body_links(robot.model)
    return ModelExtension(terms, {link: bodies[i] for i, link in enumerate(links)})


@pytest.mark.parametrize("crlf", [False, True])
def test_edge_cases_file_with_the_dynid_extension(tmp_path, crlf):
    src = tmp_path / "edge.urdf"
    src.write_bytes((EDGE_URDF.replace("\n", "\r\n") if crlf else EDGE_URDF).encode())
    robot = load_robot(src)
    bodies = random_bodies(robot, seed=11)
    ext = _extension(robot, random_bodies(robot, seed=12) + bodies, seed=1)
    kwargs = {"friction": {"j2": (0.4, 0.7)}, "extension": ext}
    out = write_identified_urdf(src, tmp_path / "out.urdf", robot, bodies, **kwargs)
    assert out.read_bytes().decode() == render_identified_urdf(src, robot, bodies, **kwargs)
    plain = write_identified_urdf(
        src, tmp_path / "plain.urdf", robot, bodies, friction=kwargs["friction"]
    )
    text, nl = out.read_bytes().decode(), "\r\n" if crlf else "\n"
    assert (text.count("\r\n") == text.count("\n")) if crlf else "\r" not in text
    # The self-closing link l1 was opened for its inertial; <dynid:inertial> follows it.
    assert f'\t<link name="l1">{nl}\t\t<inertial>' in text
    assert f"\t\t</inertial>{nl}\t\t<dynid:inertial>{nl}\t\t\t<origin xyz=" in text
    without = re.sub(r"\r?\n\s*<dynid:inertial>.*?</dynid:inertial>", "", text, flags=re.S)
    without = re.sub(r"\r?\n\s*<dynid:[^>]*/>", "", without)
    assert without.replace(' xmlns:dynid="urn:dynid:model:1"', "") == plain.read_bytes().decode()
    back = load_robot(out)
    full = np.array([ext.inertials[link] for link in ("l1", "l2", "l3")])
    np.testing.assert_allclose(body_parameters(back.model), full, rtol=0, atol=1e-12)
    assert back.terms.value_of() == ext.terms.value_of()


@pytest.mark.parametrize("mode", ["merge", "keep"])
def test_panda_hand_with_the_dynid_extension(tmp_path, mode):
    robot = load_robot("panda", lock=FINGERS)
    own = body_parameters(robot.model)
    full = random_bodies(robot, seed=4) + own  # contains the fixed hand and locked fingers
    ext = _extension(robot, full, seed=2)
    out = write_identified_urdf(None, tmp_path / "p.urdf", robot, own * 1.02, fixed_links=mode,
                                extension=ext)  # fmt: skip
    back = load_robot(out, lock=FINGERS)
    np.testing.assert_allclose(
        body_parameters(back.model), full, rtol=0, atol=1e-12 * np.abs(full).max()
    )
    standard = load_robot(out, lock=FINGERS, extensions=False)
    np.testing.assert_allclose(body_parameters(standard.model), own * 1.02, rtol=1e-9, atol=1e-12)
    # The hand keeps its <inertial> ("keep") or is merged ("merge"); either way no dynid inertial.
    assert 'panda_hand">' in out.read_text()
    assert out.read_text().count("<dynid:inertial>") == 7
