"""Colouring by displacement: each drawn piece by how far its centre moves in a period.

numpy only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from pinflex.viz.bending import Slice
    from pinflex.viz.frames import Frames

FloatArray = NDArray[np.float64]


def _move(T: FloatArray, P: FloatArray) -> FloatArray:
    """(n, 4, 4) motions applied to (k, 3) points -> (n, k, 3)."""
    return np.asarray(np.einsum("fij,kj->fki", T[:, :3, :3], P) + T[:, None, :3, 3])


def _ramp(t: float) -> tuple[float, float, float, float]:
    """Blue (still) -> green -> yellow -> red (the mode's largest displacement)."""
    stops = np.array([[0.17, 0.33, 0.78], [0.15, 0.68, 0.55], [0.95, 0.80, 0.15],
                      [0.85, 0.15, 0.12]])
    x = min(max(t, 0.0), 1.0) * (len(stops) - 1)
    i = min(int(x), len(stops) - 2)
    c = stops[i] + (x - i) * (stops[i + 1] - stops[i])
    return float(c[0]), float(c[1]), float(c[2]), 1.0


def displacement_colours(f: Frames, slices: dict[str, list[tuple[Slice, FloatArray]]]
                         ) -> dict[str, tuple[float, float, float, float]]:
    """Colour of each drawn piece by the largest displacement of its centre over a period.

    Returns:
        {visual name or "<link>/<slice index>" or "<link>/tube/<segment>": rgba}, scaled
        from blue (0) to red (the largest displacement of the mode).

    """
    amp: dict[str, float] = {}
    for v in f.visuals:
        c = v.extent_points().mean(0)
        p = _move(f.link_placements[v.link], c[None])[:, 0]
        amp[v.name] = float(np.linalg.norm(p - p[0], axis=1).max())
    for b, pieces in slices.items():
        for j, (sl, T) in enumerate(pieces):
            p = _move(T, sl.vertices.mean(0)[None])[:, 0]
            amp[f"{b}/{j}"] = float(np.linalg.norm(p - p[0], axis=1).max())
    for b, c in f.centrelines.items():
        if b not in slices:
            d = np.linalg.norm(c - f.rest_centrelines[b][None], axis=-1).max(0)
            for j in range(c.shape[1] - 1):
                amp[f"{b}/tube/{j}"] = float(max(d[j], d[j + 1]))
    top = max(amp.values(), default=0.0)
    return {k: _ramp(a / top if top > 0 else 0.0) for k, a in amp.items()}
