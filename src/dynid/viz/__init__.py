"""Meshcat views of logs: a self-contained HTML animation and a live, real-time playback.

The meshcat server runs as a subprocess of its own, started when a view is made
(:class:`~dynid.viz.scene.MeshcatServer`).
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
