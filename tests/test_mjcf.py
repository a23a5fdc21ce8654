"""MJCF both ways: dynid reads MJCF models as MuJoCo does and writes identified ones MuJoCo reads.

The reference is MuJoCo itself (``mujoco`` is in the test extra): its compiled model (joint
ranges, dof armature/damping/frictionloss, actuator force ranges, gravity) and
``mujoco.mj_inverse`` with constraints disabled (so ``frictionloss``, limits and equality
constraints do not act), which must equal Pinocchio's RNEA (armature included) plus damping·q̇
on dynid's model. Models: ``tests/data/mjcf/arm5.xml`` (written for these tests: default
classes, degrees, a tilted gravity, a joint off its body origin, an unaligned axis, inertia from
geoms, a welded tool, a slide joint, actuators), ``arm5_scene.xml`` (includes it, as a menagerie
``scene.xml`` does), and MJCF files that MuJoCo generates from the bundled arm4 URDF and from
example-robot-data's UR5.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")
etree = pytest.importorskip("lxml.etree")

import dynid  # noqa: E402
from dynid.dynamics.rigid import inverse_dynamics  # noqa: E402
from dynid.exceptions import InputError, ModelError  # noqa: E402
from dynid.model.mjcf_reader import is_mjcf  # noqa: E402
from dynid.model.mjcf_writer import render_identified_mjcf, write_identified_mjcf  # noqa: E402
from dynid.model.parametrization import perturb_bodies  # noqa: E402
from dynid.model.robot import bundled_model_path  # noqa: E402
from dynid.model.urdf_writer import body_parameters  # noqa: E402
from dynid.model.write import write_identified_model  # noqa: E402

DATA = Path(__file__).parent / "data" / "mjcf"
ARM5 = DATA / "arm5.xml"
SCENE = DATA / "arm5_scene.xml"


# --------------------------------------------------------------------------------------------
# Helpers.


def _mjcf_from_urdf(urdf: Path, out: Path) -> Path:
    """MuJoCo's MJCF of a URDF (meshes dropped; point masses given a small inertia)."""
    root = etree.parse(str(urdf)).getroot()
    for el in root.xpath("//visual|//collision"):
        el.getparent().remove(el)
    ext = etree.SubElement(root, "mujoco")
    etree.SubElement(ext, "compiler", boundinertia="1e-4", fusestatic="false")
    model = mujoco.MjModel.from_xml_string(etree.tostring(root, encoding="unicode"))
    mujoco.mj_saveLastXML(str(out), model)
    # The saved inertials hold the bounded values: the bound itself is no longer needed.
    out.write_text(out.read_text().replace(' boundinertia="0.0001"', ""))
    return out


@pytest.fixture(scope="module")
def arm4_mjcf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _mjcf_from_urdf(bundled_model_path(), tmp_path_factory.mktemp("arm4") / "arm4.xml")


@pytest.fixture(scope="module")
def ur5_mjcf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("example_robot_data")
    urdf = dynid.load_robot("ur5").model_path
    return _mjcf_from_urdf(urdf, tmp_path_factory.mktemp("ur5") / "ur5.xml")


def _mj(path: Path) -> mujoco.MjModel:
    model = mujoco.MjModel.from_xml_path(str(path))
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return model


def _mj_inverse(
    mj: mujoco.MjModel,
    names: tuple[str, ...],
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    locked: dict[str, float] | None = None,
) -> np.ndarray:
    """MuJoCo's joint torques for (q, q̇, q̈) of the joints ``names``, shape (n,) or (K, n).

    The other joints stay still (at ``locked`` or their reference position).
    """
    data = mujoco.MjData(mj)
    data.qpos[:] = mj.qpos0
    for joint, value in (locked or {}).items():
        data.qpos[mj.joint(joint).qposadr[0]] = value
    qadr = [int(mj.joint(n).qposadr[0]) for n in names]
    vadr = [int(mj.joint(n).dofadr[0]) for n in names]
    q2, v2, a2 = (np.atleast_2d(x) for x in (q, v, a))
    out = np.empty_like(q2)
    for k in range(q2.shape[0]):
        data.qpos[qadr], data.qvel[vadr], data.qacc[vadr] = q2[k], v2[k], a2[k]
        mujoco.mj_inverse(mj, data)
        out[k] = data.qfrc_inverse[vadr]
    return out[0] if np.ndim(q) == 1 else out


def _states(n: int, count: int = 5, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (count, 3, n))


