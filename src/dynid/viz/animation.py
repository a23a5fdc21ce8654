"""Self-contained HTML export of a log's motion: a meshcat animation that plays offline.

Pinocchio's ``MeshcatVisualizer`` has no animation export, so the key frames are written into a
``meshcat.animation.Animation`` directly: for every key frame and every visual geometry, the
*unscaled* world placement ``oMg`` (position and quaternion; three.js animation tracks carry no
scale, which is set once on each node instead). meshcat's ``static_html()`` then packs the scene,
the animation and the viewer's JavaScript into one HTML file.

Key times are the log's own sample times, at most ``fps`` per second, so the last key frame falls on
the last sample and the animation lasts exactly as long as the log. Between key frames three.js
interpolates positions linearly and orientations by slerp; ``thin`` drops the key frames that this
interpolation reproduces within a tolerance (a fixed base keeps two).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dynid._util.io import atomic_path, check_not_input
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
    meshcat,
    quaternions_from_rotations,
)

__all__ = ["animate", "frame_indices", "thin_keyframes", "write_html"]

#: Default key-frame tolerance of :func:`animate`: 0.1 mm in position, 0.1 mrad in orientation.
DEFAULT_THIN = 1e-4


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the samples used as animation frames: the first one in every 1/fps interval.

    Args:
        t: sample times, shape (K,) [s], increasing.
        fps: at most this many frames per second [1/s].

    Returns:
        Increasing sample indices, always including the first and the last sample.
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=int)
    # The small offset keeps samples that sit exactly on a frame boundary in their own interval
    # despite rounding (t = k/fps computed as a sum of steps).
    bucket = np.floor((t - t[0]) * fps + 1e-6).astype(np.int64)
    first = np.flatnonzero(np.r_[True, np.diff(bucket) > 0])
    if first[-1] != t.size - 1:
        first = np.r_[first, t.size - 1]
    return first


def _slerp(qa: np.ndarray, qb: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Spherical interpolation along the shorter arc, as three.js ``Quaternion.slerpFlat``."""
    dot = float(np.dot(qa, qb))
    if dot < 0.0:
        qb, dot = -qb, -dot
    s = s[:, None]
    if dot > 1.0 - 1e-12:
        out = qa + s * (qb - qa)
    else:
        theta = np.arccos(min(dot, 1.0))
        out = (np.sin((1.0 - s) * theta) * qa + np.sin(s * theta) * qb) / np.sin(theta)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _within(
    times: np.ndarray, pos: np.ndarray, quat: np.ndarray, a: int, c: int, tol: float
) -> bool:
    """Whether interpolating between keys a and c reproduces every frame in between within tol."""
    if c - a < 2:
        return True
    inner = slice(a + 1, c)
    s = (times[inner] - times[a]) / (times[c] - times[a])
    p = pos[a] + s[:, None] * (pos[c] - pos[a])
    if np.max(np.linalg.norm(p - pos[inner], axis=1)) > tol:
        return False
    qi = _slerp(quat[a], quat[c], s)
    # Rotation angle between unit quaternions from their chord, accurate near zero (arccos of
    # the dot product is not): |qi - qt| = 2 sin(angle / 4) for the nearer sign of qt.
    sign = np.where(np.sum(qi * quat[inner], axis=1) < 0.0, -1.0, 1.0)[:, None]
    chord = np.linalg.norm(qi - sign * quat[inner], axis=1)
    return bool(np.max(4.0 * np.arcsin(np.minimum(chord / 2.0, 1.0))) <= tol)


def thin_keyframes(times: np.ndarray, pos: np.ndarray, quat: np.ndarray, tol: float) -> np.ndarray:
    """Key frames to keep so that interpolation reproduces all frames within ``tol``.

    Greedy: from each kept key, the next key is pushed as far as interpolation between the two
    (linear in position, slerp in orientation, as three.js plays them) stays within ``tol`` at
    every frame in between (searched by doubling, then bisection).

    Args:
        times: frame times, shape (F,) [s].
        pos: positions, shape (F, 3) [m].
        quat: unit quaternions ``[x, y, z, w]``, shape (F, 4).
        tol: tolerance on the position error [m] and on the orientation error [rad]; 0 keeps
            every frame that is not an exact repetition.

    Returns:
        Increasing frame indices, including the first and the last.
    """
    n = int(np.asarray(times).size)
    if n <= 2:
        return np.arange(n)
    tol = max(float(tol), 1e-12)
    keep = [0]
    a = 0
    while a < n - 1:
        good, step = a + 1, 1
        bad = None
        while True:
            c = min(a + 2 * step, n - 1)
            if _within(times, pos, quat, a, c, tol):
                good = c
                if c == n - 1:
                    break
                step *= 2
            else:
                bad = c
                break
        if bad is not None:
            while bad - good > 1:
                mid = (good + bad) // 2
                if _within(times, pos, quat, a, mid, tol):
                    good = mid
                else:
                    bad = mid
        keep.append(good)
        a = good
    return np.asarray(keep)


def _continuous(quat: np.ndarray) -> np.ndarray:
    """Flip quaternion signs so that consecutive frames lie on the same hemisphere."""
    quat = quat.copy()
    for k in range(1, quat.shape[0]):
        if np.dot(quat[k], quat[k - 1]) < 0.0:
            quat[k] = -quat[k]
    return quat


