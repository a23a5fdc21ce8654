"""Torque-driven MuJoCo logs of menagerie arms with armature, damping and dry friction.

An independent simulator's logs for ``benchmarks/mujoco_drives.py`` (and its test): menagerie's
UR5e (``universal_robots_ur5e/ur5e.xml``) and Panda (``franka_emika_panda/panda.xml``, fingers
locked closed: the 7 arm joints only), with the armature and damping menagerie gives (UR5e:
armature 0.1, damping 200 on the shoulder and elbow joints, 15 on the wrists; Panda: armature
0.1, damping 1) and a dry friction ``frictionloss`` per joint added (:data:`ARMS`).

MuJoCo's ``frictionloss`` is a constraint, solved at every step: while a joint sticks its force is
whatever keeps it still, within ±f (stick–slip), unlike dynid's smooth f·tanh(q̇/ε).

What :func:`make_case` does:

1. edits the MJCF (:func:`arm_mjcf`): every ``<geom>`` and mesh asset removed (menagerie's
   ``<inertial>`` elements are explicit, so the dynamics does not depend on the meshes, and no
   contact can disturb the log), the actuators removed (their ``forcerange`` clamps torque; the
   drive torque goes through ``qfrc_applied``), the Panda's finger joints, tendon and equality
   removed, ``frictionloss`` set per joint, the time step set;
2. writes the rigid-body model as a URDF from the compiled ``MjModel`` (:func:`write_urdf`:
   bodies, joint frames and axes, limits, inertias), checked against ``mj_inverse`` with
   friction, armature and damping zeroed (:func:`check_urdf`), and a perturbed copy
   (``dynid.model.parametrization.perturb_bodies``) as the identification's input;
3. tracks a random multisine inside the joint limits (:class:`Multisine`) with a PD law plus an
   inverse-dynamics feed-forward (rigid body, armature, damping and 80 % of the friction, as a
   controller knows them), on encoder positions, at every MuJoCo step (0.5 ms), logging every
   second step (1 kHz): t, q quantised to 19 bits per turn and the applied torque + 0.05 N·m
   noise, in dynid's CSV layout ``t,q_<joint>,tau_<joint>`` with the MJCF joint names;
4. writes a held-out log of another seed (another trajectory and noise draw), its truth (q, q̇,
   q̈ of the integrator, the noise-free torque, MuJoCo's friction force) and ``truth.json``.

Menagerie: the directory :func:`find_menagerie` finds (``$DYNID_MENAGERIE``, else
``/work/data/mujoco_menagerie``); only the two XML files are read, meshes are not needed.
"""

from __future__ import annotations

import json
import os
import time
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "ARMS",
    "ENCODER_BITS",
    "STICK_SLIP_SPEED",
    "TORQUE_NOISE",
    "ArmSpec",
    "Case",
    "Multisine",
    "SimulatedLog",
    "arm_mjcf",
    "check_urdf",
    "find_menagerie",
    "held_out_figures",
    "load_case",
    "make_case",
    "simulate",
    "stick_slip_share",
    "true_parameters",
    "write_urdf",
]

MENAGERIE_ENV = "DYNID_MENAGERIE"
DEFAULT_MENAGERIE = Path("/work/data/mujoco_menagerie")
#: Encoder resolution: counts per turn = 2**ENCODER_BITS.
ENCODER_BITS = 19
#: Gaussian noise added to the logged torque [N·m].
TORQUE_NOISE = 0.05
#: Below this speed [rad/s] MuJoCo's frictionloss sticks (the share reported as stick–slip).
STICK_SLIP_SPEED = 0.03
#: The controller's friction feed-forward: this share of the true frictionloss, f·tanh(q̇_r/ε).
FEEDFORWARD_FRICTION = 0.8
FEEDFORWARD_EPS = 0.02


@dataclass(frozen=True)
class ArmSpec:
    """One menagerie arm and how it is driven.

    Attributes:
        name: short name (``"ur5e"``, ``"panda"``).
        folder: menagerie folder.
        xml: MJCF file in it.
        joints: the arm joints, in order (MJCF names).
        frictionloss: dry friction added per joint [N·m].
        centre: centre of the trajectory per joint [rad].
        amplitude: largest |q − centre| per joint [rad].
        speed: largest |q̇| per joint [rad/s].
        kp: PD position gain per joint [N·m/rad].
        kd: PD velocity gain per joint [N·m·s/rad].
        velocity_limit: URDF ``<limit velocity>`` per joint [rad/s] (menagerie has none).
        locked: joints removed from the MJCF (held at 0).
    """

    name: str
    folder: str
    xml: str
    joints: tuple[str, ...]
    frictionloss: tuple[float, ...]
    centre: tuple[float, ...]
    amplitude: tuple[float, ...]
    speed: tuple[float, ...]
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    velocity_limit: tuple[float, ...]
    locked: tuple[str, ...] = ()


