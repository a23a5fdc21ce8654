r"""``dynid excite``: design an excitation trajectory (optimised Fourier series), write it as CSV.

Example::

    dynid excite --urdf ur5 --duration 20 --out traj.csv --harmonics 6 --seed 0
    dynid simulate --urdf ur5 --setpoint traj.csv --out log.csv --natural-frequency 25 \
        --gravity-feedforward
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from dynid._util.io import atomic_path, check_not_input
from dynid.cli import COMMANDS
from dynid.cli.options import (
    add_lock_option,
    joint_value,
    lock_option,
    per_joint,
    per_joint_pairs,
)
from dynid.dynamics.terms import JointTerms, terms_from_flags
from dynid.exceptions import InputError
from dynid.excite import (
    Box,
    Criterion,
    Environment,
    Execution,
    Limits,
    Search,
    Series,
    design_excitation,
    parse_box,
    write_trajectory,
)
from dynid.excite.collision import DEFAULT_COLLISION_MARGIN
from dynid.excite.criterion import (
    CRITERIA,
    DEFAULT_CRITERION,
    DEFAULT_MIN_MOTION,
    DEFAULT_TORQUE_NOISE,
    criteria_help,
)
from dynid.excite.frequencies import DEFAULT_HARMONICS
from dynid.excite.limits import DEFAULT_MARGIN, DEFAULT_TORQUE_FRACTION
from dynid.excite.optimise import (
    DEFAULT_BASELINE,
    DEFAULT_GRID_POINTS,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_STARTS,
)
from dynid.excite.passband import DEFAULT_DT, DEFAULT_FILTER
from dynid.model.robot import load_robot

__all__ = ["register", "run"]

_DESCRIPTION = (
    "Design a periodic excitation trajectory for identification: a finite "
    "Fourier series per joint whose highest harmonic lies in the derivative filter's "
    "accurate passband, within the position (with a margin), velocity, acceleration and "
    "torque (RNEA) limits at every sample and free of collisions (self, --floor, "
    "--obstacle) on a dense grid, optimised with SLSQP from seeded starts for D-optimality "
    "(log-det of the information, rows weighted by the torque noise: independent of the "
    "base parameters chosen), rated against random multisines. Writes a CSV t, q_<joint>, "
    "dq_<joint>, ddq_<joint>, tau_<joint> (optionally from and back to --start, at --rate) "
    "for a trajectory controller, `dynid simulate --setpoint` and `dynid view`."
)
_LIMITS_GROUP = "limits (JOINT=VALUE for one joint, a bare VALUE for all, V1,V2,... one per joint)"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``excite`` subcommand: one group of options per option object of the design."""
    p = subparsers.add_parser("excite", help=COMMANDS["excite"], description=_DESCRIPTION)
    _add_series_options(p)
    _add_search_options(p.add_argument_group("optimiser"))
    _add_limit_options(p.add_argument_group(_LIMITS_GROUP))
    _add_model_options(p.add_argument_group("model"))
    _add_execution_options(p.add_argument_group("execution and collisions"))
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.set_defaults(func=run)


def _add_series_options(p: argparse.ArgumentParser) -> None:
    """The robot, the output, and the Fourier series (:class:`~dynid.excite.Series`)."""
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
        default=DEFAULT_FILTER,
        help="derivative filter identification will use, for the passband criterion "
        "(|G_i(w) - (iw)^i| / w^i <= 1 %% for i <= 2 up to the highest harmonic; default "
        f"{DEFAULT_FILTER})",
    )
    p.add_argument(
        "--dt", type=float, default=DEFAULT_DT, help="sampling period of the output [s] (0.001)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the starts and the baseline")


def _add_search_options(o: argparse._ArgumentGroup) -> None:
    """The criterion (:class:`~dynid.excite.Criterion`) and the search (``Search``)."""
    o.add_argument(
        "--criterion",
        choices=tuple(CRITERIA),
        default=DEFAULT_CRITERION,
        help=criteria_help(),
    )
    o.add_argument(
        "--torque-noise",
        type=joint_value,
        action="append",
        metavar="[JOINT=]NM",
        help=f"torque noise sigma per joint [N·m] weighting its rows (default "
        f"{DEFAULT_TORQUE_NOISE:g})",
    )
    o.add_argument(
        "--starts",
        type=int,
        default=DEFAULT_STARTS,
        help=f"optimiser starts (default {DEFAULT_STARTS})",
    )
    o.add_argument(
        "--iterations",
        type=int,
        default=DEFAULT_MAX_ITERATIONS,
        help=f"SLSQP iterations per start and stage (default {DEFAULT_MAX_ITERATIONS})",
    )
    o.add_argument(
        "--baseline",
        type=int,
        default=DEFAULT_BASELINE,
        help=f"random trajectories to compare with ({DEFAULT_BASELINE})",
    )
    o.add_argument(
        "--grid-points",
        type=int,
        default=DEFAULT_GRID_POINTS,
        help=f"constraint samples per period of the highest harmonic (default "
        f"{DEFAULT_GRID_POINTS})",
    )


