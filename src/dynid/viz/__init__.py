"""Meshcat views of logs: a self-contained HTML animation and a live, real-time playback.

meshcat and Pinocchio's visualiser are imported only when a view is made, so importing this package
is cheap; a missing meshcat is reported with its install command.
"""

from dynid.viz.animation import animate, write_html
from dynid.viz.live import Playback, Terminated, play
from dynid.viz.scene import GHOST_COLOR, MeshcatServer

__all__ = [
    "GHOST_COLOR",
    "MeshcatServer",
    "Playback",
    "Terminated",
    "animate",
    "play",
    "write_html",
]
