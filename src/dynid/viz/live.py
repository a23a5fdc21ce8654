"""Live view: play a log in a meshcat viewer in real time, looping until stopped.

The robot's placements are sent to a meshcat server about ``fps`` times per second; the log time
follows the wall clock scaled by ``speed``. Playback ends on Ctrl-C (SIGINT) or SIGTERM, when a
``stop`` event is set, or after one pass with ``loop=False``; the server process is then killed
and waited for, so that no server outlives the view (meshcat 0.3.2's ``Visualizer.close()`` does
not do that). A signal during start-up stops the view the same way, before playback.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TextIO

import numpy as np

from dynid.exceptions import InputError
from dynid.logs.base import Log
from dynid.model.robot import Robot
from dynid.viz.scene import (
    GHOST_COLOR,
    MeshcatServer,
    RobotScene,
    aim_camera,
    geometry_poses,
    joint_positions,
    load_scene,
)

__all__ = ["Playback", "Terminated", "play"]


class Terminated(KeyboardInterrupt):
    """SIGTERM during a live view's start-up (:func:`play` catches it once the URL is shown).

    A ``KeyboardInterrupt``, so that code that cleans up after Ctrl-C cleans up after SIGTERM too.
    """


@dataclass(frozen=True)
class Playback:
    """What a live view did.

    Attributes:
        frames: number of robot poses sent to the viewer.
        wall_time: time from the first pose to the end [s].
        log_time: log time played, ``speed * wall_time`` (not wrapped at the end of the log) [s].
        url: the address the viewer was served at.
        interrupted: True if playback ended on a signal (Ctrl-C or SIGTERM).
        signum: the signal that ended playback (``signal.SIGINT`` or ``signal.SIGTERM``), or None.
    """

    frames: int
    wall_time: float
    log_time: float
    url: str
    interrupted: bool
    signum: int | None = None


class _StopSignals:
    """SIGINT and SIGTERM as a stop flag plus an exception, while a live view runs.

    In the main thread, while active, the handlers replace Python's default ones (a SIGINT or
    SIGTERM that is ignored, or handled by the caller, is left alone): the first signal sets
    :attr:`received` and raises ``KeyboardInterrupt`` (SIGINT) or :class:`Terminated` (SIGTERM);
    later ones are ignored, so that a second Ctrl-C cannot break off the shutdown. After
    :meth:`defer`, the first signal is only recorded, and raised when the context exits.
    """

    def __init__(self) -> None:
        self.received: int | None = None
        self._raised = False
        self._deferred = False
        self._saved: dict[int, object] = {}

    def __enter__(self) -> _StopSignals:
        if threading.current_thread() is threading.main_thread():
            for signum, default in (
                (signal.SIGINT, signal.default_int_handler),
                (signal.SIGTERM, signal.SIG_DFL),
            ):
                if signal.getsignal(signum) is default:
                    self._saved[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        for signum, handler in self._saved.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]
        if exc_type is None and self.received is not None and not self._raised:
            self._raised = True
            raise _exception(self.received)

    @property
    def stopped(self) -> bool:
        """Whether a signal has arrived."""
        return self.received is not None

    def defer(self) -> None:
        """From now on, record the first signal without raising it (until the context exits)."""
        self._deferred = True

    def _handle(self, signum: int, frame: object) -> None:
        if self.received is not None:
            return
        self.received = signum
        if not self._deferred:
            self._raised = True
            raise _exception(signum)


def _exception(signum: int) -> KeyboardInterrupt:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


class _Track:
    """One robot in the view: its scene and its log, sampled at any time by interpolation."""

    def __init__(self, server: MeshcatServer, scene: RobotScene, robot: Robot, log: Log) -> None:
        self.server = server
        self.scene = scene
        self.robot = robot
        self.t = log.t - log.t[0]
        self.q = joint_positions(robot, log)
        self.scale = np.ones((len(scene.nodes), 4))
        self.scale[:, :3] = scene.scales

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def positions(self, t: float) -> np.ndarray:
        """Joint positions at log time ``t`` [s] (held at the ends), linear between samples."""
        return np.array([np.interp(t, self.t, col) for col in self.q.T])

    def show(self, t: float) -> None:
        poses = geometry_poses(self.robot, self.positions(t)[None], self.scene.geometry)[0]
        viewer = self.server.viewer
        for node, pose, scale in zip(self.scene.nodes, poses, self.scale, strict=True):
            # A transform sets position, orientation and scale together, so the mesh scale that
            # the HTML export keeps as a node property must be part of it here.
            self.server.request(viewer[node].set_transform, pose * scale[None, :])


def play(
    robot: Robot,
    log: Log,
    speed: float = 1.0,
    compare: Log | None = None,
    *,
    fps: float = 30.0,
    loop: bool = True,
    stop: threading.Event | None = None,
    on_start: Callable[[MeshcatServer], None] | None = None,
    ghost_color: Sequence[float] = GHOST_COLOR,
    mesh_files: bool = False,
    out: TextIO | None = None,
) -> Playback:
    """Play the log's motion live in a meshcat viewer, in real time scaled by ``speed``.

    Prints the viewer's URL, then loops over the log until Ctrl-C or SIGTERM (or ``stop`` is set,
    or after one pass with ``loop=False``) and shuts the meshcat server down. Called from the main
    thread, it handles SIGINT and SIGTERM itself while it runs (unless they are ignored or have
    handlers of the caller's) and restores the handlers before it returns.

    Args:
        robot: the robot.
        log: the log whose joint positions are played.
        speed: log seconds per wall-clock second (2.0 plays twice as fast).
        compare: a second log shown as a translucent ghost of the same robot; both logs start
            together, and the shorter one holds its last pose until the longer one ends.
        fps: poses sent per second of wall-clock time [1/s].
        loop: start over at the end of the (longer) log; False stops after one pass.
        stop: an event that ends playback when set (for use from another thread).
        on_start: called with the running server once the robot is loaded, before playback.
        ghost_color: RGBA colour of the ghost.
        mesh_files: embed mesh files instead of triangle meshes (see
            :func:`dynid.viz.scene.load_scene`).
        out: where to print the URL (default: standard output).

    Returns:
        A :class:`Playback` summary; a signal from the printing of the URL on ends playback
        (see ``signum``).

    Raises:
        KeyboardInterrupt: on Ctrl-C before the URL is printed (the server is shut down).
        Terminated: on SIGTERM before the URL is printed (the server is shut down).
        InputError: if ``speed`` or ``fps`` is not a positive number.
        JointMismatchError: if a log lacks one of the robot's joints.
        VisualizationError: if the meshcat server fails.
    """
    for name, value in (("speed", speed), ("fps", fps)):
        if not np.isfinite(value) or value <= 0:
            raise InputError(f"{name} must be a positive number, got {value!r}")
    joint_positions(robot, log)
    if compare is not None:
        joint_positions(robot, compare)
    out = sys.stdout if out is None else out
    with _StopSignals() as signals:
        server: MeshcatServer | None = None
        try:
            server = MeshcatServer()
            scene = load_scene(server, robot, "robot", mesh_files=mesh_files)
            tracks = [_Track(server, scene, robot, log)]
            if compare is not None:
                ghost = load_scene(server, robot, "ghost", color=ghost_color)
                tracks.append(_Track(server, ghost, robot, compare))
            # Aim the camera at the reach of about 50 poses of each log.
            sampled = [tr.q[:: max(1, len(tr.q) // 50)] for tr in tracks]
            points = np.vstack([geometry_poses(robot, q)[:, :, :3, 3] for q in sampled])
            aim_camera(server, points)
            for track in tracks:
                track.show(0.0)

            def announce(server: MeshcatServer = server) -> None:
                print(f"dynid view: open {server.url} in a browser (Ctrl-C to stop)", file=out)
                out.flush()
                if on_start is not None:
                    on_start(server)

            return _run(server, tracks, speed, fps, loop, stop, signals, announce)
        finally:
            # No signal may break off the shutdown; one that arrives now is raised after it.
            try:
                signals.defer()
            finally:
                if server is not None:
                    server.close()


def _run(
    server: MeshcatServer,
    tracks: list[_Track],
    speed: float,
    fps: float,
    loop: bool,
    stop: threading.Event | None,
    signals: _StopSignals,
    announce: Callable[[], None],
) -> Playback:
    """Play until stopped; a signal from the announcement of the URL on ends playback."""
    duration = max(track.duration for track in tracks)
    period = 1.0 / fps
    frames = 0
    signum: int | None = None
    start = time.monotonic()
    try:
        announce()
        start = time.monotonic()
        # The flag as well as the exception: playback cannot go on after a signal even if
        # something on the way swallowed the exception.
        while not signals.stopped and (stop is None or not stop.is_set()):
            played = (time.monotonic() - start) * speed
            t = played % duration if (loop and duration > 0) else min(played, duration)
            for track in tracks:
                track.show(t)
            frames += 1
            if not loop and played >= duration:
                break
            # Sleep to the next tick of the wall clock, so slow frames do not slow the log time.
            delay = period - ((time.monotonic() - start) % period)
            if stop is not None:
                stop.wait(delay)
            else:
                time.sleep(delay)
    except KeyboardInterrupt as err:
        signum = signal.SIGTERM if isinstance(err, Terminated) else signal.SIGINT
    if signum is None and signals.received is not None:
        signum = signals.received
    wall = time.monotonic() - start
    return Playback(
        frames=frames,
        wall_time=wall,
        log_time=min(wall * speed, duration) if not loop else wall * speed,
        url=server.url,
        interrupted=signum is not None,
        signum=None if signum is None else int(signum),
    )