ARMS: dict[str, ArmSpec] = {
    "ur5e": ArmSpec(
        name="ur5e",
        folder="universal_robots_ur5e",
        xml="ur5e.xml",
        joints=(
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint",
        ),
        frictionloss=(5.0, 5.0, 4.0, 1.0, 0.8, 0.8),
        # menagerie's "home" keyframe
        centre=(-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0),
        amplitude=(1.2, 0.8, 1.2, 1.5, 1.5, 1.5),
        speed=(0.6, 0.6, 0.6, 1.2, 1.2, 1.2),
        kp=(2000.0, 2000.0, 1000.0, 100.0, 100.0, 50.0),
        kd=(50.0, 50.0, 25.0, 3.0, 3.0, 1.5),
        velocity_limit=(3.14, 3.14, 3.14, 3.14, 3.14, 3.14),
    ),
    "panda": ArmSpec(
        name="panda",
        folder="franka_emika_panda",
        xml="panda.xml",
        joints=tuple(f"joint{i}" for i in range(1, 8)),
        # of the order of the Coulomb levels identified on real Pandas (0.1-1.2 N·m)
        frictionloss=(1.0, 1.0, 0.8, 1.0, 0.5, 0.5, 0.3),
        # menagerie's "home" keyframe (arm part)
        centre=(0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853),
        amplitude=(1.5, 0.9, 1.5, 1.0, 1.5, 1.2, 1.5),
        speed=(1.0, 1.0, 1.0, 1.0, 1.2, 1.2, 1.2),
        kp=(600.0, 600.0, 500.0, 500.0, 150.0, 150.0, 50.0),
        kd=(30.0, 30.0, 25.0, 25.0, 5.0, 5.0, 2.0),
        velocity_limit=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
        locked=("finger_joint1", "finger_joint2"),
    ),
}


def find_menagerie(path: str | os.PathLike[str] | None = None) -> Path:
    """The menagerie checkout: ``path``, else ``$DYNID_MENAGERIE``, else the default.

    Raises:
        FileNotFoundError: none of them holds menagerie's UR5e and Panda XML files.
    """
    candidates = [path] if path is not None else [os.environ.get(MENAGERIE_ENV), DEFAULT_MENAGERIE]
    for c in candidates:
        if c and all((Path(c) / a.folder / a.xml).is_file() for a in ARMS.values()):
            return Path(c)
    tried = ", ".join(str(c) for c in candidates if c)
    raise FileNotFoundError(
        f"no mujoco_menagerie checkout with {ARMS['ur5e'].folder}/ and {ARMS['panda'].folder}/ "
        f"(tried {tried}); clone github.com/google-deepmind/mujoco_menagerie and set "
        f"${MENAGERIE_ENV}"
    )


# --------------------------------------------------------------------------- the MJCF


def _strip(root: ET.Element, tags: Sequence[str]) -> None:
    parents = {c: p for p in root.iter() for c in p}
    for el in list(root.iter()):
        if el.tag in tags and el in parents:
            parents[el].remove(el)


def _strip_meshes(root: ET.Element) -> None:
    """Remove every geom and mesh asset (and lights that target bodies: harmless, but tidy)."""
    _strip(root, ("geom", "mesh", "light", "site", "camera"))


def menagerie_model(spec: ArmSpec, menagerie: Path):
    """Menagerie's model as published (geoms and meshes stripped), compiled: ``MjModel``."""
    import mujoco

    root = ET.parse(menagerie / spec.folder / spec.xml).getroot()
    _strip_meshes(root)
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))


def arm_mjcf(
    spec: ArmSpec, menagerie: Path, *, timestep: float = 5e-4, integrator: str | None = None
) -> str:
    """The MJCF text of the simulated arm (see the module docstring, step 1).

    ``integrator``: a MuJoCo integrator name (``Euler``, ``RK4``, ``implicit``,
    ``implicitfast``) to replace menagerie's (``None``: as published).
    """
    root = ET.parse(menagerie / spec.folder / spec.xml).getroot()
    _strip_meshes(root)
    _strip(root, ("actuator", "keyframe", "tendon", "equality", "contact"))
    world = root.find("worldbody")
    for joint in world.iter("joint"):
        name = joint.get("name")
        if name in spec.locked:
            continue
        if name not in spec.joints:
            raise ValueError(f"{spec.xml}: joint {name!r} is neither an arm joint nor locked")
        joint.set("frictionloss", repr(spec.frictionloss[spec.joints.index(name)]))
    parents = {c: p for p in root.iter() for c in p}
    for joint in [j for j in world.iter("joint") if j.get("name") in spec.locked]:
        parents[joint].remove(joint)
    option = root.find("option")
    if option is None:
        option = ET.Element("option")
        root.insert(1, option)
    option.set("timestep", repr(timestep))
    if integrator is not None:
        option.set("integrator", integrator)
    return ET.tostring(root, encoding="unicode")


