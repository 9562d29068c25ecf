"""Modes shown moving: frames (numpy), meshcat scenes, offline HTML pages, PNG stills.

* :mod:`pinflex.viz.frames` what a mode looks like frame by frame (numpy);
  :mod:`pinflex.viz.centreline` rigid motions and bent centrelines it is drawn with;
  :mod:`pinflex.viz.bending` a flexible link's own geometry bent with the beam;
  :mod:`pinflex.viz.camera` a view that frames every frame;
* :mod:`pinflex.viz.scene` the meshcat drawing (:func:`animate`);
* :mod:`pinflex.viz.page` offline pages (:func:`write_html`, :func:`write_modes_html`);
* :mod:`pinflex.viz.still` PNG stills and grids (:func:`write_png`);
* :mod:`pinflex.viz.live` / :mod:`pinflex.viz.server` the live viewer on 127.0.0.1.
"""

from pinflex.viz.frames import Frames, mode_frames
from pinflex.viz.live import serve
from pinflex.viz.page import write_html, write_modes_html
from pinflex.viz.scene import ModeAnimation, animate
from pinflex.viz.still import write_png

__all__ = ["Frames", "ModeAnimation", "animate", "mode_frames", "serve", "write_html",
           "write_modes_html", "write_png"]
