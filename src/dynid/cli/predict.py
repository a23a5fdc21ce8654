r"""``dynid predict``: the torques a model predicts along a log, and their errors.

Example::

    dynid predict --model robot_identified.urdf held_out.csv --out prediction.csv \
        --report prediction.json
"""

from __future__ import annotations

import argparse

from dynid.cli import COMMANDS
from dynid.cli.gains import add_drive_gain_options, drive_gain_values
from dynid.cli.options import add_log_options, lock_option, reader_options
from dynid.filters.spec import FILTER_SPEC_HELP
from dynid.logs import LogOptions, parse_joint_map
from dynid.model.robot import load_robot
from dynid.workflow.predict import predict

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``predict`` subcommand."""
    p = subparsers.add_parser(
        "predict",
        help=COMMANDS["predict"],
        description="Predict the joint torques along LOG with the model (any URDF or MJCF: one "
        "dynid identify wrote, with every identified joint term, or an input model), filtered "
        "as dynid identify filters its logs. Writes the predicted torques (and the residual, "
        "measured - predicted, where the log has torques) as a dynid log CSV and prints the "
        "per-joint and overall errors; on a held-out log of an identification they are the "
        "figures of its report.",
    )
    p.add_argument(
        "--model",
        "--urdf",
        dest="model",
        required=True,
        help="the model: a URDF or MJCF file, 'arm4' or an example-robot-data name",
    )
    p.add_argument("log", metavar="LOG", help="the log (.csv, .npz, ROS bag)")
    p.add_argument("--out", required=True, metavar="PRED.csv", help="prediction CSV to write")
    p.add_argument("--report", metavar="REPORT.json", help="also write the figures as JSON")
    p.add_argument(
        "--filter",
        default=None,
        metavar="SPEC",
        help=f"derivative filter: {FILTER_SPEC_HELP} (default: the one the model file records, "
        "as dynid identify writes it; else harris with about 80 ms half-width, order 4)",
    )
    add_log_options(p)
    add_drive_gain_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid predict``."""
    robot = load_robot(args.model, lock=lock_option(args.lock))
    inputs = LogOptions(
        reader=reader_options(args),
        joint_map=parse_joint_map(args.joint_map) if args.joint_map else None,
        max_gap=args.max_gap,
        drive_gains=drive_gain_values(args, robot.joint_names),
    )
    report = predict(
        robot, args.log, filter=args.filter, out=args.out, report=args.report, inputs=inputs
    )
    print(report.table())
    return 0