def effort_limits(spec: ArmSpec, menagerie: Path) -> np.ndarray:
    """Per arm joint, menagerie's actuator ``forcerange`` bound [N·m] (the drives' peak torque)."""
    import mujoco

    model = menagerie_model(spec, menagerie)
    out = np.full(len(spec.joints), np.nan)
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[a, 0])
        if name in spec.joints and model.actuator_forcelimited[a]:
            out[spec.joints.index(name)] = np.max(np.abs(model.actuator_forcerange[a]))
    return out


def joint_parameters(model, joints: Sequence[str]) -> dict[str, list[float]]:
    """Armature, damping and frictionloss of each named joint of a compiled ``MjModel``."""
    import mujoco

    dof = [
        int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)])
        for j in joints
    ]
    return {
        "armature": [float(model.dof_armature[d]) for d in dof],
        "damping": [float(model.dof_damping[d]) for d in dof],
        "frictionloss": [float(model.dof_frictionloss[d]) for d in dof],
    }


# --------------------------------------------------------------------------- the URDF


def _rotation(quat: np.ndarray) -> np.ndarray:
    import mujoco

    r = np.empty(9)
    mujoco.mju_quat2Mat(r, np.asarray(quat, dtype=float))
    return r.reshape(3, 3)


def _fmt(x: Sequence[float]) -> str:
    return " ".join(repr(float(v)) for v in x)


