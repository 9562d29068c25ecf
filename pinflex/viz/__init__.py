"""Modes shown moving: frames (numpy), meshcat scenes, offline HTML pages, PNG stills."""

from pinflex.viz.frames import Frames, mode_frames
from pinflex.viz.scene import animate, serve, write_html, write_png

__all__ = ["Frames", "animate", "mode_frames", "serve", "write_html", "write_png"]
