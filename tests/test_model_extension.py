"""The dynid extension of a model file: the full model written beside the standard part, read back.

Round trips write a full model with every term of ``TERM_TABLE`` on several joints, non-default
ε and Stribeck velocity and full inertials unlike the standard part into a copy of
example-robot-data's UR5 URDF and of ``tests/data/mjcf/arm5.xml``; ``load_robot`` must give back
every term bitwise, the bodies to 1e-12 and the full model's inverse dynamics. The standard part
is checked against the readers of standard consumers: Pinocchio's ``buildModelFromUrdf`` and
MuJoCo's compiler.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from dynid import load_robot
from dynid.cli import main
from dynid.dynamics.terms import TERM_TABLE, JointTerms
from dynid.exceptions import InputError, ModelError
from dynid.model.extension import NAMESPACE, ModelExtension, body_links
from dynid.model.urdf_writer import body_parameters
from dynid.model.write import write_identified_model

ARM5 = Path(__file__).parent / "data" / "mjcf" / "arm5.xml"
PROVENANCE = {"filter": "harris:40:4", "method": "wls", "dynid": "0.1.0"}


def _values(joints: tuple[str, ...], seed: int) -> dict[str, dict[str, float]]:
    """Every term of the table on the first three joints, one term on the fourth, none after."""
    rng = np.random.default_rng(seed)
    values = {
        j: {
            name: float(rng.uniform(0.01, 2.0) if t.nonnegative else rng.uniform(-1.0, 1.0))
            for name, t in TERM_TABLE.items()
        }
        for j in joints[:3]
    }
    values[joints[3]] = {"offset": -0.25}
    return values


def _full_bodies(std: np.ndarray, rows: tuple[int, ...], seed: int) -> np.ndarray:
    """Physical bodies unlike ``std`` on ``rows``: scaled masses, moved centres, more inertia."""
    rng = np.random.default_rng(seed)
    full = std.copy()
    for i in rows:
        m, h = std[i, 0], std[i, 1:4]
        c = h / m + rng.uniform(-0.01, 0.01, 3)
        inertia_c = np.asarray(pin.Inertia.FromDynamicParameters(std[i]).inertia)
        scale = rng.uniform(1.1, 1.3)
        full[i] = pin.Inertia(
            m * scale, c, inertia_c * scale + 1e-3 * np.eye(3)
        ).toDynamicParameters()
    return full


def _with_bodies(robot, bodies: np.ndarray):
    model = robot.model.copy()
    for i, pi in enumerate(bodies, start=1):
        model.inertias[i] = pin.Inertia.FromDynamicParameters(pi)
    return replace(robot, model=model)


def _case(robot, seed: int = 0, rows: tuple[int, ...] = (0, 2, 3)):
    """(extension, the full Robot it describes, the standard part written beside it).

    The standard part (a refit): bodies 1 % off the input's, viscous and Coulomb friction; the
    full model: other bodies on ``rows``, every term on three joints.
    """
    terms = JointTerms.from_values(
        robot.joint_names, _values(robot.joint_names, seed), eps=0.023, stribeck_velocity=0.117
    )
    std = body_parameters(robot.model) * 1.01
    full = _with_bodies(robot, _full_bodies(std, rows, seed)).with_terms(terms)
    standard_model = _with_bodies(robot, std).model
    ext = ModelExtension.from_models(full.terms, full.model, standard_model, PROVENANCE)
    n = robot.nq
    standard = {
        "body_params": std,
        "viscous": np.linspace(0.1, 0.6, n),
        "coulomb": np.linspace(0.2, 0.7, n),
    }
    return ext, full, standard


def _states(n: int, count: int = 6, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.5, 1.5, (3, count, n))


def _check_full(loaded, full, ext: ModelExtension) -> None:
    """``loaded`` is the full Robot ``full``: terms bitwise, bodies to 1e-12, same torques."""
    want, got = full.terms.value_of(), loaded.terms.value_of()
    assert got.keys() == want.keys()
    for joint in want:
        if not want[joint] and loaded.source_format == "mjcf":
            # An MJCF joint without entries has its native terms: zero entries say "none".
            assert not any(got[joint].values()), joint
            continue
        assert got[joint].keys() == want[joint].keys(), joint
        for term, value in want[joint].items():
            assert np.float64(got[joint][term]).tobytes() == np.float64(value).tobytes()
    assert (loaded.terms.eps, loaded.terms.stribeck_velocity) == (0.023, 0.117)
    assert dict(loaded.provenance) == PROVENANCE
    links = body_links(loaded.model)
    for link, pi in ext.inertials.items():
        have = loaded.model.inertias[links.index(link) + 1].toDynamicParameters()
        np.testing.assert_allclose(have, pi, rtol=0, atol=1e-12 * np.max(np.abs(pi)))
    q, dq, ddq = _states(loaded.nq)
    np.testing.assert_allclose(
        loaded.inverse_dynamics(q, dq, ddq),
        full.inverse_dynamics(q, dq, ddq),
        rtol=1e-10,
        atol=1e-9,
    )


# --------------------------------------------------------------------------------------------
# URDF.


@pytest.fixture(scope="module")
def ur5():
    pytest.importorskip("example_robot_data")
    return load_robot("ur5")


@pytest.fixture(scope="module")
def ur5_written(ur5, tmp_path_factory):
    """(path with the extension, path without it, extension, full Robot, standard part)."""
    ext, full, standard = _case(ur5)
    directory = tmp_path_factory.mktemp("ur5")
    out, plain = directory / "full.urdf", directory / "plain.urdf"
    write_identified_model(ur5.model_path, out, ur5, extension=ext, **standard)
    write_identified_model(ur5.model_path, plain, ur5, **standard)
    return out, plain, ext, full, standard


def test_urdf_round_trip_gives_back_the_full_model(ur5_written):
    out, _, ext, full, _ = ur5_written
    assert set(ext.inertials) == {"shoulder_link", "forearm_link", "wrist_1_link"}
    _check_full(load_robot(out), full, ext)


def test_urdf_standard_consumers_read_the_standard_part_only(ur5_written, ur5):
    out, plain, _, _, standard = ur5_written
    with_ext, without = pin.buildModelFromUrdf(str(out)), pin.buildModelFromUrdf(str(plain))
    for j in range(with_ext.njoints):
        assert np.array_equal(
            with_ext.inertias[j].toDynamicParameters(), without.inertias[j].toDynamicParameters()
        )
    for name in ("armature", "damping", "friction", "lowerPositionLimit", "effortLimit"):
        assert np.array_equal(getattr(with_ext, name), getattr(without, name))
    robot = load_robot(out, extensions=False)
    np.testing.assert_allclose(
        body_parameters(robot.model), standard["body_params"], rtol=1e-12, atol=1e-15
    )
    assert robot.terms.value_of() == {
        j: {"viscous": v, "coulomb": c}
        for j, v, c in zip(ur5.joint_names, standard["viscous"], standard["coulomb"], strict=True)
    }
    assert robot.provenance == {}


def test_urdf_extension_is_namespaced_and_the_rest_of_the_file_is_the_standard_writers(
    ur5_written,
):
    out, plain, ext, _, _ = ur5_written
    text = out.read_text()
    root = etree.fromstring(out.read_bytes())
    assert root.nsmap["dynid"] == NAMESPACE
    assert len(root.findall(f"{{{NAMESPACE}}}model")) == 1
    assert all(len(j.findall(f"{{{NAMESPACE}}}terms")) == 1 for j in root.findall("joint")
               if j.get("type") != "fixed")  # fmt: skip
    assert len(root.findall(f"link/{{{NAMESPACE}}}inertial")) == len(ext.inertials)
    assert '<dynid:terms armature="' in text
    # Removing the dynid lines and the declaration gives back the file written without them.
    stripped = re.sub(r"\n\s*<dynid:inertial>.*?</dynid:inertial>", "", text, flags=re.S)
    stripped = re.sub(r"\n\s*<dynid:[^>]*/>", "", stripped).replace(
        f' xmlns:dynid="{NAMESPACE}"', ""
    )
    assert stripped == plain.read_text()


def test_urdf_with_locked_joint_keeps_merged_bodies(ur5, tmp_path):
    robot = load_robot(ur5.model_path, lock={"wrist_3_joint": 0.4})
    ext, full, standard = _case(robot, seed=5, rows=(1, 4))  # wrist_2 lumps wrist_3_link
    out = tmp_path / "locked.urdf"
    write_identified_model(robot.model_path, out, robot, extension=ext, **standard)
    _check_full(load_robot(out, lock={"wrist_3_joint": 0.4}), full, ext)
    # Unlocked, the joint has what the file gives it: no dynid terms, the input's <dynamics>.
    unlocked = load_robot(out)
    assert unlocked.terms.value_of()["wrist_3_joint"] == {}
    assert unlocked.terms.value_of()["wrist_2_joint"] == full.terms.value_of()["wrist_2_joint"]


def test_identifying_an_identified_urdf_replaces_its_extension(ur5_written, tmp_path):
    out, plain, _, _, standard = ur5_written
    robot = load_robot(out)
    ext2, full2, standard2 = _case(robot, seed=9, rows=(5,))
    again = tmp_path / "again.urdf"
    write_identified_model(out, again, robot, extension=ext2, **standard2)
    root = etree.fromstring(again.read_bytes())
    assert len(root.findall(f"{{{NAMESPACE}}}model")) == 1
    assert [link.getparent().get("name") for link in root.iter(f"{{{NAMESPACE}}}inertial")] == [
        "wrist_3_link"
    ]
    assert sum(1 for _ in root.iter(f"{{{NAMESPACE}}}terms")) == 6
    assert again.read_text().count("xmlns:dynid") == 1
    _check_full(load_robot(again), full2, ext2)
    # Without an extension, the input's goes: the file is the plain standard part.
    dropped = tmp_path / "dropped.urdf"
    write_identified_model(out, dropped, robot, **standard)
    assert dropped.read_text().replace(f' xmlns:dynid="{NAMESPACE}"', "") == plain.read_text()


# --------------------------------------------------------------------------------------------
# MJCF.


@pytest.fixture(scope="module")
def arm5_written(tmp_path_factory):
    robot = load_robot(ARM5)
    ext, full, standard = _case(robot, seed=2, rows=(0, 2, 3, 4))
    directory = tmp_path_factory.mktemp("arm5")
    out, plain = directory / "full.xml", directory / "plain.xml"
    write_identified_model(ARM5, out, robot, extension=ext, **standard)
    write_identified_model(ARM5, plain, robot, **standard)
    return out, plain, ext, full, standard


def test_mjcf_round_trip_gives_back_the_full_model(arm5_written):
    out, _, ext, full, _ = arm5_written
    assert set(ext.inertials) == {"link1", "link3", "link4", "finger"}
    loaded = load_robot(out)
    _check_full(loaded, full, ext)
    assert loaded.terms.prismatic == (False, False, False, False, True)  # the slide gripper


def test_mjcf_standard_part_is_native_and_mujoco_reads_it(arm5_written):
    mujoco = pytest.importorskip("mujoco")
    out, plain, _, _, standard = arm5_written
    mj, mj_plain = mujoco.MjModel.from_xml_path(str(out)), mujoco.MjModel.from_xml_path(str(plain))
    dofs = [int(mj.joint(n).dofadr[0]) for n in load_robot(out).joint_names]
    np.testing.assert_array_equal(mj.dof_damping[dofs], standard["viscous"])
    np.testing.assert_array_equal(mj.dof_frictionloss[dofs], standard["coulomb"])
    for name in ("dof_armature", "dof_damping", "dof_frictionloss", "body_mass", "body_inertia"):
        assert np.array_equal(getattr(mj, name), getattr(mj_plain, name)), name
    assert mj.nnumeric > 0 and mj.ntext == 1
    robot = load_robot(out, extensions=False)
    np.testing.assert_allclose(
        body_parameters(robot.model), standard["body_params"], rtol=1e-12, atol=1e-15
    )
    assert robot.terms.value_of()["elbow"] == {
        "armature": 0.15, "viscous": standard["viscous"][2], "coulomb": standard["coulomb"][2]
    }  # fmt: skip
    assert load_robot(plain).provenance == {}


def test_mjcf_with_locked_gripper_and_reidentification(arm5_written, tmp_path):
    out = arm5_written[0]
    robot = load_robot(out, lock={"gripper": 0.02})
    ext, full, standard = _case(robot, seed=4, rows=(3,))  # link4 lumps tool and finger
    again = tmp_path / "again.xml"
    write_identified_model(out, again, robot, extension=ext, **standard)
    _check_full(load_robot(again, lock={"gripper": 0.02}), full, ext)
    text = again.read_text()
    assert text.count("<custom>") == 1 and text.count('name="dynid/model"') == 1
    assert "dynid/finger/inertial" not in text and "dynid/gripper/" not in text


# --------------------------------------------------------------------------------------------
# Records and bad input.


def test_model_extension_refuses_what_no_file_holds(ur5):
    names = ur5.joint_names
    with pytest.raises(InputError, match=r"fv=-0\.1 is negative"):
        ModelExtension(JointTerms.from_values(names, {names[0]: {"viscous": -0.1}}))
    with pytest.raises(InputError, match="not a finite number"):
        ModelExtension(JointTerms.from_values(names, {names[0]: {"offset": np.inf}}))
    terms = JointTerms.from_values(names, {})
    with pytest.raises(InputError, match="10 finite standard parameters"):
        ModelExtension(terms, {"shoulder_link": np.zeros(10)})
    with pytest.raises(InputError, match="without ';'"):
        ModelExtension(terms, provenance={"filter": "a;b"})
    with pytest.raises(InputError, match="provenance key 'eps'"):
        ModelExtension(terms, provenance={"eps": "1"})
    with pytest.raises(InputError, match="needs the joint terms' values"):
        ModelExtension(JointTerms.uniform(names, ["viscous"]))


def test_writers_refuse_an_extension_for_other_joints_or_links(ur5, tmp_path):
    std = body_parameters(ur5.model)
    other = ModelExtension(JointTerms.from_values(ur5.joint_names[:3], {}))
    with pytest.raises(InputError, match="terms are for joints"):
        write_identified_model(None, tmp_path / "x.urdf", ur5, std, extension=other)
    stray = ModelExtension(JointTerms.from_values(ur5.joint_names, {}), {"tool0": std[0]})
    with pytest.raises(InputError, match="inertial for 'tool0', which no joint"):
        write_identified_model(None, tmp_path / "x.urdf", ur5, std, extension=stray)
    assert not (tmp_path / "x.urdf").exists()


SMALL_URDF = """<?xml version="1.0"?>
<robot name="small" xmlns:dynid="urn:dynid:model:1">
  <dynid:model eps="0.02"/>
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
    {terms}
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.1 0 0"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    {inertial}
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="l1"/><child link="tool"/>{fixed}
  </joint>
  <link name="tool"/>
  <transmission name="t1"><joint name="j1">{transmission}</joint></transmission>
