r"""Drive gains identified from the same robot with and without a payload of known mass.

A joint without a torque sensor measures its motor current :math:`i_j` [A]; the joint torque is
:math:`K_j i_j` with an unknown drive gain :math:`K_j` [N·m/A]. Along a motion,

.. math:: i_j = \frac{1}{K_j}\left(Y_j\,\beta + F_j\,\varphi\right),

with the rigid-body base regressor :math:`Y_j` and parameters :math:`\beta`, and the joint terms
:math:`F_j\varphi` (viscous and Coulomb friction, offset, ...:
:class:`dynid.dynamics.terms.JointTerms`). The equation is homogeneous in :math:`(\beta, \varphi,
K)`: currents alone leave the scale free. A payload of known mass :math:`m` fixed to a link breaks
it (Gautier & Briot's method, also used by the UR10e data's authors): with the payload's standard
parameters :math:`\pi_L` (10, about the link frame), which Pinocchio would merge into the body of
the link's joint, :math:`\pi_J = A\,\pi_L` in that joint's frame (:func:`payload_transform`), the
loaded motions give

.. math:: i_j = u_j\left(Y_j\beta + F_j\varphi + Y^{b}_j A_u\,\pi_u + m\,Y^{b}_j A e_m\right),
   \qquad u_j = 1/K_j,

where :math:`Y^b_j` are the regressor columns of that body, :math:`\pi_u` the payload's unknown
parameters (first moment and inertia; inertia only when its centre of mass is known) and
:math:`e_m` the mass (with a known centre of mass, the first moment :math:`m c` too). The known
term fixes the scale joint by joint.

Two estimates are made from the same filtered samples (the positions through the derivative
filter, the currents through its output 0, as in :mod:`dynid.identification.samples`):

* **per joint** (linear least squares): each joint's currents on their own, with their own copy
  of the parameters scaled by :math:`u_j` — the coefficient of the known-mass column is
  :math:`u_j`. It needs the payload to change that joint's torque in a way no unknown parameter
  can mimic.
* **joint** (default; nonlinear least squares by variable projection over :math:`u`): every
  joint's currents share one :math:`\beta, \varphi, \pi_u`, weighted by the inverse of each
  joint's residual level from the per-joint fit. The shared parameters also tie the joints' gains
  to each other, which can determine a gain the payload alone does not (a wrist whose torque the
  payload barely changes), only as well as the data excite those shared parameters.

The residual is an error in the measured currents, so noise in the currents does not bias the
gains (which it does when the current is a regressor column, as in the equation-error least
squares of the authors' code). Standard deviations come from the covariance of the least-squares
problem (:math:`\sigma_K = \sigma_u / u^2`, delta method); they assume white residuals, so on
real data, where the model error dominates, they are lower bounds. A gain whose relative standard
deviation exceeds :data:`POOR` is reported as poorly determined, one above :data:`UNDETERMINED`
as not determined; the variances are inflated by the residuals' lag-1 correlation
(:mod:`dynid.identification.correlation`).

Limits: friction is modelled by the joint terms (a smooth Coulomb sign); a joint that mostly
sticks (its velocity within a few ε of zero, as a wrist with heavy friction under a weak
controller) is not described by them, and its gain is then biased whatever its standard
deviation says (seen in simulation: 20 % on such a wrist).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
import pinocchio as pin
import scipy.linalg
import scipy.optimize

from dynid._util.threads import serial_blas
from dynid.dynamics.terms import DRIVE_GAIN_TERMS, JointTerms
from dynid.exceptions import IdentificationError, InputError, LogFormatError, ModelError
from dynid.filters.base import DerivativeFilter
from dynid.filters.regression import RegressionFilter
from dynid.identification.autofilter import PILOT_SECONDS, smallest_half_width
from dynid.identification.base import base_parameters, structural_regressor
from dynid.identification.correlation import inflation, lag1_correlation
from dynid.identification.engine import resolve_filter
from dynid.identification.regressor import joint_torque_regressor
from dynid.identification.samples import Samples, auto_stride, filter_logs, usable_segments
from dynid.identification.structure import LinearStructure
from dynid.logs.base import Log
from dynid.logs.io import LogItem, as_log, log_items
from dynid.logs.options import LogOptions, ReaderOptions
from dynid.logs.prepare import PreparedLogs, prepare_logs
from dynid.model.parametrization import StandardInertial

if TYPE_CHECKING:
    from collections.abc import Mapping

    import pinocchio as pin

    from dynid.model.robot import Robot

__all__ = [
    "DEFAULT_TERMS",
    "POOR",
    "UNDETERMINED",
    "DriveGains",
    "identify_drive_gains",
    "payload_transform",
]

#: Joint terms of every joint by default: real currents carry friction and an offset.
DEFAULT_TERMS = DRIVE_GAIN_TERMS
#: Relative standard deviation above which a gain is reported as poorly determined.
POOR = 0.02
#: ... and above which it is reported as not determined at all.
UNDETERMINED = 0.5
#: Samples kept (after filtering and decimation) per group of logs (unloaded, loaded).
MAX_SAMPLES = 20_000
#: Parameters of the payload in ``Inertia.toDynamicParameters()`` order, about its link frame.
PAYLOAD_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: A column whose part outside the span of the others is below this share of its norm (random
#: motions) is structurally dependent on them.
_DEPENDENT = 1e-7

Solve = Literal["joint", "per_joint"]
Status = Literal["ok", "poor", "undetermined"]


@dataclass(frozen=True)
class DriveGains:
    """Drive gains identified with a payload of known mass, with their standard deviations.

    Attributes:
        names: the joints, in the robot's order.
        gains: the drive gains K (n,) [N·m/A] (the factor from the logged signal to the joint
            torque); NaN where the data do not determine it.
        std: their standard deviations (n,) [N·m/A] (inf where not determined).
        status: per joint ``"ok"``, ``"poor"`` (relative std above :data:`POOR`) or
            ``"undetermined"`` (above :data:`UNDETERMINED`, or no information).
        method: how the gains were estimated, in words.
        residuals: RMS of each joint's current residual (n,) [A] (the logged signal's unit).
        signal_rms: RMS of each joint's filtered current (n,) [A].
        per_joint: the per-joint estimate of every gain (n,) [N·m/A] (NaN where the payload does
            not determine it on its own), a cross-check of the joint estimate.
        per_joint_std: its standard deviations (n,).
        payload_mass: the known payload mass [kg].
        payload_link: the link the payload is fixed to.
        payload: the payload's estimated parameters, name → value (about the link frame; only
            the combinations the data determine, [kg·m], [kg·m²]).
        signal: what the logs carried: ``"current"`` [A], or ``"torque"`` (torques in unknown
            units: the gains are then the factors that correct them).
        filter: the derivative filter used.
        n_samples: samples used per group: (unloaded, loaded).
        notes: remarks (poorly determined gains, dropped segments, the logs' notes).
    """

    names: tuple[str, ...]
    gains: np.ndarray
    std: np.ndarray
    status: tuple[Status, ...]
    method: str
    residuals: np.ndarray
    signal_rms: np.ndarray
    per_joint: np.ndarray
    per_joint_std: np.ndarray
    payload_mass: float
    payload_link: str
    payload: dict[str, float] = field(default_factory=dict)
    signal: str = "current"
    filter: str = ""
    n_samples: tuple[int, int] = (0, 0)
    notes: tuple[str, ...] = ()

    @property
    def relative_std(self) -> np.ndarray:
        """σ_K / K per joint (a fraction, not %)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.abs(self.std / self.gains)

    @property
    def determined(self) -> dict[str, float]:
        """Joint → gain, for the joints whose gain the data determine (status not undetermined).

        This is what ``drive_gains=`` of :func:`dynid.logs.prepare_logs` takes.
        """
        return {
            n: float(k)
            for n, k, s in zip(self.names, self.gains, self.status, strict=True)
            if s != "undetermined"
        }

    def to_dict(self) -> dict[str, object]:
        """JSON-able summary."""

        def num(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {
            "method": self.method,
            "signal": self.signal,
            "filter": self.filter,
            "payload": {
                "mass": self.payload_mass,
                "link": self.payload_link,
                "estimated": dict(self.payload),
            },
            "n_samples": {"unloaded": self.n_samples[0], "loaded": self.n_samples[1]},
            "joints": [
                {
                    "joint": name,
                    "gain": num(self.gains[j]),
                    "std": num(self.std[j]),
                    "relative_std": num(self.relative_std[j]),
                    "status": self.status[j],
                    "per_joint_gain": num(self.per_joint[j]),
                    "per_joint_std": num(self.per_joint_std[j]),
                    "residual_rms": num(self.residuals[j]),
                    "signal_rms": num(self.signal_rms[j]),
                }
                for j, name in enumerate(self.names)
            ],
            "notes": list(self.notes),
        }

    def lines(self) -> list[str]:
        """The report as text lines (a table of the gains, then the notes)."""
        unit = "A" if self.signal == "current" else "signal"
        head = (
            f"drive gains with a {self.payload_mass:g} kg payload on {self.payload_link} "
            f"({self.n_samples[0]} unloaded + {self.n_samples[1]} loaded samples, filter "
            f"{self.filter})"
        )
        width = max(len("joint"), *(len(n) for n in self.names))
        out = [head, self.method, ""]
        out.append(
            f"{'joint':<{width}}  {'K [N·m/A]':>10}  {'±σ':>8}  {'σ/K':>7}  "
            f"{'per joint':>10}  {'resid. [' + unit + ']':>12}  status"
        )
        for j, name in enumerate(self.names):
            rel = self.relative_std[j]
            rel_text = f"{100 * rel:.2g} %" if np.isfinite(rel) else "-"
            out.append(
                f"{name:<{width}}  {_fmt(self.gains[j], 10)}  {_fmt(self.std[j], 8, 3)}  "
                f"{rel_text:>7}  {_fmt(self.per_joint[j], 10)}  "
                f"{_fmt(self.residuals[j], 12, 3)}  {self.status[j]}"
            )
        if self.notes:
            out.append("")
            out.extend(f"note: {n}" for n in self.notes)
        return out


def _fmt(x: float, width: int, digits: int = 5) -> str:
    return f"{x:>{width}.{digits}g}" if np.isfinite(x) else f"{'-':>{width}}"


def payload_transform(placement: pin.SE3) -> np.ndarray:
    r"""The (10, 10) matrix A with :math:`\pi_J = A\,\pi_L`: link-frame parameters → joint's.

    ``placement`` is the link frame relative to its joint. Parameters in
    ``Inertia.toDynamicParameters()`` order ``[m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``
    (first moment and inertia about the frame's origin). The map is linear (the first moment
    moves by :math:`R h + m p`, the inertia by the parallel-axis terms), so A is read column by
    column from ``placement.act``, which is what Pinocchio does to merge a fixed link.
    """

    def act(params: np.ndarray) -> np.ndarray:
        inertia = pin.Inertia.FromDynamicParameters(params)
        return np.asarray(placement.act(inertia).toDynamicParameters(), dtype=float)

    unit = np.zeros(10)
    unit[0] = 1.0  # a unit mass, so that every probe is a valid Inertia (no division by 0)
    base = act(unit)
    a = np.empty((10, 10))
    a[:, 0] = base
    for i in range(1, 10):
        probe = unit.copy()
        probe[i] = 1.0
        a[:, i] = act(probe) - base
    return a


@dataclass(frozen=True)
class _Payload:
    """Where the payload sits: its joint, the link's placement there, the known parameters."""

    link: str
    joint: int  # Pinocchio joint index (1-based) of the body the payload is fixed to
    transform: np.ndarray  # (10, 10) payload_transform of the link frame
    known: np.ndarray  # (10,) known parameters: the mass, and m·c with a known COM
    unknown: tuple[int, ...]  # indices into PAYLOAD_PARAMETERS of the unknown ones


def _payload(robot: Robot, link: str, mass: float, com: Sequence[float] | None) -> _Payload:

    model = robot.model
    try:
        mass = float(mass)
    except (TypeError, ValueError):
        raise InputError(f"payload mass {mass!r} is not a number [kg]") from None
    if not (np.isfinite(mass) and mass > 0):
        raise InputError(f"payload mass must be a finite number of kg above 0, not {mass}")
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    if link not in links:
        shown = ", ".join(links[-8:])
        raise ModelError(
            f"payload link {link!r} is not a link of the robot (links: ..., {shown})"
            if len(links) > 8
            else f"payload link {link!r} is not a link of the robot (links: {shown})",
        )
    frame = model.frames[model.getFrameId(link, pin.FrameType.BODY)]
    joint = int(frame.parentJoint)
    if joint == 0:
        raise ModelError(
            f"payload link {link!r} is fixed to the robot's base: a payload there never moves, "
            "so it cannot scale the gains; fix it to a link the joints move (e.g. the tool flange)"
        )
    known = np.zeros(10)
    known[0] = mass
    unknown = tuple(range(1, 10))
    if com is not None:
        c = np.asarray(com, dtype=float).reshape(-1)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise InputError(f"payload centre of mass must be 3 finite numbers [m], not {com!r}")
        known[1:4] = mass * c
        unknown = tuple(range(4, 10))
    return _Payload(
        link=link,
        joint=joint,
        transform=payload_transform(frame.placement),
        known=known,
        unknown=unknown,
    )


def _terms(robot: Robot, terms: JointTerms | Sequence[str] | None) -> JointTerms:
    if isinstance(terms, JointTerms):
        return terms
    return JointTerms.uniform(robot.joint_names, DEFAULT_TERMS if terms is None else terms)


def _signal_logs(logs: Sequence[Log], group: str) -> tuple[list[Log], str]:
    """Each log with its current (else its torque) as the ``tau`` the pipeline filters."""
    if not logs:
        raise InputError(f"no {group} logs given")
    has = [log.current is not None for log in logs]
    if all(has):
        return [replace(log, tau=log.current, tau_true=None, current=None) for log in logs], (
            "current"
        )
    if any(has):
        without = next(log.source or "log" for log, h in zip(logs, has, strict=True) if not h)
        raise LogFormatError(
            f"{without}: no motor currents (i_<joint>), while other logs have them; give logs "
            "that all carry currents, or all torques",
            file=without,
        )
    return [replace(log, tau_true=None) for log in logs], "torque"


def _rows(group: _Group, robot: Robot, terms: JointTerms) -> np.ndarray:
    """The regressor (K, n, p) of the standard parameters and joint terms of a group."""
    model = robot.model
    s = group.samples
    y = joint_torque_regressor(model, model.createData(), s.q, s.dq, s.ddq, terms=terms)
    if group.terms is not None:
        nb = 10 * (model.njoints - 1)
        for c, (j, _) in enumerate(terms.columns_of):
            y[:, j, nb + c] = group.terms[:, c]
    return y


def _body(y: np.ndarray, joint: int) -> np.ndarray:
    return y[..., 10 * (joint - 1) : 10 * joint]


@dataclass(frozen=True)
class _Design:
    """The stacked least-squares data: (rows, columns) per joint, known term, observations."""

    x: np.ndarray  # (K, n, P) unknown columns (base parameters, payload unknowns)
    g: np.ndarray  # (K, n) the known payload term (zero on unloaded samples)
    c: np.ndarray  # (K, n) filtered currents
    names: tuple[str, ...]  # the P columns
    payload_columns: np.ndarray  # indices (into P) of the payload's columns


def _structure(
    robot: Robot, terms: JointTerms, payload: _Payload
) -> tuple[LinearStructure, np.ndarray, list[np.ndarray], list[bool]]:
    """Base parameters of robot + payload (structural), and what each joint's rows determine.

    Returns the robot's structure, the payload's independent unknowns (indices into
    ``payload.unknown``), per joint the independent columns (robot base, then payload) and
    whether the known term is independent of them.
    """
    model = robot.model
    structure = LinearStructure.of(model, StandardInertial(robot, terms=terms))
    n = model.nv
    unloaded = structure.base.columns(structure.reference)  # (N n, r)
    loaded_std = structural_regressor(model, terms=terms, seed=1)  # (N n, p)
    loaded = structure.base.columns(loaded_std)
    body = _body(loaded_std, payload.joint) @ payload.transform  # (N n, 10)
    pay = body[:, list(payload.unknown)]
    known = body @ payload.known
    r = unloaded.shape[1]
    stacked = np.block([[unloaded, np.zeros((unloaded.shape[0], pay.shape[1]))], [loaded, pay]])
    names = [*structure.base_names, *(f"payload.{PAYLOAD_PARAMETERS[i]}" for i in payload.unknown)]
    base = base_parameters(stacked, names)
    keep = base.independent
    pay_keep = keep[keep >= r] - r
    cols = np.concatenate([np.arange(r), r + pay_keep])
    design = stacked[:, cols]
    g = np.concatenate([np.zeros(unloaded.shape[0]), known])
    per_joint, known_ok = [], []
    # A joint whose known term is rounding noise next to the others' is not moved by it at all.
    g_top = max(np.linalg.norm(g[j::n]) for j in range(n))
    for j in range(n):
        rows = design[j::n]
        norms = np.linalg.norm(rows, axis=0)
        alive = np.flatnonzero(norms > 1e-12 * max(norms.max(), 1e-300))
        sub = base_parameters(rows[:, alive], [names[i] for i in cols[alive]])
        ind = alive[sub.independent]
        per_joint.append(ind)
        gj = g[j::n]
        gnorm = np.linalg.norm(gj)
        if gnorm <= _DEPENDENT * g_top or ind.size == 0:
            known_ok.append(bool(gnorm > _DEPENDENT * g_top))
            continue
        a = rows[:, ind] / np.linalg.norm(rows[:, ind], axis=0)
        coef = np.linalg.lstsq(a, gj, rcond=None)[0]
        known_ok.append(bool(np.linalg.norm(gj - a @ coef) > _DEPENDENT * gnorm))
    return structure, pay_keep, per_joint, known_ok


def _prepare(
    items: LogItem | Sequence[LogItem],
    robot: Robot,
    group: str,
    reader: ReaderOptions | None,
    options: Mapping[str, object],
) -> tuple[PreparedLogs, str]:
    reader = (reader or ReaderOptions()).effort_or("current")
    raw = [as_log(item, reader) for item in log_items(items)]
    signal_logs, signal = _signal_logs(raw, group)
    return prepare_logs(signal_logs, robot, **options), signal  # type: ignore[arg-type]


def _filter(spec: str | DerivativeFilter, dt: float) -> DerivativeFilter:
    est = resolve_filter(spec, dt)
    if est is None:  # "auto": the engine's pilot filter (Harris, n = 4, ~80 ms half-width)
        est = RegressionFilter(max(round(PILOT_SECONDS / dt), smallest_half_width(4)), 4, dt=dt)
    return est


@dataclass(frozen=True)
class _Group:
    """The filtered samples of one group of logs, with its joint-term columns."""

    samples: Samples
    terms: np.ndarray | None  # (K, width): each joint-term column, filtered like the currents
    notes: list[str]


def _group(prepared: PreparedLogs, est: DerivativeFilter, cap: int, terms: JointTerms) -> _Group:
    """Filter, trim and decimate the segments (at most ``cap`` samples kept).

    The joint terms are evaluated at full rate from the filter's velocity and acceleration and
    then passed through the filter's output 0, like the currents: the Coulomb friction in the
    currents switches sign within a few ms, which the filter smooths over its window, while a
    sign evaluated at the filtered samples alone stays sharp. On the simulated UR5 of the tests
    (noise-free currents) this halved the residual of the shoulder joints (7.5 vs 16 mA RMS).
    """
    kept, notes = usable_segments(list(prepared), est)
    at_dt = est.with_dt(prepared.dt)
    edge = int(at_dt.edge_samples)
    usable = sum(max(s.n_samples - 2 * edge, 0) for s in kept)
    stride = max(auto_stride(at_dt), int(np.ceil(usable / cap)))
    samples = filter_logs(kept, est, stride=stride)
    columns = terms.columns_of
    if not columns or terms.needs_load:  # load terms need the rigid-body torque: left as they are
        return _Group(samples=samples, terms=None, notes=notes)
    names = tuple(f"c{c}" for c in range(len(columns)))
    full = []
    for seg in kept:
        d = est.with_dt(seg.dt).apply(seg.q, axis=0)
        flat = _flat(terms.columns(d[1], d[2]), columns)
        full.append(Log(t=seg.t, joint_names=names, q=flat, tau=flat, source=seg.source))
    filtered = filter_logs(full, est, stride=stride).tau
    return _Group(samples=samples, terms=filtered, notes=notes)


def _flat(rows: np.ndarray, columns: Sequence[tuple[int, str]]) -> np.ndarray:
    """(K, n, width) joint-term columns → (K, width): each column on its own joint's row."""
    return np.column_stack([rows[:, j, c] for c, (j, _) in enumerate(columns)])


def _lstsq(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Least squares with column scaling by SVD.

    Returns the minimum-norm solution, (A'A)^+ in the original scale, with ``inf`` on the
    diagonal of every parameter that the data leave undetermined (a component along a direction
    the rank cut drops), and the rank.
    """
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    u, s, vt = np.linalg.svd(a / scale, full_matrices=False)
    keep = s > 1e-10 * (s[0] if s.size else 0.0)
    inv = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
    x = (vt.T * inv) @ (u.T @ b) / scale
    cov = ((vt.T * inv**2) @ vt) / np.outer(scale, scale)
    dropped = vt[~keep]
    # Columns beyond the rows (more parameters than data) are undetermined as well.
    free = np.sqrt(np.maximum(1.0 - np.sum(vt[keep] ** 2, axis=0), 0.0))
    loose = (np.linalg.norm(dropped, axis=0) if dropped.size else 0.0) + free > 1e-6
    cov[np.diag_indices_from(cov)] = np.where(loose, np.inf, np.diag(cov))
    return x, cov, int(keep.sum())


@serial_blas
def _status(
    joints: Sequence[str],
    gains: np.ndarray,
    std: np.ndarray,
    known_ok: Sequence[bool],
    solve: Solve,
    notes: list[str],
) -> list[Status]:
    """Each joint's status (``ok``, ``poor``, ``undetermined``); its notes appended to ``notes``."""
    status: list[Status] = []
    for j, name in enumerate(joints):
        rel = abs(std[j] / gains[j]) if np.isfinite(gains[j]) and gains[j] != 0 else np.inf
        if not np.isfinite(rel) or rel > UNDETERMINED:
            status.append("undetermined")
            why = (
                "the payload does not change its torque in a way the unknown parameters cannot "
                "mimic"
                if not known_ok[j]
                else "the payload changes its torque too little along these motions"
            )
            notes.append(f"{name}: drive gain not determined by these logs ({why})")
        elif rel > POOR:
            status.append("poor")
            notes.append(
                f"{name}: drive gain poorly determined (σ/K = {100 * rel:.2g} %: the payload "
                "changes its torque little along these motions, or the model misses part of it)"
            )
        else:
            status.append("ok")
        if np.isfinite(gains[j]) and gains[j] < 0 and status[-1] != "undetermined":
            notes.append(
                f"{name}: negative drive gain: the logged current's sign is opposite to the "
                "joint torque's; check the sign convention"
            )
    for j, name in enumerate(joints):
        if not known_ok[j] and solve == "joint" and status[j] != "undetermined":
            notes.append(
                f"{name}: the payload does not determine this gain on its own; it follows from "
                "the parameters shared with the other joints"
            )
    return status


def identify_drive_gains(
    robot: Robot,
    unloaded_logs: LogItem | Sequence[LogItem],
    loaded_logs: LogItem | Sequence[LogItem],
    *,
    payload_mass: float,
    payload_link: str,
    payload_com: Sequence[float] | None = None,
    terms: JointTerms | Sequence[str] | None = None,
    filter: str | DerivativeFilter = "auto",
    solve: Solve = "joint",
    inputs: LogOptions | None = None,
    max_samples: int = MAX_SAMPLES,
) -> DriveGains:
    r"""Identify per-joint drive gains K [N·m/A] from motions without and with a known payload.

    Args:
        robot: the robot (its inertial parameters are not used: they are estimated with the
            gains; only its kinematics matter).
        unloaded_logs: logs of the robot without the payload (paths or :class:`dynid.Log`), with
            motor currents (``i_<joint>``) — or torques in unknown units.
        loaded_logs: logs of the same robot carrying the payload.
        payload_mass: the payload's mass [kg] (the one thing known about it).
        payload_link: the link it is fixed to (a URDF link name, e.g. ``"tool0"``).
        payload_com: its centre of mass in that link's frame [m], if known (then only its
            inertia is estimated; a known COM off a wrist's axis helps determine that wrist's
            gain).
        terms: joint terms of every joint (default :data:`DEFAULT_TERMS`: viscous, Coulomb,
            offset), or a :class:`dynid.dynamics.terms.JointTerms`.
        filter: derivative filter spec (``"harris:M:n"``, ...) or filter; ``"auto"``: the
            Harris filter of order 4 with ~80 ms half-width.
        solve: ``"joint"`` (default: shared parameters, see the module docstring) or
            ``"per_joint"``.
        inputs: how the logs are read and prepared (:class:`dynid.logs.LogOptions`); its
            reader's ``effort`` defaults to ``"current"`` here (ROS ``JointState.effort``, RTDE
            ``actual_current``); drive gains are what is identified, so it must give none.
        max_samples: samples kept per group after filtering (more decimation beyond).

    Returns:
        The :class:`DriveGains`.

    Raises:
        InputError: a mass that is not a positive number, a COM that is not 3 numbers, no logs,
            logs that mix currents and torques, and every error of reading and preparing logs
            (file, column, row, joint).
        ModelError: a payload link that is not a link of the robot, or one fixed to the base.
        IdentificationError: the known payload term changes no joint's torque along the data.
    """
    if solve not in ("joint", "per_joint"):
        raise InputError(f"solve must be 'joint' or 'per_joint', not {solve!r}")
    payload = _payload(robot, payload_link, payload_mass, payload_com)
    joint_terms = _terms(robot, terms)
    inputs = LogOptions() if inputs is None else inputs
    if inputs.drive_gains is not None:
        raise InputError("drive gains are what identify_drive_gains finds: give none in inputs")
    reader = inputs.reader
    options = {"joint_map": inputs.joint_map, "lock": robot.locked, "max_gap": inputs.max_gap}
    unloaded, signal = _prepare(unloaded_logs, robot, "unloaded", reader, options)
    loaded, signal_l = _prepare(
        loaded_logs, robot, "loaded", reader, {**options, "dt": unloaded.dt}
    )
    if signal != signal_l:
        raise LogFormatError(
            f"the unloaded logs carry {signal}s and the loaded logs {signal_l}s; give both with "
            "currents, or both with torques"
        )
    est = _filter(filter, unloaded.dt)
    group_u = _group(unloaded, est, max_samples, joint_terms)
    group_l = _group(loaded, est, max_samples, joint_terms)
    structure, pay_keep, per_joint, known_ok = _structure(robot, joint_terms, payload)
    design = _data(robot, joint_terms, payload, structure, pay_keep, group_u, group_l)
    if not np.any(np.abs(design.g) > 0):
        raise IdentificationError(
            f"the payload on {payload.link} changes no joint's torque along these motions"
        )
    fit_pj = _per_joint(design, per_joint, known_ok)
    notes = [*unloaded.notes, *loaded.notes, *group_u.notes, *group_l.notes]
    if solve == "per_joint":
        u, cov_u, residual, theta = fit_pj.u, fit_pj.cov, fit_pj.residual, None
        method = (
            "per joint: linear least squares of each joint's currents on its own base "
            "parameters, joint terms and payload parameters, scaled by 1/K (the coefficient of "
            "the known payload mass)"
        )
    else:
        u, cov_u, residual, theta = _joint(design, fit_pj)
        method = (
            "joint: nonlinear least squares (variable projection over 1/K) of every joint's "
            "currents with shared base parameters, joint terms and payload parameters, weighted "
            "by each joint's residual level"
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        gains = 1.0 / u
        std = np.sqrt(np.maximum(cov_u, 0.0)) / u**2
        gains_pj = 1.0 / fit_pj.u
        std_pj = np.sqrt(np.maximum(fit_pj.cov, 0.0)) / fit_pj.u**2
    status = _status(robot.joint_names, gains, std, known_ok, solve, notes)
    undetermined = [s == "undetermined" for s in status]
    gains = np.where(undetermined, np.nan, gains)
    std = np.where(undetermined, np.inf, std)
    payload_est: dict[str, float] = {}
    if theta is not None:
        for i in design.payload_columns:
            payload_est[design.names[i]] = float(theta[i])
    return DriveGains(
        names=tuple(robot.joint_names),
        gains=gains,
        std=std,
        status=tuple(status),
        method=method,
        residuals=residual,
        signal_rms=np.sqrt(np.mean(design.c**2, axis=0)),
        per_joint=np.where(np.isfinite(std_pj), gains_pj, np.nan),
        per_joint_std=std_pj,
        payload_mass=float(payload.known[0]),
        payload_link=payload.link,
        payload=payload_est,
        signal=signal,
        filter=est.name,
        n_samples=(group_u.samples.n_samples, group_l.samples.n_samples),
        notes=tuple(dict.fromkeys(notes)),
    )


def _data(
    robot: Robot,
    terms: JointTerms,
    payload: _Payload,
    structure: LinearStructure,
    pay_keep: np.ndarray,
    unloaded: _Group,
    loaded: _Group,
) -> _Design:
    y_u = _rows(unloaded, robot, terms)
    y_l = _rows(loaded, robot, terms)
    body = _body(y_l, payload.joint) @ payload.transform  # (K_l, n, 10)
    unknown = np.asarray(payload.unknown)[pay_keep]
    pay = body[..., unknown]
    xu = structure.base.columns(y_u)
    xl = structure.base.columns(y_l)
    r = xu.shape[-1]
    x = np.concatenate(
        [
            np.concatenate([xu, np.zeros((*xu.shape[:2], pay.shape[-1]))], axis=-1),
            np.concatenate([xl, pay], axis=-1),
        ]
    )
    g = np.concatenate([np.zeros(xu.shape[:2]), body @ payload.known])
    c = np.concatenate([unloaded.samples.tau, loaded.samples.tau])
    names = (*structure.base_names, *(f"payload.{PAYLOAD_PARAMETERS[i]}" for i in unknown))
    return _Design(
        x=x,
        g=g,
        c=c,
        names=names,
        payload_columns=np.arange(r, r + pay.shape[-1]),
    )


@dataclass(frozen=True)
class _Fit:
    u: np.ndarray  # (n,) 1/K, NaN where not determined
    cov: np.ndarray  # (n,) variance of u (inf where not determined)
    residual: np.ndarray  # (n,) RMS residual
    sigma: np.ndarray  # (n,) residual level with the degrees of freedom removed


def _per_joint(design: _Design, per_joint: Sequence[np.ndarray], known_ok: Sequence[bool]) -> _Fit:
    n = design.c.shape[1]
    u = np.full(n, np.nan)
    var = np.full(n, np.inf)
    rms = np.zeros(n)
    sigma = np.zeros(n)
    for j in range(n):
        cols = per_joint[j]
        a = design.x[:, j, cols]
        if known_ok[j]:
            a = np.column_stack([a, design.g[:, j]])
        b = design.c[:, j]
        x, cov, rank = _lstsq(a, b)
        res = b - a @ x
        dof = max(b.size - rank, 1)
        s2 = float(res @ res) / dof
        rms[j] = float(np.sqrt(np.mean(res**2)))
        sigma[j] = np.sqrt(s2)
        if known_ok[j]:
            u[j] = x[-1]
            var[j] = s2 * cov[-1, -1] * float(inflation(lag1_correlation(res)))
    return _Fit(u=u, cov=var, residual=rms, sigma=sigma)


def _joint(design: _Design, start: _Fit) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Variable projection over u = 1/K; returns u, var(u), RMS residuals, θ."""
    n = design.c.shape[1]
    p = design.x.shape[-1]
    weight = 1.0 / np.where(start.sigma > 0, start.sigma, 1.0)
    # Each joint's rows reduced by one QR to p + 2: the residual's norm and the normal equations
    # are those of the full rows.
    reduced = []
    for j in range(n):
        block = weight[j] * np.column_stack([design.x[:, j], design.g[:, j], design.c[:, j]])
        reduced.append(scipy.linalg.qr(block, mode="r")[0][: p + 2])
    good = np.isfinite(start.u) & (start.u != 0)
    fallback = float(np.median(start.u[good])) if good.any() else 1.0
    u0 = np.where(good, start.u, fallback)

    def theta_of(u: np.ndarray) -> np.ndarray:
        a = np.vstack([u[j] * reduced[j][:, :p] for j in range(n)])
        b = np.concatenate([reduced[j][:, p + 1] - u[j] * reduced[j][:, p] for j in range(n)])
        return _lstsq(a, b)[0]

    def residual(u: np.ndarray, theta: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [
                reduced[j][:, p + 1] - u[j] * (reduced[j][:, :p] @ theta + reduced[j][:, p])
                for j in range(n)
            ]
        )

    def projected(s: np.ndarray) -> np.ndarray:
        u = u0 * s
        return residual(u, theta_of(u))

    sol = scipy.optimize.least_squares(projected, np.ones(n), method="lm", xtol=1e-12, ftol=1e-12)
    u = u0 * sol.x
    theta = theta_of(u)
    # Covariance of (u, θ) from the full Jacobian at the solution.
    jac = np.zeros((n * (p + 2), n + p))
    for j in range(n):
        rows = slice(j * (p + 2), (j + 1) * (p + 2))
        jac[rows, j] = -(reduced[j][:, :p] @ theta + reduced[j][:, p])
        jac[rows, n:] = -u[j] * reduced[j][:, :p]
    res = residual(u, theta)
    total = design.c.size
    s2 = float(res @ res) / max(total - n - p, 1)
    _, cov, _ = _lstsq(jac, res)
    var = s2 * np.diag(cov)[:n]
    info = np.linalg.norm(jac[:, :n], axis=0)
    var = np.where(info > 0, var, np.inf)
    full = design.c - u * (np.einsum("knp,p->kn", design.x, theta) + design.g)
    var = var * np.array([float(inflation(lag1_correlation(full[:, j]))) for j in range(n)])
    rms = np.sqrt(np.mean(full**2, axis=0))
    return u, var, rms, theta