def _prediction(
    robot: dynid.Robot, params: np.ndarray, armature: np.ndarray, damping: np.ndarray
) -> pin.Model:
    """dynid's model with the given bodies, armature and viscous friction (no Coulomb)."""
    model = pin.Model(robot.model)
    for i, row in enumerate(params, start=1):
        model.inertias[i] = pin.Inertia.FromDynamicParameters(np.asarray(row))
    model.armature = np.asarray(armature, float)
    model.damping = np.asarray(damping, float)
    model.friction = np.zeros(robot.nq)
    return model


def _rotated_perturbation(robot: dynid.Robot, seed: int) -> np.ndarray:
    """perturb_bodies, then each inertia about its centre of mass turned by a random rotation.

    Gives products of inertia to every body, also to those whose input inertia is diagonal.
    """
    rng = np.random.default_rng(seed)
    out = []
    for row in perturb_bodies(robot.model, seed=seed, inertia=0.2):
        inertia = pin.Inertia.FromDynamicParameters(row)
        rot = pin.exp3(rng.normal(size=3))
        turned = pin.Inertia(inertia.mass, inertia.lever, rot @ inertia.inertia @ rot.T)
        out.append(np.asarray(turned.toDynamicParameters()))
    return np.array(out)


_EDITED = {
    "inertial": {"mass", "pos", "fullinertia", "diaginertia", "quat", "euler", "axisangle"},
    "joint": {"armature", "damping", "frictionloss"},
}


def _tree_minus_edits(path: Path, drop_added_inertials: set[str] = frozenset()) -> list[tuple]:
    """Every node of an XML file (tag, attributes, text, tail), edited attributes left out.

    The <inertial> elements added to the bodies ``drop_added_inertials`` and dynid's comments after
    merged inertials are dropped too (with the whitespace they came with).
    """
    root = etree.parse(str(path), etree.XMLParser(remove_comments=False)).getroot()
    for body in root.iter("body"):
        if body.get("name") in drop_added_inertials:
            body.text = body.find("inertial").tail
            body.remove(body.find("inertial"))
    for comment in list(root.iter(etree.Comment)):
        if comment.text.startswith(" dynid:"):
            previous = comment.getprevious()
            previous.tail = comment.tail
            comment.getparent().remove(comment)
    nodes = []
    for el in root.iter():
        tag = el.tag if isinstance(el.tag, str) else "comment"
        attrs = {k: v for k, v in el.attrib.items() if k not in _EDITED.get(tag, ())}
        nodes.append((tag, attrs, el.text, el.tail))
    return nodes


# --------------------------------------------------------------------------------------------
# Reading.


@pytest.mark.parametrize("path", [ARM5, SCENE])
def test_load_mjcf_reads_what_mujoco_compiles(path: Path) -> None:
    robot = dynid.load_robot(path)
    mj = mujoco.MjModel.from_xml_path(str(path))
    names = robot.joint_names
    assert names == ("shoulder_yaw", "shoulder_pitch", "elbow", "wrist", "gripper")
    assert robot.source_format == "mjcf" and robot.model_path == path
    jid = [mj.joint(n).id for n in names]
    dof = [int(mj.joint(n).dofadr[0]) for n in names]
    # Ranges: degrees converted for hinges, metres kept for the slide joint (Pinocchio alone
    # converts the slide range as an angle).
    np.testing.assert_allclose(robot.lower, mj.jnt_range[jid, 0], rtol=1e-12)
    np.testing.assert_allclose(robot.upper, mj.jnt_range[jid, 1], rtol=1e-12)
    np.testing.assert_allclose(robot.model.armature, mj.dof_armature[dof], rtol=1e-12)
    np.testing.assert_allclose(robot.model.damping, mj.dof_damping[dof], rtol=1e-12)
    np.testing.assert_allclose(robot.model.friction, mj.dof_frictionloss[dof], rtol=1e-12)
    np.testing.assert_allclose(robot.model.gravity.linear, mj.opt.gravity, rtol=1e-12)
    # Efforts from MuJoCo's actuators: |gear| · force range (a motor's force is its control),
    # summed per joint, capped by the joint's actuatorfrcrange.
    expected = np.full(len(names), np.inf)
    for k in range(mj.nu):
        j = jid.index(int(mj.actuator_trnid[k, 0]))
        limit = np.inf
        if mj.actuator_forcelimited[k]:
            limit = np.max(np.abs(mj.actuator_forcerange[k]))
        motor = mj.actuator_biastype[k] == 0 and mj.actuator_gainprm[k, 0] == 1
        if motor and mj.actuator_ctrllimited[k]:
            limit = min(limit, np.max(np.abs(mj.actuator_ctrlrange[k])))
        gear = abs(mj.actuator_gear[k, 0]) * limit
        expected[j] = gear if np.isinf(expected[j]) else expected[j] + gear
    for j, joint in enumerate(jid):
        if mj.jnt_actfrclimited[joint]:
            expected[j] = min(expected[j], np.max(np.abs(mj.jnt_actfrcrange[joint])))
    np.testing.assert_allclose(robot.effort_limit, expected, rtol=1e-12)
    assert np.isfinite(expected).all()  # every source of an effort limit is exercised


