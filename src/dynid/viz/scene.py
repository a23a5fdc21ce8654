"""Shared machinery of the meshcat views: the server, the robot's geometry, its placements.

meshcat 0.3.2 runs its viewer as a subprocess (a tornado web server fed through ZeroMQ) that even
the HTML export needs, and its ``Visualizer.close()`` is broken: :class:`MeshcatServer` starts that
process itself, owns it from the moment it exists and kills it on :meth:`~MeshcatServer.close`.
Geometry is loaded by Pinocchio's ``MeshcatVisualizer``; placements come from Pinocchio's forward
kinematics.
"""

from __future__ import annotations

import contextlib
import os
import re
import selectors
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import IO, ParamSpec, TypeVar

import numpy as np
import pinocchio as pin
import zmq

from dynid.exceptions import ModelError, SignalError, VisualizationError
from dynid.logs.base import Log
from dynid.model.robot import Robot

# meshcat is imported here for the whole package (dynid.viz.animation takes it from here), so that
# its import-time noise is silenced once: meshcat 0.3.2 imports a pyzmq module deprecated since
# pyzmq 17.
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", "zmq.eventloop.ioloop", DeprecationWarning)
    import meshcat
    import meshcat.animation
    import meshcat.visualizer
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import hasMeshFileInfo

_P = ParamSpec("_P")
_R = TypeVar("_R")

__all__ = [
    "GHOST_COLOR",
    "MeshcatServer",
    "RobotScene",
    "aim_camera",
    "geometry_poses",
    "joint_positions",
    "load_scene",
    "quaternions_from_rotations",
]

#: RGBA colour of the translucent ghost robot of ``--compare`` (opacity 0.35).
GHOST_COLOR: tuple[float, float, float, float] = (0.25, 0.55, 1.0, 0.35)

#: How long the server may take to start, and a request to answer, before it counts as dead [s].
SERVER_TIMEOUT = 60.0

#: The server process: meshcat's own server module, plus a thread that ends the process as soon as
#: its standard input (a pipe from the process that started it) reaches end-of-file. The pipe's
#: write end closes when that process closes the server or dies in any way (even by SIGKILL), and
#: when a half-started ``Popen`` object is dropped, so no server can outlive its owner.
_LAUNCHER = """\
import os, runpy, sys, threading

def _watch():
    try:
        while os.read(0, 4096):
            pass
    finally:
        os._exit(0)

threading.Thread(target=_watch, daemon=True).start()
runpy.run_module("meshcat.servers.zmqserver", run_name="__main__", alter_sys=True)
"""


