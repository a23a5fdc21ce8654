r"""The robot without its payload: the known rigid bodies and joint terms, held fixed.

A payload is identified against a robot whose model is known (identified before, without the
load): its torque along a motion is

.. math:: \tau_{robot} = Y(q, \dot q, \ddot q)\,\pi_{robot} + C(\dot q, \ddot q)\,\theta_{joint},

the rigid bodies :math:`\pi_{robot}` of the model file and the joint terms
:math:`\theta_{joint}` of :class:`dynid.dynamics.terms.JointTerms` (armature, friction, offsets,
...). The model file holds the rigid bodies, and ``<dynamics damping friction>`` of a URDF (or an
MJCF's armature and damping) hold some joint terms; the others (torque offsets, direction- and
load-dependent friction, Stribeck, a URDF's armature) exist only in the JSON report of ``dynid
identify --report``, whose ``parameters`` list names them ``"<joint>.<suffix>"``
(:data:`dynid.dynamics.terms.SUFFIX`). :func:`known_robot` reads both; a term the report gives
overrides the model file's value of the same term.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from dynid.dynamics.terms import SUFFIX, JointTerms
from dynid.exceptions import InputError, JointMismatchError
from dynid.model.parametrization import StandardInertial

if TYPE_CHECKING:
    from dynid.model.robot import Robot

__all__ = ["KnownRobot", "known_robot"]

#: The report's rigid bodies may differ from the model file's by this much (relative to each
#: body's largest parameter) before :func:`known_robot` warns: the file's numbers are rounded.
SAME_BODY = 1e-6


@dataclass(frozen=True)
class KnownRobot:
    """The robot's model without the payload, held fixed while the payload is identified.

    Attributes:
        rigid: standard parameters of every body (10 per body, ``toDynamicParameters`` order,
            about each joint frame's origin) [kg, kg·m, kg·m²], from the model file.
        terms: the joint terms that have a value (load terms referenced to ``rigid``).
        values: their values, in the column order of ``terms``.
        sources: per joint term, where its value comes from (``"model"`` or ``"report"``), in
            the column order of ``terms``.
        report: the robot report read, if any.
        warnings: caveats about the report (e.g. it belongs to another model).
    """

    rigid: np.ndarray
    terms: JointTerms
    values: np.ndarray
    sources: tuple[str, ...]
    report: str | None = None
    warnings: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the joint terms, ``"<joint>.<suffix>"``, in column order."""
        return self.terms.names

    def describe(self) -> dict[str, dict[str, object]]:
        """JSON-able: every joint term kept, its value and where it comes from."""
        return {
            name: {"value": float(v), "unit": unit, "from": src}
            for name, v, unit, src in zip(
                self.names, self.values, self.terms.units, self.sources, strict=True
            )
        }

    def joint_torque(
        self, dq: np.ndarray, ddq: np.ndarray, load: np.ndarray | None = None
    ) -> np.ndarray:
        """Torque of the joint terms (K, n) [N·m] along q̇, q̈ (K, n).

        Args:
            dq: joint velocities (K, n) [rad/s].
            ddq: joint accelerations (K, n) [rad/s²].
            load: the rigid-body torque (K, n) [N·m] the load-dependent friction terms scale
                with (robot and payload); needed only if the terms have them.
        """
        if self.terms.width == 0:
            return np.zeros_like(dq)
        terms, rigid = self.terms, None
        if terms.needs_load:
            if load is None:
                raise ValueError("the load-dependent friction terms need the rigid-body torque")
            # JointTerms.columns forms the load as rigid @ reference: a single column, weight 1.
            terms = terms.with_load_reference(np.ones(1))
            rigid = np.asarray(load, dtype=float)[:, :, None]
        return terms.columns(dq, ddq, rigid=rigid) @ self.values


def _read_report(path: Path) -> Mapping[str, object]:
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{source}: no such robot report", file=source) from None
    except UnicodeDecodeError:
        raise InputError(
            f"{source}: not a JSON report (not UTF-8 text); give the file `dynid identify "
            "--report` wrote",
            file=source,
        ) from None
    except OSError as err:
        raise InputError(
            f"{source}: cannot read the robot report ({err.strerror})", file=source
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(
            f"{source}: not a JSON report (line {err.lineno}: {err.msg}); give the file "
            "`dynid identify --report` wrote",
            file=source,
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("parameters"), list):
        raise InputError(
            f"{source}: not a dynid identify report (no 'parameters' list); give the file "
            "`dynid identify --report` wrote",
            file=source,
        )
    return data


def _report_values(
    data: Mapping[str, object], robot: Robot, source: str
) -> tuple[dict[tuple[int, str], float], dict[str, float]]:
    """The report's joint terms {(joint index, term): value} and its other values by name."""
    joints = tuple(robot.joint_names)
    described = data.get("robot")
    if isinstance(described, dict) and isinstance(described.get("joints"), list):
        theirs = [str(j) for j in described["joints"]]
        if set(theirs) != set(joints):
            raise JointMismatchError(
                f"{source}: the report is of a robot with joints {', '.join(theirs)}, not this "
                f"model's {', '.join(joints)}; give the report of this robot's identification",
                file=source,
            )
    term_of = {suffix: term for term, suffix in SUFFIX.items()}
    terms: dict[tuple[int, str], float] = {}
    others: dict[str, float] = {}
    # JSON data: a list in a report read from a file (_read_report checks); a mapping given as
    # such is iterated as it comes.
    parameters = cast("Iterable[object]", data["parameters"])
    for k, entry in enumerate(parameters):
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise InputError(f"{source}: parameters[{k}] has no name", file=source, row=k)
        name, value = entry["name"], entry.get("value")
        if value is None:
            continue  # not finite when written (NaN)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise InputError(
                f"{source}: parameter {name} has the value {value!r}, not a number", file=source
            ) from None
        joint, _, suffix = name.rpartition(".")
        if joint in joints and suffix in term_of:
            terms[(joints.index(joint), term_of[suffix])] = number
        else:
            others[name] = number
    return terms, others


def _body_mismatch(robot: Robot, rigid: np.ndarray, others: Mapping[str, float]) -> str | None:
    """The largest difference of the report's rigid bodies from the model's, if significant."""
    names = StandardInertial(robot).names[: rigid.size]
    worst: tuple[float, str, float, float] | None = None
    for b in range(rigid.size // 10):
        block = rigid[10 * b : 10 * b + 10]
        scale = max(float(np.max(np.abs(block))), 1e-12)
        for i in range(10):
            name = names[10 * b + i]
            if name not in others:
                continue
            gap = abs(others[name] - block[i]) / scale
            if worst is None or gap > worst[0]:
                worst = (gap, name, others[name], float(block[i]))
    if worst is None or worst[0] <= SAME_BODY:
        return None
    _, name, theirs, ours = worst
    return (
        f"its rigid bodies are not the model's (e.g. {name} {theirs:.6g} in the report, "
        f"{ours:.6g} in the model): is it the report of the identification that wrote this "
        "model? Its joint terms are used all the same"
    )


def known_robot(
    robot: Robot, report: str | os.PathLike[str] | Mapping[str, object] | None = None
) -> KnownRobot:
    """The robot's rigid bodies and joint terms, from its model and optionally a report.

    Args:
        robot: the robot without the payload: its rigid bodies and its joint terms
            (:attr:`Robot.terms <dynid.model.robot.Robot.terms>`, every one a dynid model file
            holds).
        report: the JSON report of ``dynid identify --report`` (a path, or its parsed content):
            every ``"<joint>.<suffix>"`` parameter in it is a joint term (overriding the model's
            value of the same term).

    Raises:
        InputError: an unreadable report, or one that is not a dynid identify report.
        JointMismatchError: a report of a robot with other joints.
    """
    model = robot.model
    rigid = np.concatenate(
        [np.asarray(model.inertias[j].toDynamicParameters()) for j in range(1, model.njoints)]
    )
    joints = tuple(robot.joint_names)
    values: dict[tuple[int, str], float] = {}
    origin: dict[tuple[int, str], str] = {}
    # Every joint term of the model (dynid's model files carry all the identified ones).
    for joint, terms_of in robot.terms.value_of().items():
        for term, value in terms_of.items():
            if value != 0.0:
                values[(joints.index(joint), term)] = value
                origin[(joints.index(joint), term)] = "model"
    source = None
    warnings: list[str] = []
    if report is not None:
        if isinstance(report, Mapping):
            data, source = report, "robot report"
        else:
            source = os.fspath(report)
            data = _read_report(Path(source))
        given, others = _report_values(data, robot, source)
        for key, value in given.items():
            values[key] = value
            origin[key] = "report"
        mismatch = _body_mismatch(robot, rigid, others)
        if mismatch is not None:
            warnings.append(f"{source}: {mismatch}")
    per_joint: dict[str, list[str]] = {j: [] for j in joints}
    for j, term in values:
        per_joint[joints[j]].append(term)
    # Pinocchio's 1-DoF prismatic joints: JointModelPX/PY/PZ, JointModelPrismaticUnaligned.
    prismatic = tuple(
        str(model.joints[i].shortname()).startswith("JointModelP") for i in range(1, model.njoints)
    )
    terms = JointTerms.per_joint(joints, per_joint, prismatic=prismatic)
    if terms.needs_load:
        terms = terms.with_load_reference(rigid)
    order = terms.columns_of
    return KnownRobot(
        rigid=rigid,
        terms=terms,
        values=np.array([values[key] for key in order], dtype=float),
        sources=tuple(origin[key] for key in order),
        report=source,
        warnings=tuple(warnings),
    )


def term_table(known: KnownRobot) -> Sequence[str]:
    """One short line per joint with terms: ``"<joint>: viscous 0.5, coulomb 1.2"``."""
    lines = []
    by_joint: dict[int, list[str]] = {}
    for (j, term), value in zip(known.terms.columns_of, known.values, strict=True):
        by_joint.setdefault(j, []).append(f"{term} {value:.4g}")
    for j in sorted(by_joint):
        lines.append(f"{known.terms.joints[j]}: {', '.join(by_joint[j])}")
    return lines
