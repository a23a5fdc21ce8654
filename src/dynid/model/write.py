"""Write an identified model in the format of its input: URDF or MJCF.

:func:`write_identified_model` dispatches on the content of the input file (an MJCF file has a
``<mujoco>`` root, see :func:`dynid.model.mjcf_reader.is_mjcf`):

* URDF → :func:`dynid.model.urdf_writer.write_identified_urdf`: viscous and Coulomb friction go to
  ``<dynamics damping friction>``; a URDF has no field for the armature (rotor inertia), so an
  armature given is not written and a note says so;
* MJCF → :func:`dynid.model.mjcf_writer.write_identified_mjcf`: viscous friction to ``damping``,
  Coulomb friction to ``frictionloss``, armature to ``armature``.

Given the full model (a :class:`~dynid.model.extension.ModelExtension`), both also write it as
dynid's extension of the format (:mod:`dynid.model.extension`), which standard consumers ignore
and :func:`dynid.load_robot` reads.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from dynid.exceptions import InputError
from dynid.model.mjcf_reader import is_mjcf
from dynid.model.mjcf_writer import write_identified_mjcf
from dynid.model.robot import Robot
from dynid.model.urdf_writer import write_identified_urdf

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from dynid.model.extension import ModelExtension
    from dynid.model.mjcf_writer import JointParameter

__all__ = ["WrittenModel", "model_format", "write_identified_model"]


@dataclass(frozen=True)
class WrittenModel:
    """What :func:`write_identified_model` wrote.

    Attributes:
        path: the file written.
        format: ``"urdf"`` or ``"mjcf"`` (that of the input).
        notes: what could not be written (e.g. the armature into a URDF), one line each.
    """

    path: Path
    format: Literal["urdf", "mjcf"]
    notes: tuple[str, ...] = ()


def model_format(path: str | os.PathLike[str]) -> Literal["urdf", "mjcf"]:
    """``"mjcf"`` for an MJCF file (a ``<mujoco>`` root), else ``"urdf"``."""
    return "mjcf" if is_mjcf(path) else "urdf"


def _given(values: JointParameter | None) -> bool:
    """Whether a per-joint value has anything to write (not None, not all NaN or None)."""
    if values is None:
        return False
    if isinstance(values, Mapping):
        return any(v is not None for v in values.values())
    arr = np.asarray(values, dtype=float)
    return bool(np.any(~np.isnan(arr)))


def _pairs(
    robot: Robot, viscous: JointParameter | None, coulomb: JointParameter | None
) -> np.ndarray | None:
    """(n, 2) table of (viscous, Coulomb) for the URDF writer (NaN: leave as it is)."""
    if not _given(viscous) and not _given(coulomb):
        return None
    table = np.full((robot.nq, 2), np.nan)
    for col, values in enumerate((viscous, coulomb)):
        if values is None:
            continue
        if isinstance(values, Mapping):
            clean = {k: (np.nan if v is None else v) for k, v in values.items()}
            table[:, col] = robot.joint_vector(clean, ("viscous", "coulomb")[col], np.nan)
        else:
            table[:, col] = robot.joint_vector(values, ("viscous", "coulomb")[col])
    return table


def write_identified_model(
    model_in: str | os.PathLike[str] | None,
    out: str | os.PathLike[str],
    robot: Robot,
    body_params: ArrayLike,
    *,
    armature: JointParameter | None = None,
    viscous: JointParameter | None = None,
    coulomb: JointParameter | None = None,
    fixed_links: Literal["merge", "keep"] = "merge",
    protect: Sequence[str | os.PathLike[str]] = (),
    extension: ModelExtension | None = None,
) -> WrittenModel:
    """Write a copy of ``model_in`` (URDF or MJCF) carrying the identified parameters.

    Args:
        model_in: the model file the robot was loaded from (default: ``robot.model_path``).
        out: the file to write (atomically), in the input's format whatever its suffix.
        robot: the :class:`dynid.Robot` identified.
        body_params: identified standard parameters (nbodies, 10) about the joint frames, rows in
            ``robot.joint_names`` order, columns as ``Inertia.toDynamicParameters()``; a row of
            NaN leaves that body as it is.
        armature: rotor inertia per joint [kg·m²]: an array (n,) (NaN: leave as it is) or a
            mapping joint → value. MJCF only (a note for a URDF).
        viscous: viscous friction per joint [N·m·s/rad], given the same way.
        coulomb: Coulomb friction per joint [N·m], given the same way.
        fixed_links: what becomes of the links fixed (URDF) or bodies welded (MJCF) to an
            identified one: ``"merge"`` (the whole body on the moving link) or ``"keep"``
            (subtracted; see the two writers).
        protect: other input files (the logs) that ``out`` must not overwrite.
        extension: the full model (every joint term, ε, the Stribeck velocity, its own bodies
            where they differ from ``body_params``, provenance), written beside the standard
            part as dynid's extension of the format; an input's own extension is replaced.
            ``None``: the standard part only (an input's extension is dropped).

    Returns:
        The path written, the format and what was not written.

    Raises:
        ModelError: see :func:`dynid.model.urdf_writer.write_identified_urdf` and
            :func:`dynid.model.mjcf_writer.write_identified_mjcf`.
        InputError: ``out`` equal to an input; wrong shapes; bad values; no input file.
    """
    if model_in is None:
        if robot.model_path is None:
            raise InputError(f"{out}: the robot was not loaded from a model file; pass model_in")
        model_in = robot.model_path
    if model_format(model_in) == "mjcf":
        path = write_identified_mjcf(
            model_in,
            out,
            robot,
            body_params,
            armature=armature,
            damping=viscous,
            frictionloss=coulomb,
            welded=fixed_links,
            protect=protect,
            extension=extension,
        )
        return WrittenModel(path, "mjcf")

    path = write_identified_urdf(
        model_in,
        out,
        robot,
        body_params,
        friction=_pairs(robot, viscous, coulomb),
        fixed_links=fixed_links,
        protect=protect,
        extension=extension,
    )
    notes: tuple[str, ...] = ()
    if _given(armature) and extension is None:
        notes = ("armature identified but not written: a URDF has no field for rotor inertia",)
    return WrittenModel(path, "urdf", notes)