def _add_tracks(
    anim: meshcat.animation.Animation,
    viewer: meshcat.visualizer.Visualizer,
    scene: RobotScene,
    robot: Robot,
    log: Log,
    fps: float,
    thin: float,
) -> np.ndarray:
    """Fill ``anim`` with the key frames of ``scene``'s geometries along ``log``.

    Returns:
        The positions of all geometries in all frames, shape (F * G, 3) [m] (to aim the camera).
    """
    q = joint_positions(robot, log)
    idx = frame_indices(log.t, fps)
    times = log.t[idx] - log.t[0]
    poses = geometry_poses(robot, q[idx], scene.geometry)
    for g, node in enumerate(scene.nodes):
        pos = poses[:, g, :3, 3]
        quat = _continuous(quaternions_from_rotations(poses[:, g, :3, :3]))
        for k in thin_keyframes(times, pos, quat, thin):
            # meshcat counts key times in frames of the clip's frame rate; fractional frames
            # place every key exactly on its sample time.
            frame = anim.at_frame(viewer, float(times[k] * fps))[node]
            frame.set_property("position", "vector3", [float(v) for v in pos[k]])
            frame.set_property("quaternion", "quaternion", [float(v) for v in quat[k]])
    return poses[:, :, :3, 3].reshape(-1, 3)


def animate(
    robot: Robot,
    log: Log,
    *,
    fps: float = 30.0,
    compare: Log | None = None,
    thin: float = DEFAULT_THIN,
    ghost_color: Sequence[float] = GHOST_COLOR,
    play: bool = True,
    title: str | None = None,
    mesh_files: bool = False,
) -> str:
    """A self-contained HTML page that plays the log's motion in meshcat, offline.

    Args:
        robot: the robot (its visual geometry is drawn; ``package://`` meshes are embedded).
        log: the log whose joint positions are played; it must hold all of the robot's joints.
        fps: at most this many key frames per second [1/s]; lower it for long logs.
        compare: a second log drawn as a translucent ghost of the same robot (for example the
            motion simulated with identified parameters); both logs start playing together.
        thin: key-frame tolerance: frames that interpolation reproduces within ``thin`` [m] in
            position and ``thin`` [rad] in orientation are dropped; 0 keeps all but repetitions.
        ghost_color: RGBA colour of the ghost, alpha < 1 for translucency.
        play: start playing when the page opens.
        title: page title (default: the log's source).
        mesh_files: embed the robot's mesh files (Collada keeps its materials, but meshcat 0.3.2
            drops parts of multi-material Collada meshes) instead of triangle meshes; see
            :func:`dynid.viz.scene.load_scene`.

    Returns:
        The HTML text (about 0.85 MB of viewer code plus the meshes and the key frames).

    Raises:
        InputError: if ``fps`` or ``thin`` is out of range.
        JointMismatchError: if a log lacks one of the robot's joints.
        SignalError: if a log is empty or holds non-finite positions.
        ModelError: if the robot's visual geometry cannot be loaded.
        VisualizationError: if the meshcat server fails.
    """
    if not np.isfinite(fps) or fps <= 0:
        raise InputError(f"fps must be a positive number of frames per second, got {fps!r}")
    if not np.isfinite(thin) or thin < 0:
        raise InputError(f"thin must be a tolerance >= 0 [m, rad], got {thin!r}")
    # Check the logs before starting a server.
    joint_positions(robot, log)
    if compare is not None:
        joint_positions(robot, compare)
    with MeshcatServer() as server:
        viewer = server.viewer
        anim = meshcat.animation.Animation(default_framerate=fps)
        scene = load_scene(server, robot, root="robot", mesh_files=mesh_files)
        points = _add_tracks(anim, viewer, scene, robot, log, fps, thin)
        if compare is not None:
            ghost = load_scene(server, robot, root="ghost", color=ghost_color)
            points = np.vstack(
                [points, _add_tracks(anim, viewer, ghost, robot, compare, fps, thin)]
            )
        aim_camera(server, points)
        server.request(viewer.set_animation, anim, play=play, repetitions=1)
        html = str(server.request(viewer.static_html))
    name = title if title is not None else (log.source or "log")
    return html.replace("<title>MeshCat</title>", f"<title>dynid: {_escape(name)}</title>", 1)


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def write_html(
    robot: Robot,
    log: Log,
    path: str | os.PathLike[str],
    *,
    inputs: Sequence[str | os.PathLike[str]] = (),
    fps: float = 30.0,
    compare: Log | None = None,
    thin: float = DEFAULT_THIN,
    ghost_color: Sequence[float] = GHOST_COLOR,
    play: bool = True,
    title: str | None = None,
    mesh_files: bool = False,
) -> Path:
    """Write :func:`animate`'s page to ``path``, atomically.

    Args:
        robot: the robot.
        log: the log to play.
        path: the ``.html`` file to write.
        inputs: input files that ``path`` must not overwrite.
        fps: as in :func:`animate`.
        compare: as in :func:`animate`.
        thin: as in :func:`animate`.
        ghost_color: as in :func:`animate`.
        play: as in :func:`animate`.
        title: as in :func:`animate`.
        mesh_files: as in :func:`animate`.

    Returns:
        The path written.
    """
    path = Path(path)
    check_not_input(path, inputs)
    html = animate(
        robot,
        log,
        fps=fps,
        compare=compare,
        thin=thin,
        ghost_color=ghost_color,
        play=play,
        title=title,
        mesh_files=mesh_files,
    )
    with atomic_path(path) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return path