class MeshcatServer:
    """A meshcat server subprocess and a ``meshcat.Visualizer`` connected to it.

    Use it as a context manager (or call :meth:`close`): closing kills the server process and
    waits for it, which meshcat 0.3.2's own ``Visualizer.close()`` fails to do. The process is
    owned from the moment it is started: an exception or a signal during start-up kills it too,
    and it ends by itself when the process that started it dies (see ``_LAUNCHER``).

    Attributes:
        viewer: the connected ``meshcat.Visualizer``.
    """

    def __init__(self, timeout: float = SERVER_TIMEOUT) -> None:
        """Start the server (it picks free ports from 6000 (ZeroMQ) and 7000 (web)).

        Args:
            timeout: seconds the server may take to start, and a request to answer [s].

        Raises:
            VisualizationError: if the server does not start.
        """
        self._proc: subprocess.Popen[bytes] | None = None
        self._socket: zmq.Socket | None = None
        self._drains: list[threading.Thread] = []
        try:
            self._proc = _start_server()
            zmq_url, web_url = _read_urls(self._proc, timeout)
            # A window like the one meshcat.Visualizer() makes, on the server started here (its
            # __init__ would start a server of its own).
            window = meshcat.visualizer.ViewerWindow.__new__(meshcat.visualizer.ViewerWindow)
            window.server_proc, window.zmq_url, window.web_url = self._proc, zmq_url, web_url
            window.connect_zmq()
            self._socket = window.zmq_socket
            self._socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
            self._socket.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
            self.viewer = meshcat.Visualizer(window=window)
            # The server logs every browser connection to its stderr pipe, which nobody reads:
            # drain it so that a long live session cannot fill the pipe and block the server.
            for stream in (self._proc.stdout, self._proc.stderr):
                if stream is not None:
                    thread = threading.Thread(target=_drain, args=(stream,), daemon=True)
                    thread.start()
                    self._drains.append(thread)
        except BaseException:
            self.close()
            raise

    @property
    def url(self) -> str:
        """Address of the viewer page (``http://127.0.0.1:<port>/static/``)."""
        return str(self.viewer.url())

    @property
    def pid(self) -> int:
        """Process id of the server subprocess."""
        assert self._proc is not None
        return int(self._proc.pid)

    @property
    def running(self) -> bool:
        """Whether the server process is still alive."""
        return self._proc is not None and self._proc.poll() is None

    def request(self, func: Callable[_P, _R], *args: _P.args, **kwargs: _P.kwargs) -> _R:
        """Call ``func(*args, **kwargs)``, which talks to the server, turning timeouts into errors.

        Raises:
            VisualizationError: if the server does not answer within the timeout.
        """
        try:
            return func(*args, **kwargs)
        except zmq.ZMQError as err:
            code = None if self._proc is None else self._proc.returncode
            state = "running" if self.running else f"exited with code {code}"
            raise VisualizationError(
                f"the meshcat server did not answer ({err}; server {state})"
            ) from err

    def close(self) -> None:
        """Kill the server process, wait for it and close the connection (idempotent)."""
        if self._socket is not None:
            self._socket.close(linger=0)
        proc = self._proc
        if proc is None:
            return
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        for thread in self._drains:
            thread.join(timeout=5.0)
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _start_server() -> subprocess.Popen[bytes]:
    """Start meshcat's server under ``_LAUNCHER``, in a session of its own like meshcat does.

    Its own session keeps a terminal's Ctrl-C away from it: the owner decides when it ends.
    """
    env = dict(os.environ)
    # Where meshcat was imported from, as meshcat itself does (it may be on a sys.path entry
    # added at run time, as in Colab).
    site = os.path.dirname(os.path.dirname(os.path.abspath(meshcat.__file__)))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (site, env.get("PYTHONPATH")) if p)
    try:
        return subprocess.Popen(
            [sys.executable, "-u", "-c", _LAUNCHER],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            start_new_session=True,
        )
    except OSError as err:
        raise VisualizationError(f"the meshcat server did not start: {err}") from err


def _read_urls(proc: subprocess.Popen[bytes], timeout: float) -> tuple[str, str]:
    """The ``zmq_url=`` and ``web_url=`` lines the server prints once it listens.

    Raises:
        VisualizationError: if the server exits first, or prints nothing within ``timeout``.
    """
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    text = b""
    deadline = time.monotonic() + timeout
    with selectors.DefaultSelector() as selector:
        selector.register(fd, selectors.EVENT_READ)
        while True:
            lines = text.decode("utf-8", "replace").split("\n")[:-1]  # complete lines only
            found = {m[1]: m[2] for m in map(_URL_LINE.match, lines) if m}
            if "zmq_url" in found and "web_url" in found:
                return found["zmq_url"].strip(), found["web_url"].strip()
            left = deadline - time.monotonic()
            if left <= 0:
                raise VisualizationError(f"the meshcat server did not start within {timeout:g} s")
            if not selector.select(left):
                continue
            chunk = os.read(fd, 4096)
            if not chunk:
                raise VisualizationError(
                    f"the meshcat server exited during start-up ({_last_error(proc)})"
                )
            text += chunk


_URL_LINE = re.compile(r"^(zmq_url|web_url)=(.*)$")


def _last_error(proc: subprocess.Popen[bytes]) -> str:
    """Exit code and last stderr line of a server that has closed its stdout."""
    try:
        code = proc.wait(timeout=10.0)
        err = proc.stderr.read().decode("utf-8", "replace") if proc.stderr else ""
    except subprocess.TimeoutExpired:
        return "it closed its output but is still running"
    last = next((line for line in reversed(err.strip().splitlines()) if line.strip()), "")
    return f"exit code {code}" + (f": {last.strip()}" if last else "")