@pytest.mark.parametrize("which", ["arm5", "scene", "arm4", "ur5"])
def test_dynamics_of_the_loaded_model_are_mujocos(
    which: str, request: pytest.FixtureRequest
) -> None:
    path = {"arm5": ARM5, "scene": SCENE}.get(which) or request.getfixturevalue(f"{which}_mjcf")
    robot = dynid.load_robot(path)
    mj = _mj(path)
    data = robot.model.createData()
    for q, v, a in _states(robot.nq):
        theirs = _mj_inverse(mj, robot.joint_names, q, v, a)
        ours = pin.rnea(robot.model, data, q, v, a) + robot.model.damping * v
        np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-10 * np.max(np.abs(theirs)))


def test_body_names_are_the_mjcf_bodies_that_hold_the_joints() -> None:
    robot = dynid.load_robot(ARM5, lock={"gripper": 0.01})
    param = dynid.StandardInertial(robot)
    assert param.body_names == ("link1", "link2", "link3", "link4")
    # Pinocchio lumps the welded tool and the locked finger into the wrist's body.
    mj = mujoco.MjModel.from_xml_path(str(ARM5))
    lumped = sum(mj.body_mass[mj.body(b).id] for b in ("link4", "tool", "finger"))
    assert robot.model.inertias[4].mass == pytest.approx(lumped, rel=1e-12)


def test_format_is_told_by_content_not_suffix(tmp_path: Path) -> None:
    mjcf = tmp_path / "model.urdf"
    shutil.copy(ARM5, mjcf)
    urdf = tmp_path / "model.xml"
    shutil.copy(bundled_model_path(), urdf)
    assert is_mjcf(mjcf) and not is_mjcf(urdf)
    assert dynid.load_robot(mjcf).source_format == "mjcf"
    assert dynid.load_robot(urdf).source_format == "urdf"


def test_lock_and_visual_geometry() -> None:
    robot = dynid.load_robot(ARM5, lock={"gripper": 0.02})
    assert robot.joint_names[-1] == "wrist" and robot.locked == {"gripper": 0.02}
    geom = robot.visual_model
    assert geom.ngeoms >= 4  # the links' primitive geoms, the floor left out (world body)


# --------------------------------------------------------------------------------------------
# Writing.


def _identify_free_round_trip(
    path: Path,
    tmp_path: Path,
    lock: dict[str, float] | None = None,
    seed: int = 3,
    welded: str = "merge",
) -> tuple[dynid.Robot, np.ndarray, Path]:
    robot = dynid.load_robot(path, lock=lock)
    n = robot.nq
    params = _rotated_perturbation(robot, seed)
    armature = np.full(n, 0.1)
    damping = np.linspace(0.5, 3.0, n)
    frictionloss = np.linspace(0.1, 0.6, n)
    out = tmp_path / "identified.xml"
    written = write_identified_mjcf(
        path,
        out,
        robot,
        params,
        armature=armature,
        damping=damping,
        frictionloss=frictionloss,
        welded=welded,
    )
    assert written == out
    mj = _mj(out)
    dof = [int(mj.joint(name).dofadr[0]) for name in robot.joint_names]
    np.testing.assert_allclose(mj.dof_frictionloss[dof], frictionloss, rtol=1e-15)
    np.testing.assert_allclose(mj.dof_armature[dof], armature, rtol=1e-15)
    np.testing.assert_allclose(mj.dof_damping[dof], damping, rtol=1e-15)
    model = _prediction(robot, params, armature, damping)
    data = model.createData()
    for q, v, a in _states(n, seed=seed):
        theirs = _mj_inverse(mj, robot.joint_names, q, v, a, locked=robot.locked)
        ours = inverse_dynamics(model, data, q, v, a)
        np.testing.assert_allclose(theirs, ours, rtol=1e-9, atol=1e-9 * np.max(np.abs(ours)))
    return robot, params, out


