r"""``dynid excite``: design an excitation trajectory (optimised Fourier series), write it as CSV.

Example::

    dynid excite --urdf ur5 --duration 20 --out traj.csv --harmonics 6 --seed 0
    dynid simulate --urdf ur5 --setpoint traj.csv --out log.csv --natural-frequency 25 \
        --gravity-feedforward
"""

from __future__ import annotations

import argparse
import sys

# The design's defaults come from dynid.excite.defaults, which imports nothing: importing any
# module of the dynid.excite package would run its face (numpy and every module of the design),
# and `dynid --help` imports this module to build its parser.
from dynid.cli import COMMANDS
from dynid.cli.options import (
    add_lock_option,
    joint_value,
    lock_option,
    per_joint,
    per_joint_pairs,
)
from dynid.exceptions import InputError
from dynid.excite.defaults import (
    CRITERIA,
    DEFAULT_BASELINE,
    DEFAULT_FILTER,
    DEFAULT_GRID_POINTS,
    DEFAULT_HARMONICS,
    DEFAULT_MARGIN,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_MIN_MOTION,
    DEFAULT_STARTS,
    DEFAULT_TORQUE_FRACTION,
    DEFAULT_TORQUE_NOISE,
)

#: Security margin of the collision checks [m] (as :data:`dynid.excite.collision.
#: DEFAULT_COLLISION_MARGIN`; not imported from there, which would load the design).
DEFAULT_COLLISION_MARGIN = 0.02

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``excite`` subcommand."""
    p = subparsers.add_parser(
        "excite",
        help=COMMANDS["excite"],
        description="Design a periodic excitation trajectory for identification: a finite "
        "Fourier series per joint whose highest harmonic lies in the derivative filter's "
        "accurate passband, within the position (with a margin), velocity, acceleration and "
        "torque (RNEA) limits at every sample and free of collisions (self, --floor, "
        "--obstacle) on a dense grid, optimised with SLSQP from seeded starts for D-optimality "
        "(log-det of the information, rows weighted by the torque noise: independent of the "
        "base parameters chosen), rated against random multisines. Writes a CSV t, q_<joint>, "
        "dq_<joint>, ddq_<joint>, tau_<joint> (optionally from and back to --start, at --rate) "
        "for a trajectory controller, `dynid simulate --setpoint` and `dynid view`.",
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
        default=DEFAULT_FILTER,
        help="derivative filter identification will use, for the passband criterion "
        "(|G_i(w) - (iw)^i| / w^i <= 1 %% for i <= 2 up to the highest harmonic; default "
        f"{DEFAULT_FILTER})",
    )
    p.add_argument(
        "--dt", type=float, default=1e-3, help="sampling period of the output [s] (0.001)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the starts and the baseline")
    o = p.add_argument_group("optimiser")
    o.add_argument(
        "--criterion",
        choices=CRITERIA,
        default=CRITERIA[0],
        help="dopt (default): D-optimality, log-det of the information with each joint's rows "
        "weighted by its torque noise; iopt: mean torque-prediction variance over the working "
        "region; cond: condition number of the column-normalised base regressor (depends on "
        "the base chosen); logdet: D-optimality with rows in units of the effort limits",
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
    c = p.add_argument_group(
        "limits (JOINT=VALUE for one joint, a bare VALUE for all, V1,V2,... one per joint)"
    )
    c.add_argument(
        "--margin",
        type=joint_value,
        action="append",
        metavar="[JOINT=]RAD",
        help=f"distance kept from the position limits [rad] (default {DEFAULT_MARGIN:g})",
    )
    c.add_argument(
        "--span",
        type=joint_value,
        action="append",
        metavar="[JOINT=]RAD",
        help="largest peak-to-peak motion [rad] (default pi; inf: the whole range)",
    )
    c.add_argument(
        "--center",
        type=joint_value,
        action="append",
        metavar="[JOINT=]RAD",
        help="centre of the span (default: placed by the optimiser)",
    )
    c.add_argument(
        "--min-motion",
        type=float,
        default=None,
        help="every joint's RMS motion >= this share of half its span (default "
        f"{DEFAULT_MIN_MOTION:g} with --criterion cond or logdet, 0 with dopt and iopt)",
    )
    c.add_argument(
        "--position-limit",
        type=joint_value,
        action="append",
        metavar="JOINT=LO,HI",
        help="position limits [rad] replacing the URDF's",
    )
    c.add_argument(
        "--velocity-limit",
        type=joint_value,
        action="append",
        metavar="[JOINT=]RAD/S",
        help="velocity limit [rad/s] replacing the URDF's",
    )
    c.add_argument(
        "--acceleration-limit",
        type=joint_value,
        action="append",
        metavar="[JOINT=]RAD/S2",
        help="acceleration limit [rad/s²] (default none)",
    )
    c.add_argument(
        "--torque-limit",
        type=joint_value,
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
        default=DEFAULT_TORQUE_FRACTION,
        help="share of the effort limits the RNEA torque may use (default "
        f"{DEFAULT_TORQUE_FRACTION:g})",
    )
    c.add_argument("--no-torque-limit", action="store_true", help="do not constrain the torques")
    m = p.add_argument_group("model")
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
    e = p.add_argument_group("execution and collisions")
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
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid excite``."""
    import json

    from dynid._util.io import atomic_path, check_not_input
    from dynid.excite import design_excitation, write_trajectory
    from dynid.model.robot import load_robot

    inputs = [args.urdf]
    check_not_input(args.out, inputs)
    if not str(args.out).lower().endswith(".csv"):
        raise InputError(f"{args.out}: the trajectory is written as CSV; use a .csv file")
    if args.json:
        check_not_input(args.json, [*inputs, args.out])
    if args.rate is not None and not (args.rate > 0 and args.rate < float("inf")):
        raise InputError(f"--rate must be > 0 [Hz], got {args.rate:g}")
    from dynid.excite.collision import parse_box

    obstacles = tuple(parse_box(o) for o in args.obstacle or ())
    robot = load_robot(args.urdf, lock=lock_option(args.lock))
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
        margin=per_joint("margin", args.margin, joints),
        # inf: the whole range.
        span=per_joint("span", args.span, joints, allow_inf=True),
        center=per_joint("center", args.center, joints),
        position_limits=per_joint_pairs("position-limit", args.position_limit, joints),
        velocity_limit=per_joint("velocity-limit", args.velocity_limit, joints),
        acceleration_limit=per_joint("acceleration-limit", args.acceleration_limit, joints),
        torque_limit=per_joint("torque-limit", args.torque_limit, joints),
        velocity_fraction=args.velocity_fraction,
        torque_fraction=None if args.no_torque_limit else args.torque_fraction,
        armature=args.armature,
        friction=args.friction,
        terms=args.terms,
        payload=args.payload,
        torque_noise=per_joint("torque-noise", args.torque_noise, joints),
        start=per_joint("start", args.start, joints),
        floor=args.floor,
        obstacles=obstacles,
        collision=not args.no_collision,
        collision_margin=args.collision_margin,
        baseline=args.baseline,
        grid_points=args.grid_points,
        min_motion=args.min_motion,
    )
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
