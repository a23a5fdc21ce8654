r"""``dynid payload``: identify a payload from logs of a known robot carrying it; write the URDF.

Example::

    dynid payload --urdf robot_identified.urdf loaded.csv --link tool0 \
        --out robot_with_payload.urdf --report payload.json --robot-report report.json
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from dynid._util.io import check_not_input
from dynid.cli import COMMANDS
from dynid.cli.options import add_log_options, lock_option, reader_options
from dynid.exceptions import InputError
from dynid.filters.spec import FILTER_SPEC_HELP
from dynid.logs import LogOptions, parse_joint_map
from dynid.model.robot import load_robot
from dynid.payload import check_payload_link, identify_payload, write_payload_urdf

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``payload`` subcommand."""
    p = subparsers.add_parser(
        "payload",
        help=COMMANDS["payload"],
        description="Identify the mass, centre of mass and inertia of a payload fixed to a link "
        "from logs of the robot carrying it, the robot's own model known (e.g. identified before "
        "by `dynid identify` without the load): the torques the model leaves unexplained are "
        "fitted by the payload's 10 inertial parameters (physically consistent), the robot's "
        "rigid bodies and joint friction held fixed. Writes a copy of the URDF with the payload "
        "as a new link fixed to LINK (everything else unchanged) and optionally a JSON report.",
    )
    p.add_argument(
        "--urdf",
        "--model",
        dest="urdf",
        required=True,
        help="the robot without the payload: a URDF file (or an example-robot-data name)",
    )
    p.add_argument("logs", nargs="+", metavar="LOG", help="logs of the robot carrying the payload")
    p.add_argument("--link", required=True, help="the link the payload is fixed to")
    p.add_argument("--out", required=True, metavar="WITH_PAYLOAD.urdf", help="URDF to write")
    p.add_argument("--report", metavar="PAYLOAD.json", help="also write the result as JSON")
    p.add_argument(
        "--validate",
        action="extend",
        nargs="+",
        default=[],
        metavar="LOG",
        help="held-out logs of the loaded robot: report the torque fit with and without the "
        "payload",
    )
    p.add_argument(
        "--filter",
        default="auto",
        metavar="SPEC",
        help=f"derivative filter: {FILTER_SPEC_HELP} (default auto: chosen by rehearsing the "
        "identification on a synthetic copy of the logs)",
    )
    p.add_argument(
        "--robot-report",
        metavar="REPORT.json",
        help="the JSON report of the robot's identification (`dynid identify --report`): its "
        "joint terms a URDF cannot hold (torque offsets, load- and direction-dependent "
        "friction, armature) are kept too",
    )
    p.add_argument(
        "--name",
        default="payload",
        help="name of the payload's link in the written URDF (its joint: NAME_joint; default "
        "payload)",
    )
    add_log_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid payload``."""
    # Every file checked before any work: an error leaves nothing written.
    inputs = [*args.logs, *args.validate, *([args.robot_report] if args.robot_report else [])]
    for item in [*args.logs, *args.validate]:
        if not Path(item).exists():
            raise InputError(f"{item}: no such log file", file=item)
    if args.robot_report and not Path(args.robot_report).is_file():
        raise InputError(f"{args.robot_report}: no such robot report", file=args.robot_report)
    robot = load_robot(args.urdf, lock=lock_option(args.lock))
    if robot.model_path is None or robot.source_format != "urdf":
        raise InputError(
            f"{args.urdf}: --out writes a URDF with the payload: give the robot as a URDF file "
            "(an MJCF model cannot be copied into one)"
        )
    protected = [*inputs, str(robot.model_path)]
    targets = [Path(args.out), *([Path(args.report)] if args.report else [])]
    for target in targets:
        check_not_input(target, protected)
        if str(target.parent) and not target.parent.is_dir():
            raise InputError(
                f"{target}: directory {target.parent} does not exist; create it first",
                file=str(target),
            )
    if args.report:
        check_not_input(args.report, [args.out])
    check_payload_link(robot.model_path, args.link, args.name)
    result = identify_payload(
        robot,
        args.logs,
        args.link,
        validate=args.validate,
        filter=args.filter,
        robot_report=args.robot_report,
        inputs=LogOptions(
            reader=reader_options(args),
            joint_map=parse_joint_map(args.joint_map) if args.joint_map else None,
            max_gap=args.max_gap,
        ),
    )
    write_payload_urdf(
        robot.model_path, args.out, args.link, result, name=args.name, protect=inputs
    )
    if args.report:
        result.write_json(args.report)
    print("\n".join(result.lines()))
    written = [args.out, *([args.report] if args.report else [])]
    print(f"wrote {', '.join(written)}")
    return 0
