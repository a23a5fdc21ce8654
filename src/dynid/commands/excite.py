r"""``dynid excite``: design an excitation trajectory (optimised Fourier series), write it as CSV.

Example::

    dynid excite --urdf ur5 --duration 20 --out traj.csv --harmonics 6 --seed 0
    dynid simulate --urdf ur5 --setpoint traj.csv --out log.csv --natural-frequency 25 \
        --gravity-feedforward
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from dynid.exceptions import InputError

#: Default number of harmonics (:data:`dynid.excite.DEFAULT_HARMONICS`; not imported from there,
#: so that ``dynid --help`` does not load numpy).
DEFAULT_HARMONICS = 6

__all__ = ["register", "run"]


def _item(text: str) -> tuple[str | None, str]:
    """``"JOINT=VALUE"`` → (joint, value); a bare ``"VALUE"`` → (None, value)."""
    name, sep, value = text.partition("=")
    if not sep:
        return None, text
    if not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not JOINT=VALUE")
    return name.strip(), value.strip()


def _number(option: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(f"--{option}: {text!r} is not a number") from None


def _per_joint(option: str, items: list[tuple[str | None, str]] | None, joints: Any) -> Any:
    """Repeated ``--option [JOINT=]VALUE`` → None, or {joint: value} (bare values: every joint)."""
    if not items:
        return None
    out: dict[str, float] = {}
    for joint, value in items:
        if joint is None:
            out.update(dict.fromkeys(joints, _number(option, value)))
    for joint, value in items:
        if joint is not None:
            out[joint] = _number(option, value)
    return out


def _pairs(items: list[tuple[str | None, str]] | None) -> Any:
    if not items:
        return None
    out = {}
    for joint, value in items:
        parts = value.split(",")
        if joint is None or len(parts) != 2:
            raise InputError(
                f"--position-limit {joint or ''}{'=' if joint else ''}{value}: expected "
                "JOINT=LO,HI [rad]"
            )
        out[joint] = (_number("position-limit", parts[0]), _number("position-limit", parts[1]))
    return out


def register(subparsers: Any) -> None:
    """Add the ``excite`` subcommand."""
    p = subparsers.add_parser(
        "excite",
        help="design an excitation trajectory (optimised Fourier series within the limits)",
        description="Design a periodic excitation trajectory for identification: a finite "
        "Fourier series per joint whose highest harmonic lies in the derivative filter's "
        "accurate passband, within the position (with a margin), velocity, acceleration and "
        "torque (RNEA) limits at every sample, optimised with SLSQP from several seeded starts "
        "for a low condition number of the column-normalised base-parameter regressor. Writes "
        "a CSV t, q_<joint>, dq_<joint>, ddq_<joint>, tau_<joint> for `dynid simulate "
        "--setpoint` and `dynid view`.",
    )
    p.add_argument(
        "--urdf",
        default="arm4",
        help="URDF file, 'arm4' (bundled, default) or an example-robot-data name (e.g. ur5)",
    )
    p.add_argument("--out", required=True, metavar="TRAJ.csv", help="output trajectory (CSV)")
    p.add_argument(
        "--duration", type=float, default=20.0, help="length [s], whole periods (default 20)"
    )
    p.add_argument(
        "--base-frequency",
        type=float,
        metavar="HZ",
        help="lowest harmonic [Hz]; its period must divide the duration (default: the shortest "
        "whole number of periods of at most 10 s)",
    )
    p.add_argument(
        "--harmonics",
        type=int,
        default=DEFAULT_HARMONICS,
        help=f"number of harmonics (default {DEFAULT_HARMONICS}; the first is fixed by the rest "
        "conditions)",
    )
    p.add_argument(
        "--bandwidth",
        type=float,
        metavar="HZ",
        help="highest frequency allowed [Hz] (default: the filter's accurate passband)",
    )
    p.add_argument(
        "--filter",
        default="harris:80:4",
        help="derivative filter identification will use, for the passband criterion "
        "(|G_i(w) - (iw)^i| / w^i <= 1 %% for i <= 2 up to the highest harmonic; default "
        "harris:80:4)",
    )
    p.add_argument(
        "--dt", type=float, default=1e-3, help="sampling period of the output [s] (0.001)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the starts and the baseline")
    o = p.add_argument_group("optimiser")
    o.add_argument(
        "--criterion",
        choices=("cond", "logdet"),
        default="cond",
        help="condition number of the column-normalised base regressor (default), or "
        "log-det (D-optimality, rows in units of the effort limits)",
    )
    o.add_argument("--starts", type=int, default=4, help="optimiser starts (default 4)")
    o.add_argument(
        "--iterations",
        type=int,
        default=200,
        help="SLSQP iterations per start and stage (default 200)",
    )
    o.add_argument(
        "--baseline", type=int, default=500, help="random trajectories to compare with (500)"
    )
    o.add_argument(
        "--grid-points",
        type=int,
        default=16,
        help="constraint samples per period of the highest harmonic (default 16)",
    )
    c = p.add_argument_group("limits (JOINT=VALUE for one joint, a bare VALUE for all)")
    c.add_argument(
        "--margin",
        type=_item,
        action="append",
        metavar="[JOINT=]RAD",
        help="distance kept from the position limits [rad] (default 0.1)",
    )
    c.add_argument(
        "--span",
        type=_item,
        action="append",
        metavar="[JOINT=]RAD",
        help="largest peak-to-peak motion [rad] (default pi; inf: the whole range)",
    )
    c.add_argument(
        "--center",
        type=_item,
        action="append",
        metavar="[JOINT=]RAD",
        help="centre of the span (default: placed by the optimiser)",
    )
    c.add_argument(
        "--min-motion",
        type=float,
        default=0.2,
        help="every joint's RMS motion >= this share of half its span (default 0.2)",
    )
    c.add_argument(
        "--position-limit",
        type=_item,
        action="append",
        metavar="JOINT=LO,HI",
        help="position limits [rad] replacing the URDF's",
    )
    c.add_argument(
        "--velocity-limit",
        type=_item,
        action="append",
        metavar="[JOINT=]RAD/S",
        help="velocity limit [rad/s] replacing the URDF's",
    )
    c.add_argument(
        "--acceleration-limit",
        type=_item,
        action="append",
        metavar="[JOINT=]RAD/S2",
        help="acceleration limit [rad/s²] (default none)",
    )
    c.add_argument(
        "--torque-limit",
        type=_item,
        action="append",
        metavar="[JOINT=]NM",
        help="effort limit [N·m] replacing the URDF's",
    )
    c.add_argument(
        "--velocity-fraction",
        type=float,
        default=1.0,
        help="share of the velocity limits used (default 1)",
    )
    c.add_argument(
        "--torque-fraction",
        type=float,
        default=0.8,
        help="share of the effort limits the RNEA torque may use (default 0.8)",
    )
    c.add_argument("--no-torque-limit", action="store_true", help="do not constrain the torques")
    m = p.add_argument_group("model")
    m.add_argument(
        "--moving-start",
        action="store_true",
        help="do not force rest at the start and end (default: q' = q'' = 0 there)",
    )
    m.add_argument("--armature", action="store_true", help="design for armature columns too")
    m.add_argument(
        "--friction",
        choices=("none", "viscous", "coulomb", "viscous+coulomb"),
        default="none",
        help="design for these friction columns too (default none)",
    )
    m.add_argument(
        "--lock",
        action="append",
        default=[],
        metavar="JOINT=VALUE",
        help="remove a joint, locked at VALUE [rad] (repeatable)",
    )
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid excite``."""
    import json

    from dynid._io import atomic_path, check_not_input
    from dynid.excite import design_excitation, write_trajectory
    from dynid.logs import parse_lock
    from dynid.robot import load_robot

    inputs = [args.urdf]
    check_not_input(args.out, inputs)
    if not str(args.out).lower().endswith(".csv"):
        raise InputError(f"{args.out}: the trajectory is written as CSV; use a .csv file")
    if args.json:
        check_not_input(args.json, [*inputs, args.out])
    robot = load_robot(args.urdf, lock=parse_lock(args.lock) if args.lock else None)
    joints = robot.joint_names
    result = design_excitation(
        robot,
        args.duration,
        base_frequency=args.base_frequency,
        harmonics=args.harmonics,
        bandwidth=args.bandwidth,
        filter=args.filter,
        dt=args.dt,
        criterion=args.criterion,
        seed=args.seed,
        starts=args.starts,
        max_iterations=args.iterations,
        rest=not args.moving_start,
        margin=_per_joint("margin", args.margin, joints),
        span=_per_joint("span", args.span, joints),
        center=_per_joint("center", args.center, joints),
        position_limits=_pairs(args.position_limit),
        velocity_limit=_per_joint("velocity-limit", args.velocity_limit, joints),
        acceleration_limit=_per_joint("acceleration-limit", args.acceleration_limit, joints),
        torque_limit=_per_joint("torque-limit", args.torque_limit, joints),
        velocity_fraction=args.velocity_fraction,
        torque_fraction=None if args.no_torque_limit else args.torque_fraction,
        armature=args.armature,
        friction=args.friction,
        baseline=args.baseline,
        grid_points=args.grid_points,
        min_motion=args.min_motion,
    )
    path = write_trajectory(result, args.out, robot)
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(result.to_dict(), indent=1), encoding="utf-8")
    print(result.summary())
    n_samples = round(result.duration / result.dt) + 1
    print(
        f"wrote {path}: {n_samples} samples x {robot.nq} joints (t, q_, dq_, ddq_, tau_); "
        f"simulate it with: dynid simulate --urdf {args.urdf} --setpoint {path} --out LOG.csv "
        "--natural-frequency 25 --gravity-feedforward (stiff tracking keeps the design)",
        file=sys.stdout,
    )
    return 0
