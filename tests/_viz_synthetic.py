"""Synthetic logs for the visualisation tests: smooth sinusoids within the joint limits.

Torques are Pinocchio's RNEA of the motion, so the logs are physically consistent (no simulator
needed). Not collected by pytest (leading underscore).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynid import Log, Robot


def sinusoid_log(
    robot: Robot,
    duration: float = 4.0,
    dt: float = 1e-3,
    *,
    amplitude: float = 1.0,
    phase: float = 0.0,
    t0: float = 0.0,
    source: str = "synthetic",
) -> Log:
    """q_j(t) = mid_j + a_j sin(w_j t + j + phase), a_j <= amplitude [rad], inside the limits."""
    t = t0 + np.arange(round(duration / dt) + 1) * dt
    lo, hi = robot.lower, robot.upper
    mid = np.where(np.isfinite(lo + hi), 0.5 * (lo + hi), 0.0)
    amp = np.minimum(0.35 * np.where(np.isfinite(hi - lo), hi - lo, 10.0), amplitude)
    n = robot.nq
    w = 2 * np.pi * np.linspace(0.2, 0.5, n)
    arg = w * (t[:, None] - t0) + np.arange(n) + phase
    q = mid + amp * np.sin(arg)
    dq = amp * w * np.cos(arg)
    ddq = -amp * w**2 * np.sin(arg)
    data = robot.model.createData()
    tau = np.array(
        [pin.rnea(robot.model, data, a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)]
    )
    return Log(t, robot.joint_names, q, tau, dq=dq, ddq=ddq, source=source)


def meshcat_servers() -> set[int]:
    """Pids of the meshcat server processes started by this process (from /proc)."""
    import os
    from pathlib import Path

    pids = set()
    me = os.getpid()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            stat = (proc / "stat").read_text()
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == me and b"meshcat.servers.zmqserver" in cmd:
            pids.add(int(proc.name))
    return pids


def decode_commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static HTML page (base64 msgpack blobs), in order."""
    import base64
    import re

    import umsgpack

    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