</robot>
"""

_GOOD_INERTIAL = (
    '<dynid:inertial><origin xyz="0.1 0 0"/><mass value="{m}"/>'
    '<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></dynid:inertial>'
)


def _small(**parts: str) -> str:
    return SMALL_URDF.format(
        **{"terms": "", "inertial": "", "fixed": "", "transmission": "", **parts}
    )


@pytest.mark.parametrize(
    ("parts", "match"),
    [
        ({"terms": '<dynid:terms fx="1"/>'}, r"joint j1: <dynid:terms> attribute 'fx' is not a "
         r"joint term \(terms: armature, fv, fc, offset"),
        ({"terms": '<dynid:terms fv="abc"/>'}, r"joint j1: <dynid:terms>: fv='abc' is not a "),
        ({"terms": '<dynid:terms offset="nan"/>'}, r"joint j1: <dynid:terms>: offset=nan is not a"),
        ({"terms": '<dynid:terms fc="-0.5"/>'}, r"joint j1: <dynid:terms>: fc=-0.5 is negative"),
        ({"terms": '<dynid:terms/><dynid:terms/>'}, r"joint j1: a second <dynid:terms>"),
        ({"terms": "<dynid:friction/>"}, r"<dynid:friction> in <joint> is not a dynid extension"),
        ({"inertial": "<dynid:terms/>"}, r"<dynid:terms> in <link> is not a dynid extension"),
        ({"transmission": "<dynid:terms/>"}, r"<dynid:terms> in <joint> is not a dynid"),
        ({"fixed": '<dynid:terms fv="1"/>'}, r"joint tool_joint is fixed: <dynid:terms> belongs"),
        ({"inertial": _GOOD_INERTIAL.format(m="-1", ixx="0.01")}, r"link l1: <dynid:inertial>: "
         r"mass -1 kg is not positive"),
        ({"inertial": _GOOD_INERTIAL.format(m="1", ixx="0.5")}, r"link l1: <dynid:inertial>: "
         r"principal moments .* violate the triangle inequality"),
        ({"inertial": _GOOD_INERTIAL.format(m="1", ixx="x")}, r"link l1: <dynid:inertial>: "
         r"ixx='x' is not 1 numbers"),
        ({"inertial": _GOOD_INERTIAL.format(m="inf", ixx="0.01")}, r"link l1: <dynid:inertial>: "
         r"values that are not finite"),
        ({"inertial": "<dynid:inertial><mass value='1'/></dynid:inertial>"}, r"link l1: "
         r"<dynid:inertial>: holds <mass>; it takes one <mass>, one <inertia>"),
    ],
)  # fmt: skip
def test_bad_urdf_extension_is_a_one_line_model_error(tmp_path, capsys, parts, match):
    path = tmp_path / "bad.urdf"
    path.write_text(_small(**parts))
    with pytest.raises(ModelError, match=match) as err:
        load_robot(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    load_robot(path, extensions=False)  # a standard consumer reads it
    out = tmp_path / "x.csv"
    assert main(["simulate", "--urdf", str(path), "--out", str(out), "--duration", "0.01"]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert re.search(match, captured.err)
    assert not out.exists()


def test_small_urdf_with_a_good_extension(tmp_path):
    path = tmp_path / "good.urdf"
    path.write_text(
        _small(
            terms='<dynid:terms fv="0.5" fs="0.25"/>',
            inertial=_GOOD_INERTIAL.format(m="2", ixx="0.01"),
        )
    )
    robot = load_robot(path)
    assert robot.terms.value_of() == {"j1": {"viscous": 0.5, "stribeck": 0.25}}
    assert robot.terms.eps == 0.02 and robot.terms.stribeck_velocity == 0.05
    assert robot.model.inertias[1].mass == 2.0
    assert load_robot(path, extensions=False).model.inertias[1].mass == 1.0


SMALL_MJCF = """<mujoco><compiler angle="radian"/>
  <worldbody><body name="b1"><joint name="j1" damping="0.3"/>
    <inertial mass="1" pos="0.1 0 0" diaginertia="0.01 0.01 0.01"/></body></worldbody>
  <custom>{entries}</custom>
