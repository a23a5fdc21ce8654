"""``dynid view``: play a log's motion in meshcat, live or as a self-contained HTML file."""

from __future__ import annotations

import argparse
import signal
import sys
import webbrowser
from pathlib import Path

from dynid._util.io import check_not_input
from dynid.cli import COMMANDS
from dynid.cli.options import add_lock_option, add_reader_options, lock_option, reader_options
from dynid.logs import name_by_position, read_log
from dynid.model.robot import load_robot
from dynid.viz import MeshcatServer, Terminated, play, write_html

__all__ = ["register", "run"]

#: How the live view reports the signal that stopped it (its exit code is 128 + the signal).
_STOPPED: dict[int, str] = {
    signal.SIGINT: "stopped by Ctrl-C",
    signal.SIGTERM: "stopped by SIGTERM",
}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``view`` subcommand."""
    p = subparsers.add_parser(
        "view",
        help=COMMANDS["view"],
        description="Play the joint trajectory of LOG on the robot in a meshcat viewer. Without "
        "--html: start a meshcat server, print its URL and play in real time (scaled by "
        "--speed), looping until Ctrl-C (exit code 130) or SIGTERM (143). With --html: write one "
        "self-contained HTML file with an animation of the whole log that plays offline in any "
        "browser.",
    )
    p.add_argument("log", help="log file (CSV, NPZ, UR RTDE record, ROS bag)")
    p.add_argument(
        "--urdf",
        required=True,
        help="robot: a URDF file, 'arm4' (bundled) or an example-robot-data name such as 'ur5'",
    )
    p.add_argument("--html", metavar="OUT.html", help="write a self-contained HTML animation")
    p.add_argument(
        "--speed", type=float, default=1.0, help="live playback speed (log s per wall s; 1.0)"
    )
    p.add_argument(
        "--compare",
        metavar="LOG2",
        help="second log of the same robot, shown as a translucent ghost (e.g. simulated motion)",
    )
    p.add_argument(
        "--fps", type=float, default=30.0, help="frames per second of the animation (30)"
    )
    p.add_argument(
        "--thin",
        type=float,
        default=1e-4,
        metavar="TOL",
        help="--html: drop key frames that interpolation reproduces within TOL metres and "
        "radians (1e-4; raise it, or lower --fps, to shrink the file of a long log)",
    )
    p.add_argument(
        "--mesh-files",
        action="store_true",
        help="embed the URDF's mesh files (keeps Collada materials; larger, and meshcat 0.3.2 "
        "drops parts of multi-material Collada meshes) instead of triangle meshes",
    )
    add_lock_option(p)
    add_reader_options(p)
    p.add_argument("--package-dir", action="append", help="directory for package:// URIs")
    p.add_argument("--open", action="store_true", help="open the viewer in the web browser")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid view``."""
    robot = load_robot(
        args.urdf, lock=lock_option(args.lock), package_dirs=tuple(args.package_dir or ())
    )
    reader = reader_options(args)
    log = name_by_position(read_log(args.log, reader), robot.joint_names)
    compare = read_log(args.compare, reader) if args.compare else None
    if compare is not None:
        compare = name_by_position(compare, robot.joint_names)
    if args.html:
        inputs = [args.log] + ([args.compare] if args.compare else [])
        if robot.model_path is not None:
            inputs.append(str(robot.model_path))
        check_not_input(args.html, inputs)
        out = write_html(
            robot,
            log,
            args.html,
            inputs=inputs,
            fps=args.fps,
            compare=compare,
            thin=args.thin,
            mesh_files=args.mesh_files,
        )
        size = Path(out).stat().st_size
        print(
            f"dynid view: wrote {out} ({size / 1e6:.2f} MB, {log.duration:g} s of motion); "
            "open it in a browser"
        )
        if args.open:
            webbrowser.open(Path(out).resolve().as_uri())
        return 0

    def _open(server: MeshcatServer) -> None:
        if args.open:
            webbrowser.open(server.url)

    try:
        result = play(
            robot,
            log,
            speed=args.speed,
            compare=compare,
            fps=args.fps,
            mesh_files=args.mesh_files,
            on_start=_open,
        )
    except KeyboardInterrupt as err:  # before playback started; the server is shut down
        signum = signal.SIGTERM if isinstance(err, Terminated) else signal.SIGINT
        print(f"dynid view: {_STOPPED[signum]} during start-up", file=sys.stderr)
        return 128 + signum
    how = "stopped" if result.signum is None else _STOPPED[result.signum]
    print(
        f"dynid view: {how} after {result.wall_time:.1f} s ({result.log_time:.1f} s of log); "
        "meshcat server shut down"
    )
    return 0 if result.signum is None else 128 + result.signum