def _drain(stream: IO[bytes]) -> None:
    with contextlib.suppress(ValueError, OSError):
        for _ in iter(stream.readline, b""):
            pass


def joint_positions(robot: Robot, log: Log) -> np.ndarray:
    """The log's joint positions in the robot's joint order, shape (K, nq) [rad] or [m].

    Raises:
        JointMismatchError: if the log lacks one of the robot's joints.
        SignalError: if the log is empty or holds non-finite positions.
    """
    q = log.select(robot.joint_names).q
    where = log.source or "log"
    if q.shape[0] == 0:
        raise SignalError(f"{where}: the log has no samples to show", file=log.source)
    bad = np.argwhere(~np.isfinite(q))
    if bad.size:
        row, col = (int(v) for v in bad[0])
        name = robot.joint_names[col]
        raise SignalError(
            f"{where}: q_{name} is not finite at row {row} (t = {log.t[row]:g} s); "
            "remove or fill the bad samples",
            file=log.source,
            column=f"q_{name}",
            row=row,
            joint=name,
        )
    return q


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The robot's visual ``GeometryModel``, with loading failures as :class:`ModelError`."""
    try:
        return robot.visual_model
    except (ValueError, RuntimeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ModelError(
            f"{robot.model_path}: cannot load the visual geometry ({first}); check the mesh file "
            "names and pass package directories for package:// URIs",
            file=str(robot.model_path) if robot.model_path else None,
        ) from err


def quaternions_from_rotations(rot: np.ndarray) -> np.ndarray:
    """Unit quaternions ``[x, y, z, w]`` (three.js order) of rotation matrices.

    Args:
        rot: rotation matrices, shape (..., 3, 3).

    Returns:
        Quaternions, shape (..., 4), with ``w >= 0``.
    """
    rot = np.asarray(rot, dtype=float)
    m = rot.reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    # Shepperd's method: build the quaternion from its largest component, which is never small.
    diag = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    pick = np.argmax(diag, axis=1)
    q = np.empty((m.shape[0], 4))
    for case in range(4):
        sel = pick == case
        if not np.any(sel):
            continue
        r = m[sel]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + tr[sel])
            q[sel] = np.stack(
                [
                    (r[:, 2, 1] - r[:, 1, 2]) / s,
                    (r[:, 0, 2] - r[:, 2, 0]) / s,
                    (r[:, 1, 0] - r[:, 0, 1]) / s,
                    0.25 * s,
                ],
                axis=1,
            )
        else:
            i = case - 1
            j, k = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, k, k])
            out = np.empty((r.shape[0], 4))
            out[:, i] = 0.25 * s
            out[:, j] = (r[:, j, i] + r[:, i, j]) / s
            out[:, k] = (r[:, k, i] + r[:, i, k]) / s
            out[:, 3] = (r[:, k, j] - r[:, j, k]) / s
            q[sel] = out
    q *= np.where(q[:, 3:4] < 0.0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.reshape(*rot.shape[:-2], 4)


def geometry_poses(
    robot: Robot, q: np.ndarray, geometry: pin.GeometryModel | None = None
) -> np.ndarray:
    """Unscaled world placements ``oMg`` of every visual geometry, by forward kinematics.

    Args:
        robot: the robot.
        q: joint positions, shape (K, nq) [rad] or [m].
        geometry: a ``GeometryModel`` of the robot (default: its visual model).

    Returns:
        Homogeneous transforms, shape (K, G, 4, 4) [m], in the order of
        ``geometry.geometryObjects``; the mesh scale is not included.
    """
    geom = visual_model(robot) if geometry is None else geometry
    model = robot.model
    data = model.createData()
    gdata = pin.GeometryData(geom)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.empty((q.shape[0], geom.ngeoms, 4, 4))
    for k, qk in enumerate(q):
        pin.forwardKinematics(model, data, qk)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for g in range(geom.ngeoms):
            out[k, g] = gdata.oMg[g].homogeneous
    return out


@dataclass
class RobotScene:
    """A robot loaded into a meshcat viewer.

    Attributes:
        visualizer: Pinocchio's ``MeshcatVisualizer`` holding the robot's geometry.
        geometry: the ``GeometryModel`` whose objects were loaded (same order as the nodes).
        nodes: meshcat path of each geometry's node, relative to the viewer root.
        root: name of the robot's root node (``"robot"`` or ``"ghost"``).
        scales: scale set on each node, shape (G, 3) (1 where the mesh vertices include it).
    """

    visualizer: MeshcatVisualizer
    geometry: pin.GeometryModel
    nodes: tuple[str, ...]
    root: str
    scales: np.ndarray


def load_scene(
    server: MeshcatServer,
    robot: Robot,
    root: str = "robot",
    color: Sequence[float] | None = None,
    mesh_files: bool = False,
) -> RobotScene:
    """Load the robot's visual geometry into the server's viewer under node ``root``.

    Meshes are sent as the triangle meshes Pinocchio loaded from the mesh files (their vertices
    already include the URDF's mesh scale), coloured by the URDF's materials. meshcat 0.3.2 can
    also embed the mesh files themselves (``mesh_files=True``), which keeps Collada materials and
    textures but drops the parts of multi-material Collada meshes (the UR5's wrists lose their
    joint covers), ignores any colour given to them, and makes the page about four times larger.
    Scales of meshes sent as files are set once as a property of each node, so that the node
    transforms stay unscaled (three.js animations carry only position and orientation).

    Args:
        server: a running meshcat server.
        robot: the robot to show.
        root: name of the robot's node in the viewer.
        color: RGBA colour in [0, 1] for every geometry, or None for the URDF's materials; an
            alpha below 1 makes the robot translucent (a ghost).
        mesh_files: embed Collada/STL/OBJ files instead of triangle meshes (ignored with
            ``color``, which file meshes do not honour).
    """
    geom = visual_model(robot).copy()
    baked = set()
    if color is not None or not mesh_files:
        for obj in geom.geometryObjects:
            if hasMeshFileInfo(obj) and hasattr(obj.geometry, "num_tris"):
                obj.meshPath = ""
                baked.add(obj.name)
    viz = MeshcatVisualizer(robot.model, None, geom)
    viz.initViewer(viewer=server.viewer)
    server.request(
        viz.loadViewerModel,
        rootNodeName=root,
        visual_color=None if color is None else [float(c) for c in color],
    )
    nodes = tuple(
        viz.getViewerNodeName(obj, pin.GeometryType.VISUAL) for obj in geom.geometryObjects
    )
    scales = np.ones((len(nodes), 3))
    for g, (obj, node) in enumerate(zip(geom.geometryObjects, nodes, strict=True)):
        scale = np.asarray(obj.meshScale, dtype=float).reshape(-1)
        if obj.name not in baked and not np.allclose(scale, 1.0):
            scales[g] = scale
            server.request(server.viewer[node].set_property, "scale", [float(s) for s in scale])
    return RobotScene(visualizer=viz, geometry=geom, nodes=nodes, root=root, scales=scales)


def aim_camera(server: MeshcatServer, points: np.ndarray) -> None:
    """Place the viewer's camera so that it sees ``points`` from the front right, above.

    The viewer's orbit controls always look at the world origin (the robot's base), so only the
    camera's distance is chosen, from the farthest point.

    Args:
        server: the meshcat server.
        points: world positions the view should contain, shape (N, 3) [m].
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    reach = max(float(np.max(np.linalg.norm(pts, axis=1))), 0.2) + 0.1
    direction = np.array([0.7, 0.55, 0.45])
    eye = 1.3 * reach * direction / np.linalg.norm(direction)
    # The camera node below "rotated" uses three.js axes (y up): world (x, y, z) is (x, z, -y).
    node = server.viewer["/Cameras/default/rotated/<object>"]
    server.request(node.set_property, "position", [float(eye[0]), float(eye[2]), float(-eye[1])])
