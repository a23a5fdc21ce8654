r"""``dynid simulate``: closed-loop simulation of a URDF robot under PD control, written as a log.

Example::

    dynid simulate --urdf models/arm4.urdf --out log.csv --duration 20 --excitation steps \
        --bits 16 --noise 1 --seed 0
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path
from typing import Any

from dynid._util.io import check_not_input
from dynid.cli import COMMANDS
from dynid.cli.options import (
    add_lock_option,
    add_per_joint_option,
    lock_option,
    per_joint,
)
from dynid.exceptions import InputError
from dynid.logs import Log, write_log
from dynid.model.robot import JointValues, Robot, load_robot
from dynid.simulation.control import CONTROLLERS, PD
from dynid.simulation.measurement import Measurement
from dynid.simulation.setpoints import Setpoint, TrajectorySetpoint
from dynid.simulation.simulator import RK4, default_setpoint, simulate

__all__ = ["register", "run"]


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number or a comma-separated list of numbers"
        ) from None


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = subparsers.add_parser(
        "simulate",
        help=COMMANDS["simulate"],
        description="Simulate a fixed-base URDF robot in closed loop under the PD law of the "
        "paper's eq. (24) (Pinocchio ABA, RK4 at --dt), sensors quantised and noisy, and write "
        "the log: t, q_<joint>, tau_<joint> and the truth columns dq_, ddq_, qtrue_, tautrue_.",
    )
    _add_run_options(p)
    _add_integrator_options(p)
    _add_setpoint_options(p.add_argument_group("set-point"))
    _add_controller_options(p.add_argument_group("controller"))
    _add_measurement_options(p.add_argument_group("measurement"))
    p.add_argument("--seed", type=int, default=0, help="seed of the excitation and the noise")
    p.set_defaults(func=run)


def _add_run_options(p: argparse.ArgumentParser) -> None:
    """The robot, the output log and the simulated time."""
    p.add_argument(
        "--urdf",
        default="arm4",
        help="URDF file, 'arm4' (bundled, default) or an example-robot-data name (e.g. ur5)",
    )
    add_lock_option(p, "from the model (e.g. a gripper finger)")
    p.add_argument("--out", required=True, help="output log, .csv or .npz")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated time [s] (default 20, or the --setpoint file's duration)",
    )
    p.add_argument("--dt", type=float, default=1e-3, help="sampling period [s] (default 0.001)")


def _add_integrator_options(p: argparse.ArgumentParser) -> None:
    """The RK4 step length (:class:`~dynid.simulation.simulator.RK4`)."""
    p.add_argument(
        "--substeps",
        type=int,
        default=None,
        help="RK4 steps per sample (default 1, or more where the closed loop is too stiff for "
        "one: a light link under high gains)",
    )
    p.add_argument(
        "--samples-per-step",
        type=int,
        default=None,
        metavar="N",
        help="samples spanned by one RK4 step, the states in between by quintic Hermite "
        "interpolation, each with its own ABA acceleration (default: up to 4, from the closed "
        "loop's stiffest mode; N > 1 needs the continuous controller, no gravity feed-forward, "
        "no Coulomb friction and one substep)",
    )


def _add_setpoint_options(g: argparse._ArgumentGroup) -> None:
    """The default excitation, or a trajectory file."""
    g.add_argument(
        "--excitation",
        choices=("steps", "fourier"),
        default="steps",
        help="default set-point: the paper's low-passed delayed steps, or a multisine",
    )
    g.add_argument(
        "--setpoint",
        metavar="TRAJ.csv",
        help="trajectory CSV (t, q_<joint>[, dq_, ddq_]) used as the set-point instead",
    )
    add_per_joint_option(g, "--amplitude", "largest deviation from the centre [rad]")
    add_per_joint_option(g, "--center", "centre of the excitation [rad] (default mid-range)")
    g.add_argument(
        "--cutoff",
        type=float,
        default=25.0,
        help="steps: limit frequency of the low-pass [rad/s] (default 25 = paper's 0.025 rad "
        "per 1 ms sample)",
    )
    g.add_argument(
        "--period",
        type=float,
        help="steps: time between two steps of a joint [s] (default min(4, duration/3); "
        "--period equal to --duration gives the paper's single delayed step per joint)",
    )
    g.add_argument("--harmonics", type=int, help="fourier: number of harmonics")
    g.add_argument(
        "--max-frequency",
        type=float,
        default=6.0,
        help="fourier: highest harmonic [rad/s] (default 6)",
    )


def _add_controller_options(c: argparse._ArgumentGroup) -> None:
    """The PD law (:class:`~dynid.simulation.control.PD`)."""
    c.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="continuous",
        help="continuous PD law, or torque computed at each sample and held (ZOH)",
    )
    add_per_joint_option(c, "--kp", "proportional gains [N·m/rad] (default: scaled to the robot)")
    add_per_joint_option(c, "--kd", "derivative gains [N·m·s/rad] (default: scaled to the robot)")
    c.add_argument(
        "--natural-frequency",
        type=float,
        default=None,
        help="closed-loop natural frequency of the default gains [rad/s] (default 5)",
    )
    c.add_argument(
        "--damping-ratio",
        type=float,
        default=None,
        help="damping ratio of the default gains (default 0.5)",
    )
    c.add_argument("--gravity-feedforward", action="store_true", help="add g(q) to the PD torque")


def _add_measurement_options(m: argparse._ArgumentGroup) -> None:
    """The sensors (:class:`~dynid.simulation.measurement.Measurement`)."""
    m.add_argument(
        "--bits", type=int, default=16, help="A/D resolution (default 16; 0 = no quantisation)"
    )
    m.add_argument("--noise", type=float, default=1.0, help="noise σ in LSB (default 1; 0 = none)")
    m.add_argument("--position-noise", type=float, help="position noise σ [rad] (overrides)")
    m.add_argument("--torque-noise", type=float, help="torque noise σ [N·m] (overrides)")
    m.add_argument(
        "--position-range",
        type=_floats,
        default=None,
        metavar="LO,HI",
        help="position converter range [rad] (default -pi,pi; write --position-range=-4,4)",
    )
    m.add_argument(
        "--torque-range",
        type=_floats,
        default=None,
        metavar="LO,HI",
        help="torque converter range [N·m] (default ± each joint's effort limit)",
    )


def _pair(name: str, values: list[float] | None) -> tuple[float, float] | None:
    if values is None:
        return None
    if len(values) != 2:
        raise InputError(f"--{name} needs two values LO,HI, got {len(values)}")
    return (values[0], values[1])


def _setpoint(
    args: argparse.Namespace, robot: Robot, kp: JointValues | None
) -> tuple[Setpoint, float | None]:
    """The set-point and the duration to simulate (``None``: the trajectory file's)."""
    joints = robot.joint_names
    if args.setpoint:
        return TrajectorySetpoint.from_csv(args.setpoint, joints), args.duration
    duration = 20.0 if args.duration is None else args.duration
    options: dict[str, object] = {
        "center": per_joint("center", args.center, joints),
        "amplitude": per_joint("amplitude", args.amplitude, joints),
    }
    if args.excitation == "steps":
        # The step sizes respect the torque budget of the gains they are simulated with.
        options.update(
            cutoff=args.cutoff,
            period=args.period,
            kp=kp,
            natural_frequency=args.natural_frequency,
        )
    else:
        options.update(harmonics=args.harmonics, max_frequency=args.max_frequency)
    return default_setpoint(robot, args.excitation, duration, seed=args.seed, **options), duration


def _controller(args: argparse.Namespace, kp: JointValues | None, kd: JointValues | None) -> PD:
    tuning: dict[str, Any] = {}
    if args.natural_frequency is not None:
        tuning["natural_frequency"] = args.natural_frequency
    if args.damping_ratio is not None:
        tuning["damping_ratio"] = args.damping_ratio
    return PD(
        kp=kp,
        kd=kd,
        gravity_feedforward=args.gravity_feedforward,
        held=args.controller == "discrete",
        **tuning,
    )


def _measurement(args: argparse.Namespace) -> Measurement:
    prange = _pair("position-range", args.position_range)
    return Measurement(
        bits=args.bits,
        position_range=(-math.pi, math.pi) if prange is None else prange,
        torque_range=_pair("torque-range", args.torque_range),
        noise=args.noise,
        position_noise=args.position_noise,
        torque_noise=args.torque_noise,
    )


def run(args: argparse.Namespace) -> int:
    """Run ``dynid simulate``."""
    inputs = [args.urdf] + ([args.setpoint] if args.setpoint else [])
    check_not_input(args.out, inputs)
    if not str(args.out).lower().endswith((".csv", ".npz")):
        raise InputError(f"{args.out}: unknown log format; use a .csv or .npz file", file=args.out)
    robot = load_robot(args.urdf, lock=lock_option(args.lock))
    kp = per_joint("kp", args.kp, robot.joint_names)
    kd = per_joint("kd", args.kd, robot.joint_names)
    setpoint, duration = _setpoint(args, robot, kp)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = simulate(
            robot,
            setpoint,
            duration,
            dt=args.dt,
            controller=_controller(args, kp, kd),
            integrator=RK4(substeps=args.substeps, samples_per_step=args.samples_per_step),
            measurement=_measurement(args),
            seed=args.seed,
        )
    for w in caught:
        print(f"dynid simulate: warning: {w.message}", file=sys.stderr)
    path = write_log(log, args.out)
    print(_summary(log, path, args))
    return 0


def _summary(log: Log, path: Path, args: argparse.Namespace) -> str:
    """The line ``dynid simulate`` prints: what was written and how it was simulated."""
    meta = log.meta
    span, substeps = meta["samples_per_step"], meta["substeps"]
    stiff = f"stiffest closed-loop mode {meta['fastest_mode']:.0f} rad/s"
    rk4 = (
        f"RK4 over {span} samples per step"
        if span > 1
        else f"RK4 with {substeps} substeps per sample ({stiff})"
        if substeps > 1
        else "RK4 per sample"
    )
    return (
        f"wrote {path}: {log.n_samples} samples x {log.n_joints} joints "
        f"({', '.join(log.joint_names)}), {meta['duration']:g} s simulated in "
        f"{meta['wall_time']:.2f} s ({meta['real_time_factor']:.0f}x real time), "
        f"{meta['controller']} PD, {rk4}, {args.bits}-bit, noise {args.noise:g} LSB"
    )
