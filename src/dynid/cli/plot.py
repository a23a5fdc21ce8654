"""``dynid plot``: joint waveforms of a log (positions and torques) as an image."""

from __future__ import annotations

import argparse
from pathlib import Path

from dynid._util.io import check_not_input
from dynid._util.optional import require
from dynid.cli import COMMANDS
from dynid.cli.options import add_lock_option, add_reader_options, lock_option, reader_options
from dynid.exceptions import InputError
from dynid.logs import name_by_position, read_log
from dynid.model.robot import load_robot
from dynid.plots._figure import figure, save_figure
from dynid.plots.trajectories import plot_waveforms

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``plot`` subcommand."""
    p = subparsers.add_parser(
        "plot",
        help=COMMANDS["plot"],
        description="Write OUT/waveforms.<format>: the joint positions (as the paper's Fig. 4) "
        "and torques of LOG against time. With --urdf, joints follow the robot's order and its "
        "position limits are drawn where the motion comes near them.",
    )
    p.add_argument("log", help="log file (CSV, NPZ, UR RTDE record, ROS bag)")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="directory for the image (created if missing)"
    )
    p.add_argument(
        "--urdf", help="robot: a URDF file, 'arm4' or an example-robot-data name (optional)"
    )
    add_lock_option(p)
    add_reader_options(p)
    p.add_argument(
        "--quantities",
        default="q,tau",
        help="comma-separated signals: q, dq, ddq, tau, q_true, tau_true (default q,tau)",
    )
    p.add_argument("--format", choices=("png", "svg", "pdf"), default="png")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid plot``."""
    require(figure)  # without matplotlib, before any work
    out_dir = Path(args.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: --out must be a directory", file=str(out_dir))
    if args.lock and not args.urdf:
        raise InputError("--lock removes joints of the robot: give it with --urdf")
    log = read_log(args.log, reader_options(args))
    robot = load_robot(args.urdf, lock=lock_option(args.lock)) if args.urdf else None
    if robot is not None:
        log = name_by_position(log, robot.joint_names)
    path = out_dir / f"waveforms.{args.format}"
    check_not_input(path, [args.log])
    quantities = [q.strip() for q in args.quantities.split(",") if q.strip()]
    fig = plot_waveforms(log, quantities=quantities, robot=robot, title=Path(args.log).name)
    out_dir.mkdir(parents=True, exist_ok=True)  # once there is something to write into it
    save_figure(fig, path)
    print(f"dynid plot: wrote {path}")
    return 0