def write_urdf(
    model,
    path: str | os.PathLike[str],
    *,
    name: str,
    effort: Sequence[float],
    velocity: Sequence[float],
) -> Path:
    """Write the rigid-body model of a compiled ``MjModel`` as a URDF (frames as MuJoCo's).

    Every MuJoCo body becomes a link of the same name (the world body ``world``), joined to its
    parent by its hinge or slide joint (named as in the MJCF; its axis in the body frame, its
    range as the limits) or by a fixed joint. Inertias are written about the body's centre of
    mass in the body frame (MuJoCo's principal axes rotated back), so every ``<origin>`` of an
    inertial has rpy 0.

    Raises:
        ValueError: a body with more than one joint, a joint whose anchor is not the body origin
            or whose reference position is not 0, or a ball/free joint.
    """
    import mujoco
    import pinocchio as pin

    robot = ET.Element("robot", name=name)
    ET.SubElement(robot, "link", name="world")
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(model.nbody)]
    names[0] = "world"
    arm = 0
    for b in range(1, model.nbody):
        link = ET.SubElement(robot, "link", name=names[b])
        if model.body_mass[b] > 0:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "origin", xyz=_fmt(model.body_ipos[b]), rpy="0 0 0")
            ET.SubElement(inertial, "mass", value=repr(float(model.body_mass[b])))
            r = _rotation(model.body_iquat[b])
            inertia = r @ np.diag(model.body_inertia[b]) @ r.T
            ET.SubElement(
                inertial,
                "inertia",
                ixx=repr(float(inertia[0, 0])),
                ixy=repr(float(inertia[0, 1])),
                ixz=repr(float(inertia[0, 2])),
                iyy=repr(float(inertia[1, 1])),
                iyz=repr(float(inertia[1, 2])),
                izz=repr(float(inertia[2, 2])),
            )
        njnt = int(model.body_jntnum[b])
        if njnt > 1:
            raise ValueError(f"body {names[b]!r} has {njnt} joints; a URDF link has one")
        rpy = pin.rpy.matrixToRpy(_rotation(model.body_quat[b]))
        if njnt == 0:
            joint = ET.SubElement(robot, "joint", name=f"{names[b]}_fixed", type="fixed")
        else:
            j = int(model.body_jntadr[b])
            jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            kind = {
                int(mujoco.mjtJoint.mjJNT_HINGE): "revolute",
                int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic",
            }.get(int(model.jnt_type[j]))
            if kind is None:
                raise ValueError(f"joint {jname!r}: only hinge and slide joints have a URDF form")
            if np.any(model.jnt_pos[j] != 0) or model.qpos0[model.jnt_qposadr[j]] != 0:
                raise ValueError(f"joint {jname!r}: anchor off the body origin or ref != 0")
            limited = bool(model.jnt_limited[j])
            jtype = kind
            if not limited and jtype == "revolute":
                jtype = "continuous"
            joint = ET.SubElement(robot, "joint", name=jname, type=jtype)
        ET.SubElement(joint, "parent", link=names[model.body_parentid[b]])
        ET.SubElement(joint, "child", link=names[b])
        ET.SubElement(joint, "origin", xyz=_fmt(model.body_pos[b]), rpy=_fmt(rpy))
        if njnt == 1:
            ET.SubElement(joint, "axis", xyz=_fmt(model.jnt_axis[j]))
            limit = {"effort": repr(float(effort[arm])), "velocity": repr(float(velocity[arm]))}
            if model.jnt_limited[j]:
                limit |= {"lower": repr(float(model.jnt_range[j, 0]))}
                limit |= {"upper": repr(float(model.jnt_range[j, 1]))}
            ET.SubElement(joint, "limit", **limit)
            arm += 1
    ET.indent(robot)
    path = Path(path)
    path.write_text('<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n")
    return path


def check_urdf(model, urdf: str | os.PathLike[str], *, samples: int = 20, seed: int = 0) -> float:
    """Largest |Pinocchio RNEA on ``urdf`` − ``mj_inverse``| [N·m] over random states.

    ``mj_inverse`` runs on a copy of ``model`` with armature, damping and frictionloss zeroed, so
    both sides are the rigid body alone; joint positions are drawn inside the limits.
    """
    import copy

    import mujoco
    import pinocchio as pin

    rigid = copy.copy(model)
    rigid.dof_armature[:] = 0.0
    rigid.dof_damping[:] = 0.0
    rigid.dof_frictionloss[:] = 0.0
    rigid.jnt_limited[:] = 0  # no limit constraint from a random draw at a limit
    data = mujoco.MjData(rigid)
    pmodel = pin.buildModelFromUrdf(str(urdf))
    pdata = pmodel.createData()
    order = [
        pmodel.getJointId(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j))
        for j in range(model.njnt)
    ]
    idx = np.array([pmodel.joints[i].idx_v for i in order])
    rng = np.random.default_rng(seed)
    lo = np.where(model.jnt_limited, model.jnt_range[:, 0], -np.pi)
    hi = np.where(model.jnt_limited, model.jnt_range[:, 1], np.pi)
    worst = 0.0
    for _ in range(samples):
        q, v, a = rng.uniform(lo, hi), rng.normal(size=model.nv), rng.normal(size=model.nv)
        data.qpos[:], data.qvel[:], data.qacc[:] = q, v, a
        mujoco.mj_inverse(rigid, data)
        qp, vp, ap = np.empty(model.nv), np.empty(model.nv), np.empty(model.nv)
        qp[idx], vp[idx], ap[idx] = q, v, a
        tau = pin.rnea(pmodel, pdata, qp, vp, ap)[idx]
        worst = max(worst, float(np.max(np.abs(tau - data.qfrc_inverse))))
    return worst


# --------------------------------------------------------------------------- the motion