</mujoco>
"""


@pytest.mark.parametrize(
    ("entries", "match"),
    [
        ('<numeric name="dynid/j1/fx" data="1"/>', r"<numeric name='dynid/j1/fx'> is not a dynid "
         r"entry \(known: .*armature, fv, fc, offset"),
        ('<numeric name="dynid/j1/fv" data="1 2"/>', r"'dynid/j1/fv'>: 2 values, it takes 1"),
        ('<numeric name="dynid/j1/fv" size="3" data="1"/>', r"1 values \(size=3\), it takes 1"),
        ('<numeric name="dynid/j1/fv" data="-1"/>', r"'dynid/j1/fv'>: fv=-1.0 is negative"),
        ('<numeric name="dynid/j1/fv" data="inf"/>', r"fv=inf is not a finite number"),
        ('<numeric name="dynid/j2/fv" data="1"/>', r"joint j2: dynid terms for a joint the model "
         r"does not have \(joints: j1\)"),
        ('<numeric name="dynid/model" data="1"/>', r"'dynid/model'> is not a dynid entry"),
        ('<text name="dynid/model" data="eps"/>', r"'eps' is not key=value"),
        ('<text name="dynid/model" data="stribeck_velocity=0"/>', r"stribeck_velocity='0' must "
         r"be a finite number > 0"),
        ('<numeric name="dynid/b1/inertial" data="1 0 0 0"/>', r"4 values, it takes 10"),
        ('<numeric name="dynid/b1/inertial" data="1 0.1 0 0 0.5 0 0.01 0 0 0.01"/>',
         r"'dynid/b1/inertial'>: principal moments .* triangle"),
        ('<numeric name="dynid/b9/inertial" data="1 0 0 0 0.01 0 0.01 0 0 0.01"/>',
         r"the model has no body 'b9'"),
    ],
)  # fmt: skip
def test_bad_mjcf_extension_is_a_one_line_model_error(tmp_path, capsys, entries, match):
    path = tmp_path / "bad.xml"
    path.write_text(SMALL_MJCF.format(entries=entries))
    with pytest.raises(ModelError, match=match) as err:
        load_robot(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    assert load_robot(path, extensions=False).terms.value_of() == {"j1": {"viscous": 0.3}}
    out = tmp_path / "x.csv"
    assert main(["simulate", "--urdf", str(path), "--out", str(out), "--duration", "0.01"]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert not out.exists()


def test_mjcf_entries_of_other_tools_are_left_alone(tmp_path):
    path = tmp_path / "other.xml"
    path.write_text(
        SMALL_MJCF.format(entries='<numeric name="mine/x" data="1"/><text name="note" data="a"/>')
    )
    assert load_robot(path).terms.value_of() == {"j1": {"viscous": 0.3}}
    path.write_text(SMALL_MJCF.format(entries='<numeric name="dynid/j1/offset" data="-0.5"/>'))
    robot = load_robot(path)
    assert robot.terms.value_of() == {"j1": {"offset": -0.5}}
    assert robot.model.damping[0] == 0.0  # the full model's joint terms are the entries'
