"""Where the camera looks from, and how far back it stands so that nothing is cropped.

* :func:`view_direction`: the default, an oblique view from the side of the mechanism's
  plane, turned towards the mode's largest motion.
* :func:`parse_camera`: ``--camera`` values: ``auto``, presets ``iso``, ``front``,
  ``top``, ``side``, or ``AZIMUTH,ELEVATION`` in degrees (azimuth from +x towards +y,
  elevation above the x-y plane, as matplotlib's ``view_init``).
* :func:`frame_camera`: a perspective camera (meshcat's default vertical field of view)
  aimed at the centre of the box bounding every frame of the animation and backed off
  until every drawn point of every frame projects inside the view.

numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ConfigError

if TYPE_CHECKING:
    from pinflex.viz.frames import Frames

FloatArray = NDArray[np.float64]

FOV_DEG = 75.0  # meshcat's default vertical field of view [deg]
ASPECT = 1.0  # framed for a square view: a wider window only adds room left and right
MARGIN = 0.92  # the farthest point lands at this fraction of the half-view
PRESETS = {"iso": (-50.0, 30.0), "front": (-90.0, 0.0), "top": (-90.0, 89.0),
           "side": (0.0, 0.0)}
PLANAR_RATIO = 0.2  # thinnest / middle extent (singular values) below which a robot is planar
SPATIAL_ELEVATION = 20.0  # [deg] default view of a spatial robot
CAMERA_CHOICES = "auto, iso, front, top, side or AZIMUTH,ELEVATION in degrees"


def direction_from_angles(azimuth_deg: float, elevation_deg: float) -> FloatArray:
    """Unit vector from the scene towards the camera [-]."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def parse_camera(text: str | None) -> tuple[float, float] | None:
    """Read a ``--camera`` value: None for ``auto``, else (azimuth, elevation) [deg].

    Raises:
        ConfigError: an unknown preset or malformed angles (naming the valid choices).

    """
    if text is None or text.strip().lower() in ("", "auto"):
        return None
    key = text.strip().lower()
    if key in PRESETS:
        return PRESETS[key]
    parts = key.split(",")
    try:
        if len(parts) != 2:
            raise ValueError(key)
        az, el = (float(p) for p in parts)
    except ValueError:
        raise ConfigError(f"--camera {text!r}: expected {CAMERA_CHOICES}") from None
    if not (math.isfinite(az) and math.isfinite(el) and -90.0 <= el <= 90.0):
        raise ConfigError(f"--camera {text!r}: elevation must lie in [-90, 90] degrees")
    return az, min(max(el, -89.0), 89.0)


def view_direction(f: Frames) -> FloatArray:
    """Return a unit vector from the robot towards a camera that sees the mode's motion.

    A planar mechanism (thinnest extent below 0.2 of the middle one) is seen along its
    normal tilted by 35 degrees towards its front, so that the plane reads as a plane and
    not a line; when the mode moves out of that plane the view is lowered (up to 50
    degrees) and turned towards the robot's long axis, so that the bending shows. A
    spatial robot is seen from 20 degrees above the horizontal, 35 degrees off square to
    the mode's largest horizontal motion.
    """
    pts = [c for c in f.rest_centrelines.values()] + [M[None, :3, 3] for M in f.rest.values()]
    P = np.vstack(pts) if pts else np.zeros((2, 3))
    P = P - P.mean(0)
    _, sv, Vt = np.linalg.svd(P + 1e-12 * np.eye(P.shape[0], 3), full_matrices=False)
    n, u = Vt[2], Vt[1]
    if n[2] < 0:
        n = -n
    if u[1] > 0:
        u = -u
    disp = [(c - f.rest_centrelines[b][None]).reshape(-1, 3) for b, c in f.centrelines.items()]
    disp += [(f.placements[k][:, :3, 3] - f.rest[k][None, :3, 3]) for k in f.placements]
    D = np.vstack(disp) if disp else np.zeros((1, 3))
    if sv.size == 3 and sv[2] > PLANAR_RATIO * sv[1]:
        # a spatial robot: a low three-quarter view from the side (a view from above lets
        # a platform hide its legs), turned 35 degrees off the horizontal direction of the
        # largest motion so that motion crosses the picture
        _, _, Vh = np.linalg.svd(D[:, :2] + 1e-15, full_matrices=False)
        h = math.atan2(Vh[0][1], Vh[0][0])
        return direction_from_angles(math.degrees(h) - 90.0 + 35.0, SPATIAL_ELEVATION)
    tot = float(np.sum(D * D))
    frac = float(np.sum((D @ n) ** 2) / tot) if tot > 0 else 0.0
    a = Vt[0] if Vt[0][0] >= 0 else -Vt[0]
    side = u + frac * a
    side /= np.linalg.norm(side)
    tilt = math.radians(35.0 + 15.0 * frac)
    d = math.cos(tilt) * n + math.sin(tilt) * side
    if abs(d[2]) > 0.97:  # (nearly) straight down: meshcat's orbit cannot look along up
        d = d + np.array([0.0, -0.3, 0.0])
    return np.asarray(d / np.linalg.norm(d))


