"""Live view: play a log in a meshcat viewer in real time, looping until stopped.

The robot's placements are sent to a meshcat server about ``fps`` times per second; the log time
follows the wall clock scaled by ``speed``. Playback ends on Ctrl-C, when a ``stop`` event is set,
or after one pass with ``loop=False``; the server process is then killed and waited for, so that
no server outlives the view (meshcat 0.3.2's ``Visualizer.close()`` does not do that).
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TextIO

import numpy as np

from dynid.exceptions import InputError
from dynid.logs.base import Log
from dynid.robot import Robot
from dynid.viz.scene import (
    GHOST_COLOR,
    MeshcatServer,
    RobotScene,
    aim_camera,
    geometry_poses,
    joint_positions,
    load_scene,
)

__all__ = ["Playback", "play"]


@dataclass(frozen=True)
class Playback:
    """What a live view did.

    Attributes:
        frames: number of robot poses sent to the viewer.
        wall_time: time from the first pose to the end [s].
        log_time: log time played, ``speed * wall_time`` (not wrapped at the end of the log) [s].
        url: the address the viewer was served at.
        interrupted: True if playback ended on Ctrl-C.
    """

    frames: int
    wall_time: float
    log_time: float
    url: str
    interrupted: bool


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

    Prints the viewer's URL, then loops over the log until Ctrl-C (or ``stop`` is set, or after one
    pass with ``loop=False``) and shuts the meshcat server down.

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
        A :class:`Playback` summary.

    Raises:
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
    with MeshcatServer() as server:
        scene = load_scene(server, robot, "robot", mesh_files=mesh_files)
        tracks = [_Track(server, scene, robot, log)]
        if compare is not None:
            ghost = load_scene(server, robot, "ghost", color=ghost_color)
            tracks.append(_Track(server, ghost, robot, compare))
        # Aim the camera at the reach of about 50 poses of each log.
        sampled = [tr.q[:: max(1, len(tr.q) // 50)] for tr in tracks]
        aim_camera(server, np.vstack([geometry_poses(robot, q)[:, :, :3, 3] for q in sampled]))
        for track in tracks:
            track.show(0.0)
        print(f"dynid view: open {server.url} in a browser (Ctrl-C to stop)", file=out, flush=True)
        if on_start is not None:
            on_start(server)
        return _run(server, tracks, speed, fps, loop, stop)


def _run(
    server: MeshcatServer,
    tracks: list[_Track],
    speed: float,
    fps: float,
    loop: bool,
    stop: threading.Event | None,
) -> Playback:
    duration = max(track.duration for track in tracks)
    period = 1.0 / fps
    frames = 0
    interrupted = False
    start = time.monotonic()
    try:
        while stop is None or not stop.is_set():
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
    except KeyboardInterrupt:
        interrupted = True
    wall = time.monotonic() - start
    return Playback(
        frames=frames,
        wall_time=wall,
        log_time=min(wall * speed, duration) if not loop else wall * speed,
        url=server.url,
        interrupted=interrupted,
    )