@dataclass(frozen=True)
class Multisine:
    """q(t) = centre + Σ_k a_k sin(k ω t) + b_k cos(k ω t) per joint, scaled into bounds.

    Random coefficients falling as 1/k, then scaled per joint so that |q − centre| stays within
    ``amplitude`` and |q̇| within ``speed`` (checked on a 1 ms grid over ``duration``).
    """

    centre: np.ndarray  # (n,)
    a: np.ndarray  # (H, n)
    b: np.ndarray  # (H, n)
    omega: float  # base frequency [rad/s]

    @classmethod
    def random(
        cls,
        spec: ArmSpec,
        duration: float,
        seed: int,
        *,
        base_hz: float = 0.1,
        harmonics: int = 6,
    ) -> Multisine:
        rng = np.random.default_rng(seed)
        n = len(spec.joints)
        k = np.arange(1, harmonics + 1)[:, None]
        a, b = rng.normal(size=(harmonics, n)) / k, rng.normal(size=(harmonics, n)) / k
        raw = cls(np.asarray(spec.centre, float), a, b, 2 * np.pi * base_hz)
        q, dq, _ = raw.at(np.arange(0.0, duration + 1e-3, 1e-3))
        span = np.max(np.abs(q - raw.centre), axis=0)
        speed = np.max(np.abs(dq), axis=0)
        scale = np.minimum(np.asarray(spec.amplitude) / span, np.asarray(spec.speed) / speed)
        return cls(raw.centre, a * scale, b * scale, raw.omega)

    def at(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ at times t: arrays (K, n) (or (n,) for a scalar t)."""
        t = np.asarray(t, dtype=float)
        w = self.omega * np.arange(1, self.a.shape[0] + 1)
        arg = np.multiply.outer(t, w)  # (..., H)
        s, c = np.sin(arg), np.cos(arg)
        q = self.centre + s @ self.a + c @ self.b
        dq = (c * w) @ self.a - (s * w) @ self.b
        ddq = -(s * w**2) @ self.a - (c * w**2) @ self.b
        return q, dq, ddq


# --------------------------------------------------------------------------- the simulation


@dataclass
class SimulatedLog:
    """One simulated log at the logging rate; (K, n) arrays, n = the arm joints.

    Attributes:
        t: sample times [s].
        q: encoder positions [rad] (what the log holds).
        tau: applied torque + noise [N·m] (what the log holds).
        q_true, dq_true, ddq_true: the integrator's state at t and the acceleration it applied
            over the next step ((v_{k+1} − v_k)/h).
        tau_true: the applied (noise-free) torque [N·m].
        friction: MuJoCo's frictionloss force on each joint over the next step [N·m].
        implicit_damping: τ − (M q̈ + c + armature q̈ + damping q̇ − friction) [N·m]: the
            damping the integrator applied at v_{k+1} instead of v_k (≈ damping·h·q̈).
        seconds: wall time of the simulation.
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    q_true: np.ndarray
    dq_true: np.ndarray
    ddq_true: np.ndarray
    tau_true: np.ndarray
    friction: np.ndarray
    implicit_damping: np.ndarray
    seconds: float = 0.0
    meta: dict[str, object] = field(default_factory=dict)


def simulate(
    model,
    spec: ArmSpec,
    trajectory: Multisine,
    duration: float,
    *,
    seed: int,
    decimation: int = 2,
    bits: int = ENCODER_BITS,
    torque_noise: float = TORQUE_NOISE,
) -> SimulatedLog:
    """Track ``trajectory`` with the PD + feed-forward law on ``model``; log every ``decimation``.

    The torque is recomputed at every MuJoCo step from the encoder position (quantised to
    ``2**bits`` counts per turn) and the velocity, and applied through ``qfrc_applied``. The
    state starts on the trajectory (q, q̇ at t = 0), so there is no start-up transient.

    Raises:
        RuntimeError: a constraint other than the joints' frictionloss became active (a joint
            limit), or the tracking error exceeded 0.05 rad.
    """
    import copy

    import mujoco

    start = time.perf_counter()
    h = float(model.opt.timestep)
    steps = round(duration / h)
    n = model.nv
    if n != len(spec.joints):
        raise ValueError(f"{spec.name}: the model has {n} dofs, not {len(spec.joints)}")
    # Feed-forward: mj_inverse on a friction-free copy (rigid body + armature + damping), plus a
    # smooth share of the friction, along the whole reference (one call per step).
    ff_model = copy.copy(model)
    ff_model.dof_frictionloss[:] = 0.0
    ff_model.jnt_limited[:] = 0
    ff_data = mujoco.MjData(ff_model)
    times = np.arange(steps) * h
    q_ref, dq_ref, ddq_ref = trajectory.at(times)
    fl = np.asarray(model.dof_frictionloss)
    tau_ff = np.empty((steps, n))
    for k in range(steps):
        ff_data.qpos[:], ff_data.qvel[:], ff_data.qacc[:] = q_ref[k], dq_ref[k], ddq_ref[k]
        mujoco.mj_inverse(ff_model, ff_data)
        tau_ff[k] = ff_data.qfrc_inverse
    tau_ff += FEEDFORWARD_FRICTION * fl * np.tanh(dq_ref / FEEDFORWARD_EPS)

    lsb = 2 * np.pi / 2**bits
    kp, kd = np.asarray(spec.kp), np.asarray(spec.kd)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q_ref[0], dq_ref[0]
    mujoco.mj_forward(model, data)
    qs, vs, acc, taus, fric = (np.empty((steps, n)) for _ in range(5))
    for k in range(steps):
        q = data.qpos.copy()
        v = data.qvel.copy()
        enc = np.round(q / lsb) * lsb
        tau = tau_ff[k] + kp * (q_ref[k] - enc) + kd * (dq_ref[k] - v)
        data.qfrc_applied[:] = tau
        mujoco.mj_step(model, data)
        qs[k], vs[k], taus[k] = q, v, tau
        acc[k] = (data.qvel - v) / h
        fric[k] = data.qfrc_constraint
        if k % 256 == 0 and np.any(
            data.efc_type[: data.nefc] != mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
        ):
            raise RuntimeError(
                f"{spec.name}: a constraint other than frictionloss at t = {k * h:.3f} s"
            )
    err = np.max(np.abs(qs - q_ref))
    if err > 0.05:
        raise RuntimeError(f"{spec.name}: tracking error {err:.3g} rad; the PD gains are too low")
    keep = slice(0, steps, decimation)
    rng = np.random.default_rng(seed + 10_000)
    tau_true = taus[keep]
    out = SimulatedLog(
        t=times[keep],
        q=np.round(qs[keep] / lsb) * lsb,
        tau=tau_true + rng.normal(0.0, torque_noise, tau_true.shape),
        q_true=qs[keep],
        dq_true=vs[keep],
        ddq_true=acc[keep],
        tau_true=tau_true,
        friction=fric[keep],
        implicit_damping=np.zeros_like(tau_true),
        meta={"tracking_error_rad": float(err)},
    )
    out.implicit_damping = tau_true - _smooth_model_torque(model, out) + out.friction
    out.seconds = time.perf_counter() - start
    return out


def _smooth_model_torque(model, log: SimulatedLog) -> np.ndarray:
    """mj_inverse without friction at the logged truth: M q̈ + c + armature q̈ + damping q̇."""
    import copy

    import mujoco

    m = copy.copy(model)
    m.dof_frictionloss[:] = 0.0
    m.jnt_limited[:] = 0
    d = mujoco.MjData(m)
    out = np.empty_like(log.tau_true)
    for k in range(log.t.size):
        d.qpos[:], d.qvel[:], d.qacc[:] = log.q_true[k], log.dq_true[k], log.ddq_true[k]
        mujoco.mj_inverse(m, d)
        out[k] = d.qfrc_inverse
    return out


def stick_slip_share(dq: np.ndarray, speed: float = STICK_SLIP_SPEED) -> np.ndarray:
    """Share of samples per joint with |q̇| < ``speed`` [rad/s] (where frictionloss sticks)."""
    return np.mean(np.abs(np.asarray(dq)) < speed, axis=0)


# --------------------------------------------------------------------------- a case on disk


@dataclass(frozen=True)
class Case:
    """The files of one robot's case (see :func:`make_case`) and its truth."""

    root: Path
    truth: dict

    @property
    def mjcf(self) -> Path:
        return self.root / "model.xml"

    @property
    def urdf(self) -> Path:
        """The true rigid-body model (no armature, friction)."""
        return self.root / "robot.urdf"

    @property
    def perturbed(self) -> Path:
        """The identification's input URDF (bodies perturbed)."""
        return self.root / "perturbed.urdf"

    @property
    def train(self) -> Path:
        return self.root / "train.csv"

    @property
    def held(self) -> Path:
        return self.root / "held.csv"

    @property
    def held_truth(self) -> Path:
        """The held-out log with its truth columns (dq_, ddq_, qtrue_, tautrue_)."""
        return self.root / "held_truth.csv"

    @property
    def joints(self) -> list[str]:
        return list(self.truth["joints"])


def effective_armature(model) -> np.ndarray:
    """The rotor inertia the integrator acts with, per dof [kg·m²].

    Euler (with its default implicit damping), ``implicit`` and ``implicitfast`` apply the
    damping at the end-of-step velocity v + h·q̈: τ = M q̈ + c + D(q̇ + h q̈) − f, so the
    sampled motion shows armature + h·damping. RK4 (and Euler with ``eulerdamp`` disabled)
    shows the armature itself.
    """
    import mujoco

    arm = np.asarray(model.dof_armature, float)
    explicit = model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 or (
        model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
        and model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    )
    return arm if explicit else arm + model.opt.timestep * np.asarray(model.dof_damping, float)


def _settings(
    spec: ArmSpec,
    duration: float,
    seed: int,
    timestep: float,
    decimation: int,
    integrator: str | None,
) -> dict:
    return {
        "robot": spec.name,
        "integrator": integrator or "menagerie",
        "duration": duration,
        "seed": seed,
        "timestep": timestep,
        "decimation": decimation,
        "encoder_bits": ENCODER_BITS,
        "torque_noise": TORQUE_NOISE,
        "arm": asdict(spec),
    }


def load_case(root: str | os.PathLike[str]) -> Case:
    """A case written by :func:`make_case` (reads ``truth.json``)."""
    root = Path(root)
    return Case(root, json.loads((root / "truth.json").read_text()))


def make_case(
    robot: str,
    root: str | os.PathLike[str],
    *,
    duration: float = 24.0,
    seed: int = 0,
    timestep: float = 5e-4,
    decimation: int = 2,
    menagerie: str | os.PathLike[str] | None = None,
    perturb_seed: int = 1,
    integrator: str | None = None,
) -> Case:
    """Write (or reuse, if written with the same settings) one robot's case under ``root``.

    Files: ``model.xml`` (the simulated MJCF), ``robot.urdf`` (its rigid body), ``perturbed.urdf``
    (the identification's input), ``train.csv`` (seed ``seed``), ``held.csv`` (seed ``seed + 1``),
    ``held_truth.csv`` (the held-out log with truth columns) and ``truth.json`` (settings, the
    MJCF's armature/damping/frictionloss per joint, the URDF check, stick–slip shares, the
    integrator's implicit-damping offset, timings).
    """
    import mujoco

    from dynid.logs import Log, write_log
    from dynid.model.parametrization import perturb_bodies
    from dynid.model.robot import load_robot
    from dynid.model.urdf_writer import write_identified_urdf

    spec = ARMS[robot]
    root = Path(root)
    settings = _settings(spec, duration, seed, timestep, decimation, integrator)
    if (root / "truth.json").is_file():
        case = load_case(root)
        if case.truth.get("settings") == json.loads(json.dumps(settings)):
            return case
    root.mkdir(parents=True, exist_ok=True)
    src = find_menagerie(menagerie)
    published = joint_parameters(menagerie_model(spec, src), spec.joints)
    xml = arm_mjcf(spec, src, timestep=timestep, integrator=integrator)
    (root / "model.xml").write_text(xml)
    model = mujoco.MjModel.from_xml_string(xml)
    effort = effort_limits(spec, src)
    write_urdf(
        model, root / "robot.urdf", name=spec.name, effort=effort, velocity=spec.velocity_limit
    )
    urdf_error = check_urdf(model, root / "robot.urdf")
    if urdf_error > 1e-9:
        raise RuntimeError(f"{spec.name}: URDF and mj_inverse differ by {urdf_error:.3g} N·m")
    true_robot = load_robot(root / "robot.urdf")
    if list(true_robot.joint_names) != list(spec.joints):
        raise RuntimeError(f"{spec.name}: URDF joints {true_robot.joint_names} != {spec.joints}")
    body = perturb_bodies(true_robot.model, seed=perturb_seed)
    out = root / "perturbed.urdf"
    out.unlink(missing_ok=True)
    write_identified_urdf(root / "robot.urdf", out, true_robot, body)

    logs, timings = {}, {}
    for label, s in (("train", seed), ("held", seed + 1)):
        traj = Multisine.random(spec, duration, s)
        sim = simulate(model, spec, traj, duration, seed=s, decimation=decimation)
        logs[label], timings[label] = sim, sim.seconds
        write_log(Log(sim.t, spec.joints, sim.q, sim.tau), root / f"{label}.csv")
    held = logs["held"]
    write_log(
        Log(
            held.t,
            spec.joints,
            held.q,
            held.tau,
            dq=held.dq_true,
            ddq=held.ddq_true,
            q_true=held.q_true,
            tau_true=held.tau_true,
        ),
        root / "held_truth.csv",
    )
    np.savez_compressed(
        root / "held_truth.npz",
        **{
            k: getattr(held, k)
            for k in (
                "t",
                "q",
                "tau",
                "q_true",
                "dq_true",
                "ddq_true",
                "tau_true",
                "friction",
                "implicit_damping",
            )
        },
    )
    mjcf = joint_parameters(model, spec.joints)
    truth = {
        "settings": settings,
        "joints": list(spec.joints),
        "menagerie": str(src),
        "menagerie_published": published,
        "mujoco_version": mujoco.__version__,
        "integrator": mujoco.mjtIntegrator(model.opt.integrator).name,
        "armature": mjcf["armature"],
        "damping": mjcf["damping"],
        "frictionloss": mjcf["frictionloss"],
        "effective_armature": effective_armature(model).tolist(),
        "effort_limit": effort.tolist(),
        "urdf_vs_mj_inverse": urdf_error,
        "stick_slip_share": {k: stick_slip_share(v.dq_true).tolist() for k, v in logs.items()},
        "torque_rms": {
            k: np.sqrt(np.mean(v.tau_true**2, axis=0)).tolist() for k, v in logs.items()
        },
        "torque_peak": {k: np.max(np.abs(v.tau_true), axis=0).tolist() for k, v in logs.items()},
        "friction_rms": {
            k: np.sqrt(np.mean(v.friction**2, axis=0)).tolist() for k, v in logs.items()
        },
        "implicit_damping_rms": {
            k: np.sqrt(np.mean(v.implicit_damping**2, axis=0)).tolist() for k, v in logs.items()
        },
        "tracking_error_rad": {k: v.meta["tracking_error_rad"] for k, v in logs.items()},
        "simulation_seconds": timings,
    }
    (root / "truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    return Case(root, truth)


def true_parameters(case: Case, *, effective_armature: bool = False) -> dict[str, float]:
    """The truth in dynid's parameter names (``StandardInertial`` with armature and friction).

    Bodies from the true URDF; ``<joint>.armature`` the MJCF's armature (or, with
    ``effective_armature``, the armature the integrator acts with: + h·damping, see
    ``truth.json``'s ``effective_armature``), ``<joint>.fv`` its damping, ``<joint>.fc`` its
    frictionloss.
    """
    from dynid.model.parametrization import StandardInertial
    from dynid.model.robot import load_robot

    robot = load_robot(case.urdf)
    param = StandardInertial(robot, armature=True, friction="viscous+coulomb")
    model = robot.model.copy()
    key = "effective_armature" if effective_armature else "armature"
    model.armature = np.asarray(case.truth[key], float)
    model.damping = np.asarray(case.truth["damping"], float)
    model.friction = np.asarray(case.truth["frictionloss"], float)
    return dict(zip(param.names, param.from_model(model).tolist(), strict=True))


def held_out_figures(
    case: Case,
    filter_spec: str,
    models: dict[str, dict[str, float]],
    *,
    log: str | os.PathLike[str] | None = None,
    speed: float = STICK_SLIP_SPEED,
) -> dict[str, dict]:
    """Held-out torque errors of parameter sets through dynid's own model and filter.

    Each model (a name → {dynid parameter name: value}; missing armature/friction entries are
    0, so a run without ``--armature``/``--friction`` is evaluated as it was identified) predicts
    the held-out log's torques at its samples filtered by ``filter_spec`` as ``dynid identify
    --validate`` filters them (edges trimmed, the default stride), with dynid's Coulomb model
    f_c·tanh(q̇/ε). Per model: ``relative_rms`` (joints pooled, as the report's
    ``validation_total.relative_rms``), ``nrmse`` per joint, and where the error comes from:
    ``stuck_share`` (samples with filtered |q̇| < ``speed``, per joint), ``stuck_residual_share``
    (share of the squared residual on them) and ``moving_relative_rms`` (the pooled error over
    the other samples only).
    """
    from dynid.identification import filter_logs, predict_many, resolve_filter
    from dynid.identification.samples import auto_stride, usable_segments
    from dynid.logs import prepare_logs, read_log
    from dynid.model.parametrization import StandardInertial
    from dynid.model.robot import load_robot

    robot = load_robot(case.urdf)
    held = prepare_logs([read_log(log or case.held)], robot)
    est = resolve_filter(filter_spec, held.dt)
    kept, _ = usable_segments(list(held), est)
    samples = filter_logs(kept, est, stride=auto_stride(est.with_dt(held.dt)))
    param = StandardInertial(robot, armature=True, friction="viscous+coulomb")
    thetas = [np.array([values.get(n, 0.0) for n in param.names]) for values in models.values()]
    preds = predict_many(robot, param, thetas, samples.q, samples.dq, samples.ddq)
    tau = samples.tau
    stuck = np.abs(samples.dq) < speed
    out = {}
    for name, pred in zip(models, preds, strict=True):
        res = tau - pred
        moving = ~stuck
        out[name] = {
            "filter": filter_spec,
            "n_samples": int(tau.shape[0]),
            "relative_rms": float(np.sqrt(np.sum(res**2) / np.sum(tau**2))),
            "nrmse": (np.sqrt(np.mean(res**2, axis=0) / np.mean(tau**2, axis=0))).tolist(),
            "stuck_share": np.mean(stuck, axis=0).tolist(),
            "stuck_residual_share": (
                np.sum(res**2 * stuck, axis=0) / np.sum(res**2, axis=0)
            ).tolist(),
            "moving_relative_rms": float(
                np.sqrt(np.sum(res**2 * moving) / np.sum(tau**2 * moving))
            ),
        }
    return out