@dataclass(frozen=True)
class Camera:
    """A perspective camera looking at ``target``.

    Attributes:
        target: (3,) the point looked at (the centre of all frames' bounding box) [m].
        direction: (3,) unit vector from the target towards the camera.
        distance: from the target to the camera [m].
        fov_deg: vertical field of view [deg].
        aspect: width / height of the view the framing is made for.

    """

    target: FloatArray
    direction: FloatArray
    distance: float
    fov_deg: float = FOV_DEG
    aspect: float = ASPECT

    @property
    def position(self) -> FloatArray:
        """(3,) camera position [m]."""
        return np.asarray(self.target + self.distance * self.direction)

    def basis(self) -> tuple[FloatArray, FloatArray]:
        """(right, up) unit vectors of the image, with world z up."""
        d = self.direction
        right = np.cross([0.0, 0.0, 1.0], d)
        if np.linalg.norm(right) < 1e-6:
            right = np.array([1.0, 0.0, 0.0])
        right = right / np.linalg.norm(right)
        return right, np.cross(d, right)

    def project(self, points: FloatArray) -> FloatArray:
        """(k, 2) normalised image coordinates: the view is [-1, 1] x [-1, 1]."""
        right, up = self.basis()
        rel = np.asarray(points, dtype=float).reshape(-1, 3) - self.position
        depth = -(rel @ self.direction)
        tv = math.tan(math.radians(self.fov_deg / 2))
        x = (rel @ right) / (depth * tv * self.aspect)
        y = (rel @ up) / (depth * tv)
        return np.c_[x, y]


def frame_camera(points: FloatArray, direction: FloatArray, fov_deg: float = FOV_DEG,
                 aspect: float = ASPECT, margin: float = MARGIN) -> Camera:
    """The closest camera along ``direction`` that sees every point.

    Args:
        points: (..., 3) every drawn point of every frame [m].
        direction: (3,) from the scene towards the camera.
        fov_deg: vertical field of view [deg].
        aspect: width / height of the view.
        margin: the extreme point projects at this fraction of the half-view.

    Returns:
        The :class:`Camera` (target: the centre of the points' bounding box).

    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    target = 0.5 * (P.min(0) + P.max(0))
    cam = Camera(target, d, 1.0, fov_deg, aspect)
    right, up = cam.basis()
    rel = P - target
    along = rel @ d
    tv = math.tan(math.radians(fov_deg / 2)) * margin
    # a point is inside when |rel.right| <= (dist - along) tv aspect, same for up
    need = np.maximum(np.abs(rel @ right) / (tv * aspect), np.abs(rel @ up) / tv) + along
    size = float(np.linalg.norm(P.max(0) - P.min(0)))
    dist = max(float(need.max()), float(along.max()) + 0.05 * max(size, 1e-3), 1e-3)
    return Camera(target, d, dist, fov_deg, aspect)
