"""Robot models: a URDF (file or example-robot-data name) or an MJCF file loaded into Pinocchio.

MJCF files (MuJoCo XML, a ``<mujoco>`` root) are read by :mod:`dynid.model.mjcf_reader`. Only
fixed-base robots whose joints all have one position and one velocity (revolute, prismatic)
are supported: identification from joint logs needs one position and one torque per joint.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Union

import numpy as np
import pinocchio as pin
from example_robot_data import getModelPath
from example_robot_data.robots_loader import ROBOTS

from dynid.dynamics.rigid import forward_dynamics, inverse_dynamics
from dynid.dynamics.terms import TERM_TABLE, JointTerms
from dynid.exceptions import InputError, JointMismatchError, ModelError
from dynid.model import bundled as models
from dynid.model import extension as ext
from dynid.model.mjcf_reader import (
    MJCF_SUFFIXES,
    build_mjcf_geometry,
    build_mjcf_model,
    mjcf_by_root,
    read_mjcf,
    xml_root_name,
)
from dynid.model.urdf_reader import read_urdf

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from dynid.model.extension import StoredExtension

__all__ = ["JointValues", "Robot", "bundled_model_path", "load_robot", "robot_from_model"]

#: A per-joint quantity: a scalar (every joint), a sequence in joint order, or a mapping
#: joint name → value (see :meth:`Robot.joint_vector`).
JointValues = Union["ArrayLike", Mapping[str, float]]

BUNDLED_MODELS = ("arm4",)

#: Formats of the model files a :class:`Robot` comes from.
ModelFormat = Literal["urdf", "mjcf"]


def bundled_model_path(name: str = "arm4") -> Path:
    """Path of a URDF shipped with dynid (``"arm4"``: the paper's 4-joint manipulator)."""
    if name not in BUNDLED_MODELS:
        raise ModelError(f"unknown bundled model {name!r}; available: {', '.join(BUNDLED_MODELS)}")
    # The package directory itself (dynid installs as files, never zipped): importlib.resources
    # would cost the command line 14 ms of imports for the same path.
    return Path(models.__file__).with_name(f"{name}.urdf")


@dataclass
class Robot:
    """A fixed-base robot: the rigid bodies and each joint's terms, and what dynid needs of them.

    The model is the Pinocchio model (rigid bodies, kinematics, limits) plus the joint terms of
    :mod:`dynid.dynamics.terms` with their values (:attr:`terms`): :meth:`inverse_dynamics` and
    :meth:`forward_dynamics` apply every term. A term that a Pinocchio model has a field for
    (armature, viscous ``damping``, Coulomb ``friction``) is stored in that field; the others in
    :attr:`joint_terms`.

    Attributes:
        model: the Pinocchio model (mutable: parametrizations write into it in place).
        joint_names: names of the actuated joints, in Pinocchio's order (= q and τ columns).
        model_path: the model file the robot came from, if any (URDF or MJCF, see
            :attr:`source_format`).
        package_dirs: directories in which ``package://`` URIs of the URDF are resolved.
        locked: joints removed from the model, locked at the given positions [rad] / [m].
        source_format: format of :attr:`model_path`: ``"urdf"`` or ``"mjcf"``.
        joint_terms: the joint terms declared for the model with their values and settings
            (``None``: only those the Pinocchio model's fields hold); the values of the terms
            stored in a model field are read from the field (see :attr:`terms`).
        provenance: how the model was made, as its file's dynid extension says (``"filter"``:
            the derivative filter, ``"dynid"``: the version that wrote it; see
            :mod:`dynid.model.extension`); empty for other models.
    """

    model: pin.Model
    joint_names: tuple[str, ...]
    model_path: Path | None = None
    package_dirs: tuple[str, ...] = ()
    locked: dict[str, float] = field(default_factory=dict)
    source_format: ModelFormat = "urdf"
    joint_terms: JointTerms | None = None
    provenance: Mapping[str, str] = field(default_factory=dict)

    @property
    def terms(self) -> JointTerms:
        """Every joint term of the model, with its value.

        The declared :attr:`joint_terms`, their values for the terms stored in a Pinocchio
        model field taken from that field, and a field-stored term added to each joint whose
        field is non-zero.
        """
        fields = JointTerms.from_model(self.model, self.joint_names)
        declared = self.joint_terms
        if declared is None:
            return fields
        field_values = fields.value_of()
        values = declared.value_of()
        merged: dict[str, dict[str, float]] = {}
        for joint in self.joint_names:
            own = {
                t: v for t, v in values.get(joint, {}).items() if TERM_TABLE[t].pinocchio is None
            }
            stored = {
                t: field_values[joint].get(t, 0.0)
                for t, term in TERM_TABLE.items()
                if term.pinocchio is not None
                and (t in values.get(joint, {}) or t in field_values[joint])
            }
            merged[joint] = {**stored, **own}
        return JointTerms.from_values(
            self.joint_names,
            merged,
            eps=declared.eps,
            stribeck_velocity=declared.stribeck_velocity,
            prismatic=declared.prismatic,
        )

    def with_terms(self, terms: JointTerms) -> Robot:
        """A copy of the robot whose joint terms are ``terms`` (with values, for its joints).

        The Pinocchio model is copied and its armature, damping and friction fields set from
        ``terms`` (zero where a joint lacks the term).

        Raises:
            InputError: terms for other joints, or without values.
        """
        if tuple(terms.joints) != tuple(self.joint_names):
            raise InputError(
                f"joint terms for joints {', '.join(terms.joints)}; the robot has "
                f"{', '.join(self.joint_names)}"
            )
        values = terms.value_of()
        model = self.model.copy()
        for name, term in TERM_TABLE.items():
            if term.pinocchio is not None:
                column = [values[j].get(name, 0.0) for j in self.joint_names]
                setattr(model, term.pinocchio, np.asarray(column, dtype=float))
        return replace(self, model=model, joint_terms=terms)

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> np.ndarray:
        """Joint torques (n,) or (K, n) [N·m] of the whole model, every joint term included."""
        return inverse_dynamics(self.model, self.data, q, dq, ddq, terms=self.terms)

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """Joint accelerations (n,) or (K, n) [rad/s²] under the motor torques ``tau``."""
        return forward_dynamics(self.model, self.data, q, dq, tau, terms=self.terms)

    @property
    def nq(self) -> int:
        """Number of joints (positions = velocities)."""
        return int(self.model.nq)

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits (n,) [rad]."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits (n,) [rad]."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def velocity_limit(self) -> np.ndarray:
        """Velocity limits (n,) [rad/s]."""
        return np.array(self.model.velocityLimit, dtype=float)

    @property
    def effort_limit(self) -> np.ndarray:
        """Effort limits (n,) [N·m]."""
        return np.array(self.model.effortLimit, dtype=float)

    @cached_property
    def data(self) -> pin.Data:
        """A Pinocchio ``Data`` for :attr:`model` (shared scratch space; not thread-safe)."""
        return self.model.createData()

    @cached_property
    def visual_model(self) -> pin.GeometryModel:
        """Pinocchio ``GeometryModel`` of the model's visual elements (loaded on first use).

        For an MJCF model: the geoms that Pinocchio counts as visual (all but those of group
        > 2 that collide).
        """
        return self.geometry("visual")

    def geometry(self, kind: Literal["visual", "collision"]) -> pin.GeometryModel:
        """Pinocchio ``GeometryModel`` of the model file's visual or collision elements.

        Built from the model file (URDF meshes found through :attr:`package_dirs`), with the
        locked joints removed as from :attr:`model`.

        Raises:
            ModelError: the robot has no model file.
        """
        if self.model_path is None:
            raise ModelError(f"robot has no URDF file, so no {kind} geometry")
        gtype = pin.GeometryType.VISUAL if kind == "visual" else pin.GeometryType.COLLISION
        if self.source_format == "mjcf":
            doc = read_mjcf(self.model_path)
            full = build_mjcf_model(doc)
            geom = build_mjcf_geometry(doc, full, gtype)
        else:
            full = pin.buildModelFromUrdf(str(self.model_path))
            geom = pin.buildGeomFromUrdf(
                full, str(self.model_path), gtype, package_dirs=list(self.package_dirs)
            )
        if self.locked:
            ids = [full.getJointId(n) for n in self.locked]
            q0 = pin.neutral(full)
            for name, value in self.locked.items():
                q0[full.joints[full.getJointId(name)].idx_q] = value
            _, geom = pin.buildReducedModel(full, geom, ids, q0)
        return geom

    def joint_index(self, name: str) -> int:
        """Column of joint ``name`` in q and τ.

        Raises:
            ModelError: if the robot has no such joint.
        """
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ModelError(
                f"robot has no joint {name!r} (joints: {', '.join(self.joint_names)})", joint=name
            ) from None

    def joint_vector(
        self, value: JointValues, name: str, default: ArrayLike | None = None
    ) -> np.ndarray:
        """A per-joint quantity as a vector (n,) in the robot's joint order.

        Args:
            value: a scalar (every joint), a sequence in joint order, or a mapping joint → value
                (the joints it leaves out take ``default``).
            name: what the value is, for messages (``"kp"``).
            default: the values of the joints a mapping leaves out, scalar or (n,).

        Raises:
            JointMismatchError: a mapping naming a joint the robot does not have.
            InputError: a sequence of another length; a mapping that leaves joints out without a
                default.
        """
        n = self.nq
        if isinstance(value, Mapping):
            unknown = [j for j in value if j not in self.joint_names]
            if unknown:
                raise JointMismatchError(
                    f"{name}: robot has no joint {unknown[0]!r} "
                    f"(joints: {', '.join(self.joint_names)})",
                    joint=unknown[0],
                )
            missing = [j for j in self.joint_names if j not in value]
            if missing and default is None:
                raise InputError(f"{name}: no value for joints {', '.join(missing)}")
            out = np.empty(n) if default is None else np.array(np.broadcast_to(default, n), float)
            for joint, v in value.items():
                out[self.joint_names.index(joint)] = float(v)
            return out
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            return np.full(n, float(arr))
        if arr.shape != (n,):
            raise InputError(
                f"{name} has shape {arr.shape}; give a scalar, {n} values (one per joint, in the "
                f"order {', '.join(self.joint_names)}) or a mapping joint -> value"
            )
        return arr.copy()


def _erd_package_dirs(urdf: Path) -> tuple[str, ...]:
    # example-robot-data URDFs use package://example-robot-data/robots/<name>_description/...: the
    # package root is two levels above the "robots" folder (as its own loaders pass it).
    return tuple(str(p.parent.parent) for p in urdf.parents if p.name == "robots")[:1]


def load_robot(
    source: str | os.PathLike[str],
    *,
    lock: dict[str, float] | None = None,
    package_dirs: tuple[str, ...] = (),
    extensions: bool = True,
) -> Robot:
    """Load a fixed-base robot: a URDF or MJCF file, a bundled model, an example-robot-data name.

    Args:
        source: a path to a URDF file or an MJCF file (MuJoCo XML: told by its ``<mujoco>``
            root, see :mod:`dynid.model.mjcf_reader`); ``"arm4"`` (bundled); or an
            example-robot-data name such as ``"ur5"`` or ``"panda"``.
        lock: joints to remove from the model, locked at the given positions [rad] (e.g. gripper
            fingers that the log does not contain). Terms the file gives them are ignored.
        package_dirs: extra directories for resolving ``package://`` URIs.
        extensions: read the full model of a file with a dynid extension (its joint terms,
            settings, inertials and :attr:`Robot.provenance`, see :mod:`dynid.model.extension`);
            ``False``: what a standard consumer reads (rigid bodies, ``<dynamics>`` or
            ``armature``/``damping``/``frictionloss``).

    Raises:
        ModelError: missing or malformed file, unknown name, floating base, joints with nq != nv,
            MJCF constructs that dynid does not support (:mod:`dynid.model.mjcf_reader`), a
            malformed or unknown dynid extension (with ``extensions``).
    """
    text = os.fspath(source)
    path = Path(text)
    if text in BUNDLED_MODELS:
        path = bundled_model_path(text)
    elif not path.suffix and not path.exists():
        path = _erd_urdf(text)
    if not path.is_file():
        kind = "MJCF" if path.suffix.lower() in MJCF_SUFFIXES else "URDF"
        raise ModelError(f"{path}: no such {kind} file", file=str(path))
    root = xml_root_name(path)
    if root not in (None, "robot", "mujoco"):
        raise ModelError(
            f"{path}: not a URDF or MJCF model (root element is <{root}>, not <robot> or <mujoco>)",
            file=str(path),
        )
    if mjcf_by_root(path, root):
        return _load_mjcf(path, lock, extensions)
    # urdfdom prints multi-line complaints to stderr before failing: check the XML quietly first.
    doc = read_urdf(path)
    stored = ext.parse_urdf_extension(doc) if extensions else None
    try:
        if stored is not None and stored.inertials:
            model = ext.full_urdf_model(doc, stored)
        else:
            model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as err:
        if isinstance(err, ModelError):
            raise
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ModelError(f"{path}: not a valid URDF ({first})", file=str(path)) from err
    dirs = (*package_dirs, *_erd_package_dirs(path), str(path.parent.resolve()))
    robot = robot_from_model(model, lock=lock, model_path=path, package_dirs=dirs)
    return robot if stored is None else _extended(robot, stored, model)


def _extended(robot: Robot, stored: StoredExtension, model: pin.Model) -> Robot:
    """The robot with the full model's joint terms, settings and provenance of ``stored``."""
    model_joints = [str(model.names[j]) for j in range(1, model.njoints)]
    terms = stored.joint_terms(robot.joint_names, model_joints, robot.terms.value_of())
    # Units only; Pinocchio's 1-DoF prismatic joints are JointModelP{X,Y,Z} and
    # JointModelPrismaticUnaligned (as in dynid.model.parametrization).
    joints = robot.model.joints
    prismatic = tuple(
        str(joints[j].shortname()).startswith("JointModelP") for j in range(1, len(joints))
    )
    terms = replace(terms, prismatic=prismatic)
    return replace(robot.with_terms(terms), provenance=dict(stored.provenance))


def _load_mjcf(path: Path, lock: Mapping[str, float] | None, extensions: bool) -> Robot:
    doc = read_mjcf(path)
    stored = ext.parse_mjcf_extension(doc) if extensions else None
    variant = ext.full_mjcf_tree(doc, stored) if stored is not None else None
    model = build_mjcf_model(doc, variant)
    robot = robot_from_model(
        model,
        lock=lock,
        model_path=path,
        package_dirs=(str(path.parent.resolve()),),
        source_format="mjcf",
    )
    return robot if stored is None else _extended(robot, stored, model)


def _erd_urdf(name: str) -> Path:
    """URDF path of an example-robot-data robot, without building its model."""
    loader = ROBOTS.get(name)
    if loader is None or not loader.urdf_filename:
        raise ModelError(
            f"{name}: no such file, and not an example-robot-data robot with a URDF "
            "(try one of: ur5, ur10, panda, z1, xarm7, double_pendulum)"
        )
    if loader.free_flyer:
        raise ModelError(
            f"{name}: example-robot-data loads it with a floating base; dynid supports fixed-base "
            "robots only (pass its URDF file to treat the base as fixed)"
        )
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    return Path(getModelPath(sub)) / sub


def robot_from_model(
    model: pin.Model,
    *,
    lock: Mapping[str, float] | None = None,
    model_path: Path | None = None,
    package_dirs: tuple[str, ...] = (),
    source_format: ModelFormat = "urdf",
) -> Robot:
    """A :class:`Robot` of a Pinocchio model, with joints ``lock`` removed (locked at the values).

    Args:
        model: a fixed-base model whose joints all have nq = nv = 1 (not modified).
        lock: joints to remove, locked at the given positions [rad] / [m].
        model_path: the model file (URDF or MJCF) the model was built from, if any (named in
            messages).
        package_dirs: directories in which ``package://`` URIs of the URDF are resolved.
        source_format: the format of ``model_path``, ``"urdf"`` or ``"mjcf"``.

    Raises:
        ModelError: a floating base or a joint with nq != 1 or nv != 1; unknown joints to lock.
    """
    lock = dict(lock or {})
    path = model_path
    where = f"{path}: " if path else ""
    names = [model.names[i] for i in range(1, model.njoints)]
    for i in range(1, model.njoints):
        joint = model.joints[i]
        if joint.nq != joint.nv or joint.nv != 1:
            kind = joint.shortname()
            hint = "a floating base" if "FreeFlyer" in kind else f"a {kind} joint"
            raise ModelError(
                f"{where}joint {model.names[i]!r} is {hint} (nq={joint.nq}, nv={joint.nv}); dynid "
                "supports fixed-base robots with 1-DoF joints only",
                file=str(path) if path else None,
                joint=model.names[i],
            )
    unknown = [n for n in lock if n not in names]
    if unknown:
        raise ModelError(
            f"{where}cannot lock unknown joints {', '.join(unknown)} (joints: {', '.join(names)})",
            file=str(path) if path else None,
            joint=unknown[0],
        )
    if lock:
        q0 = pin.neutral(model)
        for name, value in lock.items():
            q0[model.joints[model.getJointId(name)].idx_q] = float(value)
        model = pin.buildReducedModel(model, [model.getJointId(n) for n in lock], q0)
        names = [model.names[i] for i in range(1, model.njoints)]
    return Robot(
        model=model,
        joint_names=tuple(names),
        model_path=path,
        package_dirs=package_dirs,
        locked=dict(lock),
        source_format=source_format,
    )