def _add_limit_options(c: argparse._ArgumentGroup) -> None:
    """The limits (:class:`~dynid.excite.Limits`) and the motion floor."""
    for flag, metavar, text in (
        ("--margin", "[JOINT=]RAD", "distance kept from the position limits [rad] (default "
         f"{DEFAULT_MARGIN:g})"),
        ("--span", "[JOINT=]RAD", "largest peak-to-peak motion [rad] (default pi; inf: the "
         "whole range)"),
        ("--center", "[JOINT=]RAD", "centre of the span (default: placed by the optimiser)"),
    ):  # fmt: skip
        c.add_argument(flag, type=joint_value, action="append", metavar=metavar, help=text)
    c.add_argument(
        "--min-motion",
        type=float,
        default=None,
        help="every joint's RMS motion >= this share of half its span (default "
        f"{DEFAULT_MIN_MOTION:g} with --criterion cond or logdet, 0 with dopt and iopt)",
    )
    for flag, metavar, text in (
        ("--position-limit", "JOINT=LO,HI", "position limits [rad] replacing the URDF's"),
        ("--velocity-limit", "[JOINT=]RAD/S", "velocity limit [rad/s] replacing the URDF's"),
        ("--acceleration-limit", "[JOINT=]RAD/S2", "acceleration limit [rad/s²] (default none)"),
        ("--torque-limit", "[JOINT=]NM", "effort limit [N·m] replacing the URDF's"),
    ):
        c.add_argument(flag, type=joint_value, action="append", metavar=metavar, help=text)
    c.add_argument(
        "--velocity-fraction",
        type=float,
        default=1.0,
        help="share of the velocity limits used (default 1)",
    )
    c.add_argument(
        "--torque-fraction",
        type=float,
        default=DEFAULT_TORQUE_FRACTION,
        help="share of the effort limits the RNEA torque may use (default "
        f"{DEFAULT_TORQUE_FRACTION:g})",
    )
    c.add_argument("--no-torque-limit", action="store_true", help="do not constrain the torques")


def _add_model_options(m: argparse._ArgumentGroup) -> None:
    """What the design is for: rest conditions, joint terms, a payload, locked joints."""
    m.add_argument(
        "--moving-start",
        action="store_true",
        help="do not force rest at the start and end (default: q' = q'' = 0 there)",
    )
    m.add_argument(
        "--terms",
        metavar="T1,T2,...",
        help="joint terms every joint has in the design: armature, viscous, coulomb, offset, "
        "coulomb_dir, stribeck (replaces --armature/--friction)",
    )
    m.add_argument(
        "--payload",
        metavar="LINK",
        help="design for the 10 inertial parameters of a payload fixed to LINK (the robot "
        "known, as `dynid payload` identifies it)",
    )
    m.add_argument("--armature", action="store_true", help="design for armature columns too")
    m.add_argument(
        "--friction",
        choices=("none", "viscous", "coulomb", "viscous+coulomb"),
        default="none",
        help="design for these friction columns too (default none)",
    )
    add_lock_option(m)


def _add_execution_options(e: argparse._ArgumentGroup) -> None:
    """The output rate, the start pose (:class:`~dynid.excite.Execution`), the environment."""
    e.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        help="sample the CSV at this controller rate [Hz] (default 1/--dt)",
    )
    e.add_argument(
        "--start",
        type=joint_value,
        action="append",
        metavar="[JOINT=]RAD",
        help="pose the trajectory starts and ends at, at rest (every joint: q1,q2,... or "
        "JOINT=RAD for each): moves to and from the excitation are added",
    )
    e.add_argument(
        "--floor",
        type=float,
        metavar="Z",
        help="floor plane at height Z of the base frame [m]: the robot must stay above it",
    )
    e.add_argument(
        "--obstacle",
        action="append",
        metavar="X,Y,Z,SX,SY,SZ",
        help="box obstacle, centre and size in the base frame [m] (repeat for more)",
    )
    e.add_argument(
        "--collision-margin",
        type=float,
        default=DEFAULT_COLLISION_MARGIN,
        metavar="M",
        help=f"security margin of the collision checks [m] (default {DEFAULT_COLLISION_MARGIN:g})",
    )
    e.add_argument(
        "--no-collision",
        action="store_true",
        help="do not check self-collision (no --floor or --obstacle then)",
    )


# -- from the flags to the option objects ---------------------------------------------------------