@pytest.mark.parametrize("which", ["arm5", "arm4", "ur5"])
def test_mj_inverse_of_the_written_file_is_dynids_prediction(
    which: str, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    path = ARM5 if which == "arm5" else request.getfixturevalue(f"{which}_mjcf")
    _, params, out = _identify_free_round_trip(path, tmp_path)
    # Read back by dynid: exactly the bodies asked for.
    again = dynid.load_robot(out)
    np.testing.assert_allclose(body_parameters(again.model), params, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("welded", ["merge", "keep"])
def test_locked_and_welded_bodies(tmp_path: Path, welded: str) -> None:
    lock = {"gripper": 0.03}
    _, params, out = _identify_free_round_trip(ARM5, tmp_path, lock=lock, welded=welded)
    again = dynid.load_robot(out, lock=lock)
    np.testing.assert_allclose(body_parameters(again.model), params, rtol=1e-12, atol=1e-15)
    before = mujoco.MjModel.from_xml_path(str(ARM5))
    after = mujoco.MjModel.from_xml_path(str(out))
    # The locked finger always keeps its inertial; the welded tool only with welded="keep".
    kept = ("finger", "base", "tool") if welded == "keep" else ("finger", "base")
    for body in kept:
        i, j = before.body(body).id, after.body(body).id
        assert after.body_mass[j] == before.body_mass[i]
        np.testing.assert_array_equal(after.body_inertia[j], before.body_inertia[i])
    tool = after.body("tool").id
    if welded == "merge":
        assert after.body_mass[tool] == 0.0 and not after.body_inertia[tool].any()
        assert "<!-- dynid: inertial merged into body link4 -->" in out.read_text()
        # The wrist's own body is the identified one minus the locked finger only.
        finger = before.body_mass[before.body("finger").id]
        assert after.body_mass[after.body("link4").id] == pytest.approx(params[3, 0] - finger)


def test_everything_else_stays_as_it_was(tmp_path: Path) -> None:
    _, _, out = _identify_free_round_trip(ARM5, tmp_path)
    # link3 took its inertia from its geoms: it now has an explicit <inertial>.
    assert _tree_minus_edits(out, {"link3"}) == _tree_minus_edits(ARM5)
    text = out.read_text()
    assert text.startswith('<?xml version="1.0" encoding="utf-8"?>\n<!-- A small arm')
    assert "<!-- the joint sits 3 cm above the body origin -->" in text
    # Values given on the joints themselves, over their classes.
    joint = etree.fromstring(out.read_bytes()).find(".//joint[@name='shoulder_yaw']")
    assert joint.get("class") == "big" and joint.get("damping") == "0.5"


def test_own_values_give_the_same_bytes(tmp_path: Path) -> None:
    robot = dynid.load_robot(ARM5)
    out = tmp_path / "same.xml"
    m = robot.model
    write_identified_mjcf(
        ARM5,
        out,
        robot,
        body_parameters(m),
        armature=m.armature,
        damping=m.damping,
        frictionloss=m.friction,
    )
    assert out.read_bytes() == ARM5.read_bytes()


def test_per_joint_values_as_mappings_nan_and_none_leave_joints(tmp_path: Path) -> None:
    robot = dynid.load_robot(ARM5)
    nan_rows = np.full((robot.nq, 10), np.nan)
    out = tmp_path / "friction.xml"
    write_identified_mjcf(
        ARM5,
        out,
        robot,
        nan_rows,
        damping={"elbow": 1.25, "wrist": None},
        frictionloss=[np.nan, 0.05, np.nan, np.nan, np.nan],
    )
    mj = mujoco.MjModel.from_xml_path(str(out))
    ref = mujoco.MjModel.from_xml_path(str(ARM5))
    assert mj.dof_damping[mj.joint("elbow").dofadr[0]] == 1.25
    assert mj.dof_frictionloss[mj.joint("shoulder_pitch").dofadr[0]] == 0.05
    for name in ("shoulder_yaw", "wrist", "gripper"):
        d = mj.joint(name).dofadr[0]
        assert mj.dof_damping[d] == ref.dof_damping[d]
        assert mj.dof_frictionloss[d] == ref.dof_frictionloss[d]
    np.testing.assert_array_equal(mj.body_mass, ref.body_mass)


def test_output_elsewhere_keeps_relative_files_valid(tmp_path: Path) -> None:
    model_dir = tmp_path / "model"
    (model_dir / "meshes").mkdir(parents=True)
    # A tetrahedron (OBJ) for a visual mesh geom (the bodies' inertials are explicit).
    (model_dir / "meshes" / "tip.obj").write_text(
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    )
    arm = ARM5.read_text().replace(
        '<compiler angle="degree" autolimits="true"/>',
        '<compiler angle="degree" autolimits="true" meshdir="meshes"/>\n'
        '  <include file="sensors.xml"/>',
    )
    arm = arm.replace("<asset>", '<asset>\n    <mesh name="tip" file="tip.obj"/>')
    arm = arm.replace(
        '<site name="tcp" pos="0.05 0 0"/>',
        '<site name="tcp" pos="0.05 0 0"/>\n'
        '                <geom type="mesh" mesh="tip" contype="0" conaffinity="0"/>',
    )
    sensors = arm.index("  <sensor>"), arm.index("</sensor>") + len("</sensor>\n")
    (model_dir / "sensors.xml").write_text(f"<mujoco>\n{arm[sensors[0] : sensors[1]]}</mujoco>\n")
    (model_dir / "arm5.xml").write_text(arm[: sensors[0]] + arm[sensors[1] :])
    robot = dynid.load_robot(model_dir / "arm5.xml")
    (tmp_path / "results").mkdir()
    out = tmp_path / "results" / "identified.xml"
    write_identified_mjcf(None, out, robot, perturb_bodies(robot.model, seed=5))
    root = etree.fromstring(out.read_bytes())
    assert root.find("include").get("file") == "../model/sensors.xml"
    assert root.find("compiler").get("meshdir") == "../model/meshes"
    mj = mujoco.MjModel.from_xml_path(str(out))  # finds the included sensor and the mesh
    assert mj.nmesh == 1 and mj.nsensor == 1 and mj.njnt == 5


def test_write_identified_model_dispatches_on_the_format(tmp_path: Path) -> None:
    urdf_robot = dynid.load_robot("arm4")
    params = body_parameters(urdf_robot.model)
    written = write_identified_model(
        None,
        tmp_path / "arm4.urdf",
        urdf_robot,
        params,
        armature=np.full(4, 0.1),
        viscous=np.full(4, 0.5),
        coulomb={"joint2": 0.2},
    )
    assert written.format == "urdf" and "armature" in written.notes[0]
    back = dynid.load_robot(written.path)
    np.testing.assert_allclose(back.model.damping, 0.5)
    assert back.model.friction[1] == 0.2
    robot = dynid.load_robot(ARM5)
    written = write_identified_model(
        ARM5,
        tmp_path / "arm5.xml",
        robot,
        body_parameters(robot.model),
        armature=np.full(5, 0.05),
        viscous={"wrist": 0.7},
        coulomb=np.full(5, 0.2),
    )
    assert written.format == "mjcf" and written.notes == ()
    mj = mujoco.MjModel.from_xml_path(str(written.path))
    np.testing.assert_allclose(mj.dof_armature, 0.05)
    np.testing.assert_allclose(mj.dof_frictionloss, 0.2)
    assert mj.dof_damping[mj.joint("wrist").dofadr[0]] == 0.7


# --------------------------------------------------------------------------------------------
# Errors: one line, naming the file and what to do.

_ARM = """<mujoco><compiler angle="radian"/>{extra}<worldbody>
<body name="a" pos="0 0 1" {battr}>{joint}
<inertial mass="1" pos="0.1 0 0" diaginertia="0.1 0.1 0.1"/>
{inside}</body>{after}</worldbody></mujoco>"""


@pytest.mark.parametrize(
    ("xml", "match"),
    [
        ("<mujoco><worldbody><body name='a'><joint name='j'/>", "line 1.*truncated or not XML"),
        (
            "<robot2 name='x'/>",
            r"not a URDF or MJCF model \(root element is <robot2>, not <robot> or <mujoco>\)",
        ),
        ("", "empty file"),
        (
            _ARM.format(extra="", battr="", joint="<freejoint/>", inside="", after=""),
            "body a has a free joint.*fixed-base",
        ),
        (
            _ARM.format(
                extra="", battr="", joint='<joint name="j" type="ball"/>', inside="", after=""
            ),
            "joint j is a ball joint",
        ),
        (
            _ARM.format(
                extra="",
                battr="",
                joint='<joint name="j1"/><joint name="j2" axis="1 0 0"/>',
                inside="",
                after="",
            ),
            "body a has 2 joints .*one joint per body",
        ),
        (
            _ARM.format(extra="", battr="", joint="<joint/>", inside="", after=""),
            "has no name; dynid matches log columns by joint name",
        ),
        (
            _ARM.format(
                extra="",
                battr="",
                joint='<joint name="j"/>',
                inside='<frame pos="0 0 1"><body name="b"/></frame>',
                after="",
            ),
            "does not read a <frame>",
        ),
        (
            _ARM.format(
                extra="",
                battr='axisangle="1 1 0 0.3"',
                joint='<joint name="j"/>',
                inside="",
                after="",
            ),
            "axisangle.*not a unit vector",
        ),
        (
            _ARM.format(
                extra='<compiler eulerseq="XYZ"/>',
                battr='euler="0.1 0.2 0.3"',
                joint='<joint name="j"/>',
                inside="",
                after="",
            ),
            "upper-case \\(extrinsic\\)",
        ),
        (
            _ARM.format(
                extra='<compiler settotalmass="3"/>',
                battr="",
                joint='<joint name="j"/>',
                inside="",
                after="",
            ),
            "settotalmass",
        ),
        (
            _ARM.format(
                extra="",
                battr="",
                joint='<joint name="j"/>',
                inside='<body name="b"><joint name="k"/><geom type="sphere" size="0.1" '
                'contype="0" conaffinity="0"/></body>',
                after="",
            ),
            "body b takes its inertia from its geoms.*contype=conaffinity=0.*explicit <inertial>",
        ),
        (
            _ARM.format(
                extra="",
                battr="",
                joint='<joint name="j"/>',
                inside="",
                after='<body name="c"><joint name="k"/><geom size="0.1"/></body>',
            ),
            "body c is a second tree of moving bodies",
        ),
        (
            _ARM.format(
                extra="", battr="", joint='<joint name="j" class="nope"/>', inside="", after=""
            ),
            "unknown default class 'nope'",
        ),
        (
            _ARM.format(
                extra="",
                battr="",
                joint='<joint name="j"/>',
                inside='<include file="x.xml"/>',
                after="",
            ),
            "included file .*x.xml not found",
        ),
        (
            _ARM.format(
                extra='<compiler autolimits="false"/>',
                battr="",
                joint='<joint name="j" range="-1 1"/>',
                inside="",
                after="",
            ),
            'a range without limited while <compiler autolimits="false">',
        ),
    ],
)
def test_bad_mjcf_is_refused_in_one_line(tmp_path: Path, xml: str, match: str) -> None:
    path = tmp_path / "bad.xml"
    path.write_text(xml)
    with pytest.raises(ModelError, match=match) as err:
        dynid.load_robot(path)
    assert "\n" not in str(err.value)
    assert str(path) in str(err.value)


def test_springs_and_gravity_compensation_are_warned_about(tmp_path: Path) -> None:
    path = tmp_path / "spring.xml"
    path.write_text(
        _ARM.format(
            extra="",
            battr='gravcomp="1"',
            joint='<joint name="j" stiffness="3"/>',
            inside="",
            after="",
        )
    )
    with pytest.warns(dynid.exceptions.DynidWarning) as record:
        dynid.load_robot(path)
    text = " ".join(str(w.message) for w in record)
    assert "stiffness=3" in text and "gravcomp=1" in text


def test_writer_refuses_bad_requests(tmp_path: Path) -> None:
    robot = dynid.load_robot(ARM5)
    params = body_parameters(robot.model)
    out = tmp_path / "out.xml"
    with pytest.raises(InputError, match="would overwrite the input"):
        write_identified_mjcf(ARM5, ARM5, robot, params)
    scene_robot = dynid.load_robot(SCENE)
    with pytest.raises(InputError, match="would overwrite the input"):
        write_identified_mjcf(SCENE, ARM5, scene_robot, params)
    with pytest.raises(InputError, match=r"shape \(5, 10\)"):
        write_identified_mjcf(ARM5, out, robot, params[:3])
    bad = params.copy()
    bad[1, 4] = np.nan
    with pytest.raises(InputError, match=r"row 1 \(shoulder_pitch\) has NaN"):
        write_identified_mjcf(ARM5, out, robot, bad)
    with pytest.raises(InputError, match=r"joint elbow: damping .* -1 must be a non-negative"):
        write_identified_mjcf(ARM5, out, robot, params, damping={"elbow": -1.0})
    with pytest.raises(InputError, match="unknown joints nope"):
        write_identified_mjcf(ARM5, out, robot, params, armature={"nope": 1.0})
    light = params.copy()
    light[0, 0] = -1.0
    with pytest.raises(ModelError, match=r"body link1 \(body of joint shoulder_yaw\): mass -1 kg"):
        write_identified_mjcf(ARM5, out, robot, light)
    flat = params.copy()
    flat[0, 4:] = [1.0, 0.0, 0.0, 0.0, 0.0, 10.0]  # Izz > Ixx + Iyy about the COM
    with pytest.raises(ModelError, match="not those of a rigid body"):
        write_identified_mjcf(ARM5, out, robot, flat)
    other = dynid.load_robot("arm4")
    with pytest.raises(ModelError, match="are not those of this MJCF"):
        write_identified_mjcf(ARM5, out, other, body_parameters(other.model))
    with pytest.raises(ModelError, match="defined in an included file"):
        write_identified_mjcf(SCENE, out, scene_robot, perturb_bodies(scene_robot.model))
    assert not out.exists()  # nothing half-written
    tool = dynid.load_robot(ARM5)
    heavy = params.copy()
    heavy[3, 0] = 0.12  # the wrist's body lighter than its welded tool (0.1 kg) and finger
    with pytest.raises(ModelError, match="after subtracting the bodies welded or locked to it"):
        write_identified_mjcf(ARM5, out, tool, heavy, welded="keep")
    with pytest.raises(InputError, match="welded must be 'merge' or 'keep'"):
        write_identified_mjcf(ARM5, out, tool, heavy, welded="fuse")


def test_inertia_from_geoms_everywhere_is_refused_for_writing(tmp_path: Path) -> None:
    path = tmp_path / "geoms.xml"
    path.write_text(
        ARM5.read_text().replace('autolimits="true"', 'autolimits="true" inertiafromgeom="true"')
    )
    robot = dynid.load_robot(path)
    with pytest.raises(ModelError, match='inertiafromgeom="true"> makes MuJoCo ignore'):
        write_identified_mjcf(path, tmp_path / "out.xml", robot, perturb_bodies(robot.model))


def test_render_writes_nothing(tmp_path: Path) -> None:
    robot = dynid.load_robot(ARM5)
    text = render_identified_mjcf(ARM5, robot, body_parameters(robot.model), damping=np.ones(5))
    assert text.count('damping="1"') == 5
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------
# Both ways, end to end.


def _mj_log(mj: mujoco.MjModel, names: tuple[str, ...], lock: dict[str, float], seed: int):
    """MuJoCo's torques along a smooth Fourier trajectory (exact q̇, q̈), as a dynid Log."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 10.0, 0.004)
    k = np.arange(1, 6)
    wt = np.outer(k, 2 * np.pi * 0.1 * t)
    a, b = rng.normal(0.0, 0.3, (2, len(names), k.size)) / k
    w = 2 * np.pi * 0.1 * k
    q = (a @ np.sin(wt) + b @ np.cos(wt)).T
    dq = ((a * w) @ np.cos(wt) - (b * w) @ np.sin(wt)).T
    ddq = (-(a * w**2) @ np.sin(wt) - (b * w**2) @ np.cos(wt)).T
    tau = _mj_inverse(mj, names, q, dq, ddq, locked=lock)
    return dynid.Log(t=t, joint_names=names, q=q, tau=tau, dq=dq, ddq=ddq, source=f"mujoco{seed}")


@pytest.mark.slow
def test_mujoco_logs_identified_into_an_mjcf_that_mujoco_runs(tmp_path: Path) -> None:
    """MuJoCo's torques → dynid (from a wrong model) → written MJCF → MuJoCo predicts held-out."""
    from dynid.workflow.identify import identify_robot

    # Every joint logged: a locked gripper would be subtracted from the identified wrist body,
    # which the consistent estimate does not constrain to leave a rigid body.
    lock: dict[str, float] = {}
    truth = _mj(ARM5)
    names = dynid.load_robot(ARM5).joint_names
    train, held = _mj_log(truth, names, lock, 1), _mj_log(truth, names, lock, 2)
    # The starting model: every body perturbed, wrong armature and damping.
    start = dynid.load_robot(ARM5, lock=lock)
    wrong = tmp_path / "wrong.xml"
    write_identified_mjcf(
        ARM5,
        wrong,
        start,
        _rotated_perturbation(start, 7),
        armature=np.full(5, 0.5),
        damping=np.full(5, 0.05),
    )
    robot = dynid.load_robot(wrong, lock=lock)
    rep = identify_robot(robot, [train], terms="armature+viscous", filter="harris:10:3")
    r = rep.result
    armature = [r.theta[r.names.index(f"{j}.armature")] for j in names]
    viscous = [r.theta[r.names.index(f"{j}.fv")] for j in names]
    written = write_identified_model(
        None,
        tmp_path / "identified.xml",
        robot,
        rep.body_parameters,
        armature=armature,
        viscous=viscous,
        protect=[wrong],
    )

    def rms_error(path: Path) -> np.ndarray:
        mj = _mj(path)
        pred = _mj_inverse(mj, names, held.q, held.dq, held.ddq, locked=lock)
        return np.sqrt(np.mean((pred - held.tau) ** 2, 0) / np.mean(held.tau**2, 0))

    before, after = rms_error(wrong), rms_error(written.path)
    # Measured: 0.11-0.96 for the wrong start, 3.2e-4 at most identified.
    assert np.all(after < 2e-3), after
    assert np.all(after < 0.05 * before), (before, after)


def test_a_doctype_is_kept_and_entities_are_refused(tmp_path: Path) -> None:
    head = '<?xml version="1.0" encoding="utf-8"?>\n'
    body = ARM5.read_text()[len(head) :]
    dtd = tmp_path / "dtd.xml"
    dtd.write_text(head + '<!DOCTYPE mujoco [<!ENTITY m "5">]>\n' + body)
    robot = dynid.load_robot(dtd)
    out = tmp_path / "out.xml"
    write_identified_mjcf(dtd, out, robot, perturb_bodies(robot.model))
    assert '<!DOCTYPE mujoco [<!ENTITY m "5">]>' in out.read_text()
    used = tmp_path / "entity.xml"
    used.write_text(dtd.read_text().replace('<inertial mass="5"', '<inertial mass="&m;"'))
    with pytest.raises(ModelError) as err:
        dynid.load_robot(used)
    assert str(used) in str(err.value) and "\n" not in str(err.value)


# --------------------------------------------------------------------------------------------
# The dynid extension (<custom> entries; tests/test_model_extension.py has the round trips).


def _full_model(robot: dynid.Robot, seed: int):
    from dynid.dynamics.terms import TERM_TABLE, JointTerms
    from dynid.model.extension import ModelExtension, body_links

    rng = np.random.default_rng(seed)
    values = {j: {t: float(rng.uniform(0.01, 1.0)) for t in TERM_TABLE} for j in robot.joint_names}
    terms = JointTerms.from_values(robot.joint_names, values, eps=0.03, stribeck_velocity=0.2)
    # Scaled bodies: what is welded or locked to them subtracted, they stay rigid bodies.
    bodies = body_parameters(robot.model) * rng.uniform(1.1, 1.4, (robot.nq, 1))
    links = body_links(robot.model)
    return ModelExtension(terms, {links[i]: bodies[i] for i in (1, 3)}, {"filter": "finite"})


def test_extension_joins_another_tools_custom_and_replaces_its_own(tmp_path: Path) -> None:
    src = tmp_path / "arm5.xml"
    text = ARM5.read_text().replace(
        "</mujoco>", '  <custom>\n    <numeric name="other/gain" data="3"/>\n  </custom>\n</mujoco>'
    )
    src.write_text(text)
    robot = dynid.load_robot(src)
    params = body_parameters(robot.model)
    first, second = tmp_path / "first.xml", tmp_path / "second.xml"
    write_identified_mjcf(src, first, robot, params, extension=_full_model(robot, 1))
    ext = _full_model(robot, 2)
    write_identified_mjcf(first, second, robot, params, extension=ext)
    written = second.read_text()
    assert written.count("<custom>") == 1 and '<numeric name="other/gain" data="3"/>' in written
    assert written.count('name="dynid/model"') == 1 and written.count("dynid/shoulder_yaw/fv") == 1
    back = dynid.load_robot(second)
    assert back.terms.value_of() == ext.terms.value_of() and back.provenance == {"filter": "finite"}
    mj = mujoco.MjModel.from_xml_path(str(second))
    assert mj.numeric("other/gain").data[0] == 3.0
    assert mj.numeric("dynid/elbow/fs").data[0] == ext.terms.value_of()["elbow"]["stribeck"]
    # Written without an extension, only the other tool's entry stays.
    plain = tmp_path / "plain.xml"
    write_identified_mjcf(second, plain, robot, params)
    assert "dynid/" not in plain.read_text() and "other/gain" in plain.read_text()


def test_extension_of_a_scene_goes_into_the_scene_file(tmp_path: Path) -> None:
    robot = dynid.load_robot(SCENE, lock={"gripper": 0.0})
    ext = _full_model(robot, 3)
    out = tmp_path / "scene.xml"
    write_identified_mjcf(None, out, robot, body_parameters(robot.model), extension=ext)
    assert "<custom>" in out.read_text() and "dynid/" not in ARM5.read_text()
    back = dynid.load_robot(out, lock={"gripper": 0.0})
    assert back.terms.value_of() == ext.terms.value_of()
    for link, pi in ext.inertials.items():
        j = back.model.getFrameId(link)
        have = back.model.inertias[back.model.frames[j].parentJoint].toDynamicParameters()
        np.testing.assert_allclose(have, pi, rtol=0, atol=1e-12 * np.abs(pi).max())
    # Entries in an included file cannot be replaced from the scene: refused in one line.
    entry = '<custom><numeric name="dynid/elbow/fv" data="0.5"/></custom>'
    (tmp_path / "arm5.xml").write_text(ARM5.read_text().replace("</mujoco>", f"{entry}</mujoco>"))
    scene = tmp_path / "in" / "scene.xml"
    scene.parent.mkdir()
    scene.write_text(SCENE.read_text().replace('file="arm5.xml"', 'file="../arm5.xml"'))
    robot = dynid.load_robot(scene, lock={"gripper": 0.0})
    assert robot.terms.value_of()["elbow"] == {"viscous": 0.5}
    with pytest.raises(ModelError, match=r"dynid/elbow/fv'> is in an included file; remove it"):
        write_identified_mjcf(None, tmp_path / "x.xml", robot, body_parameters(robot.model))