def _design_options(
    args: argparse.Namespace, joints: Sequence[str], obstacles: tuple[Box, ...] = ()
) -> dict[str, object]:
    """The keyword arguments of :func:`~dynid.excite.design_excitation` the flags ask for.

    Per-joint flags that are not given keep the library's default in their option object.

    Args:
        args: the parsed flags of ``dynid excite``.
        joints: the robot's joint names, in order.
        obstacles: the parsed ``--obstacle`` boxes.

    Raises:
        InputError: per-joint values that are not numbers or name unknown joints, a floor or
            obstacles with ``--no-collision``, ``--terms`` with ``--armature``/``--friction``.
    """
    return {
        "series": Series(
            harmonics=args.harmonics,
            base_frequency=args.base_frequency,
            bandwidth=args.bandwidth,
            rest=not args.moving_start,
            filter=args.filter,
        ),
        "limits": _limits(args, joints),
        "criterion": Criterion(
            args.criterion,
            torque_noise=_or_default(
                per_joint("torque-noise", args.torque_noise, joints), DEFAULT_TORQUE_NOISE
            ),
            min_motion=args.min_motion,
        ),
        "search": Search(
            seed=args.seed,
            starts=args.starts,
            max_iterations=args.iterations,
            grid_points=args.grid_points,
            baseline=args.baseline,
        ),
        "environment": _environment(args, obstacles),
        "execution": Execution(dt=args.dt, start=per_joint("start", args.start, joints)),
        "terms": _terms(args, joints),
        "payload": args.payload,
    }


def _or_default(value: dict[str, float] | None, default: float) -> dict[str, float] | float:
    """``value`` if it was given (not ``None``), else the library's ``default``."""
    return default if value is None else value


def _limits(args: argparse.Namespace, joints: Sequence[str]) -> Limits:
    return Limits(
        margin=_or_default(per_joint("margin", args.margin, joints), DEFAULT_MARGIN),
        # inf: the whole range.
        span=per_joint("span", args.span, joints, allow_inf=True),
        center=per_joint("center", args.center, joints),
        position_limits=per_joint_pairs("position-limit", args.position_limit, joints),
        velocity_limit=per_joint("velocity-limit", args.velocity_limit, joints),
        acceleration_limit=per_joint("acceleration-limit", args.acceleration_limit, joints),
        torque_limit=per_joint("torque-limit", args.torque_limit, joints),
        velocity_fraction=args.velocity_fraction,
        torque_fraction=None if args.no_torque_limit else args.torque_fraction,
    )


def _environment(args: argparse.Namespace, obstacles: tuple[Box, ...]) -> Environment:
    if args.no_collision:
        if args.floor is not None or obstacles:
            raise InputError("a floor or obstacles need the collision checks; drop --no-collision")
        return Environment(margin=args.collision_margin, self_collision=False)
    return Environment(floor=args.floor, obstacles=obstacles, margin=args.collision_margin)


def _terms(args: argparse.Namespace, joints: Sequence[str]) -> str | JointTerms | None:
    """``--terms``, or the terms of the ``--armature``/``--friction`` flags."""
    flags = args.armature or args.friction != "none"
    if args.terms is not None and flags:
        raise InputError(
            "give the joint terms (--terms) or the --armature/--friction flags, not both"
        )
    return terms_from_flags(joints, args.armature, args.friction) if flags else args.terms


def run(args: argparse.Namespace) -> int:
    """Run ``dynid excite``."""
    inputs = [args.urdf]
    check_not_input(args.out, inputs)
    if not str(args.out).lower().endswith(".csv"):
        raise InputError(f"{args.out}: the trajectory is written as CSV; use a .csv file")
    if args.json:
        check_not_input(args.json, [*inputs, args.out])
    if args.rate is not None and not (args.rate > 0 and args.rate < float("inf")):
        raise InputError(f"--rate must be > 0 [Hz], got {args.rate:g}")
    obstacles = tuple(parse_box(o) for o in args.obstacle or ())
    robot = load_robot(args.urdf, lock=lock_option(args.lock))
    options = _design_options(args, robot.joint_names, obstacles)
    result = design_excitation(robot, args.duration, **options)  # type: ignore[arg-type]
    rate_dt = None if args.rate is None else 1.0 / args.rate
    path = write_trajectory(result, args.out, robot, dt=rate_dt)
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(result.to_dict(), indent=1), encoding="utf-8")
    print(result.summary())
    n_samples = result.execution(rate_dt)[0].size
    print(
        f"wrote {path}: {n_samples} samples x {robot.nq} joints (t, q_, dq_, ddq_, tau_)"
        + (f" at {args.rate:g} Hz" if args.rate is not None else "")
        + "; "
        f"simulate it with: dynid simulate --urdf {args.urdf} --setpoint {path} --out LOG.csv "
        "--natural-frequency 25 --gravity-feedforward (stiff tracking keeps the design)",
        file=sys.stdout,
    )
    return 0
