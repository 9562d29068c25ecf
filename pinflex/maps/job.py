"""Map jobs: what a worker analyses (:class:`Job`), what it returns (:class:`Outcome`).

:class:`Evaluator` analyses single poses of a :class:`Job` (a failed pose becomes an
:class:`Outcome` with the reason instead of an exception) and :func:`stiffness_value` reduces a
6x6 Cartesian stiffness to the entry a map keeps. These are the small picklable pieces shared
by :mod:`pinflex.maps.mapping` (the public API, which re-exports them) and the executors of
:mod:`pinflex.maps.run`; this module imports neither.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from pinflex.analysis import ANALYSIS_FAILURES, Analyzer, stiffness_of
from pinflex.errors import PinflexError
from pinflex.options import Options
from pinflex.results import ModalResult
from pinflex.robot.pose import Target
from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]

# the logger of pinflex.maps.mapping, where this code lived: log filters and levels keep working
log = logging.getLogger("pinflex.maps.mapping")

STIFFNESS_ENTRIES = ("min", "min_rot", "x", "y", "z", "rx", "ry", "rz")
"""``stiffness_entry`` values: ``min`` = stiffness in the softest direction under a force
(1 / largest eigenvalue of the translational 3x3 compliance block) [N/m]; ``min_rot`` the same
for moments [N m/rad]; ``x`` ... ``rz`` a diagonal entry of the 6x6 stiffness."""

_DOF = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4, "rz": 5}

POSE_FAILURES: tuple[type[Exception], ...] = ANALYSIS_FAILURES
"""What makes a pose of a map fail (recorded with its reason, the map goes on):
:data:`pinflex.analysis.ANALYSIS_FAILURES`, a :class:`~pinflex.errors.PinflexError` (a loop
that does not close, a target out of reach, a singular model) or a numerical failure of the
solvers. Any other exception is a bug: it stops the map."""


def stiffness_unit(entry: str) -> str:
    """The unit of a stiffness entry (see :data:`STIFFNESS_ENTRIES`): "N/m" or "N m/rad"."""
    return "N m/rad" if entry in ("min_rot", "rx", "ry", "rz") else "N/m"


@dataclass(frozen=True)
class Outcome:
    """What a worker returns for one pose.

    Attributes:
        flat: flat (C-order) grid index.
        frequencies: (n,) [Hz] (NaN-padded), or None when failed.
        shapes: (m, n) raw mode shapes for tracking, or None.
        mechanisms: zero-stiffness motions.
        stiffness: the stiffness entry, or NaN.
        reason: why the pose failed (or the stiffness could not be computed), else "".
        error_estimate: (n,) the bound on each frequency's relative error against the full
            mesh (``ModalResult.error_estimate``, NaN-padded), or None when failed.

    """

    flat: int
    frequencies: FloatArray | None
    shapes: FloatArray | None
    mechanisms: int
    stiffness: float
    reason: str
    error_estimate: FloatArray | None = None


@dataclass(frozen=True)
class Job:
    """Everything a worker needs to analyse poses of a map (picklable, spawn-safe).

    Attributes:
        key: hash of the arguments (also the cache key of a worker's analyser).
        robot: the Robot, with what its cache holds (see ``pinflex.maps.mapping._primed``).
        kind: "actuators" or "platform".
        axes: axis names.
        values: per axis, the values.
        frame: frame of a platform grid.
        base: actuated joint values for joints not on an actuator grid.
        n: modes per pose.
        formulation: "exact" or "condensed".
        options: the analysis options.
        stiffness_frame: frame of the stiffness entry, or None.
        stiffness_entry: entry name.
        track: send mode shapes back for tracking.

    """

    key: str
    robot: Robot
    kind: str
    axes: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]
    frame: str | None
    base: tuple[tuple[str, float], ...]
    n: int
    formulation: str
    options: Options
    stiffness_frame: str | None
    stiffness_entry: str
    track: bool

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid shape."""
        return tuple(len(v) for v in self.values)


class Evaluator:
    """Analyses single poses of a :class:`Job` (uses ``pinflex.Analyzer`` when available)."""

    def __init__(self, job: Job) -> None:
        self.job = job
        self.robot = job.robot
        self._analyzer = Analyzer(self.robot, n=job.n, options=job.options)
        self._warned = False

    def pose(self, flat: int) -> Any:
        """Build the pose argument (a dict or a :class:`pinflex.Target`) of a flat index."""
        job = self.job
        idx = np.unravel_index(flat, job.shape)
        vals = {a: job.values[k][int(i)]
                for k, (a, i) in enumerate(zip(job.axes, idx, strict=True))}
        if job.kind == "platform":
            return Target(frame=cast(str, job.frame), values=vals)
        pose = dict(job.base)
        pose.update(vals)
        return pose

    def __call__(self, flat: int) -> Outcome:
        """Analyse the pose at a flat index; failures (:data:`POSE_FAILURES`) are returned."""
        return self.chunk([flat])[0]

    def chunk(self, flats: Sequence[int]) -> list[Outcome]:
        """The outcomes of several poses, analysed together (:meth:`Analyzer.modes_many`).

        Each pose's outcome is that of the pose analysed alone (``pinflex.modes``); a
        failed pose (:data:`POSE_FAILURES`) is returned with its reason, the others are
        analysed: a failed pose must not stop the map, a bug must.
        """
        got = self._analyzer.modes_many([self.pose(f) for f in flats], errors="return")
        return [self._failed(f, r) if isinstance(r, Exception) else self._outcome(f, r)
                for f, r in zip(flats, got, strict=True)]

    def _failed(self, flat: int, exc: Exception) -> Outcome:
        if not isinstance(exc, PinflexError) and not self._warned:
            self._warned = True
            log.warning("pose %d failed in the solver with %s: %s", flat,
                        type(exc).__name__, exc, exc_info=log.isEnabledFor(logging.DEBUG))
        return Outcome(flat, None, None, -1, math.nan, _reason(exc))

    def _outcome(self, flat: int, res: ModalResult) -> Outcome:
        job = self.job
        f = np.full(job.n, np.nan)
        m = min(job.n, res.frequencies_hz.size)
        f[:m] = res.frequencies_hz[:m]
        bound = np.full(job.n, np.nan)
        if res.error_estimate is not None:  # always set (ModalResult fills it)
            bound[:m] = res.error_estimate[:m]
        shapes = None
        if job.track and m:
            shapes = res.raw_node_shapes(m)
            if m < job.n:
                shapes = np.hstack([shapes, np.zeros((shapes.shape[0], job.n - m))])
        stiff, reason = math.nan, ""
        if job.stiffness_frame is not None:
            try:  # from the modal analysis' own pose and model: nothing solved twice
                st = stiffness_of(self.robot, res, job.stiffness_frame)
                stiff = stiffness_value(np.asarray(st.stiffness), np.asarray(st.compliance),
                                        job.stiffness_entry)
            except POSE_FAILURES as exc:
                reason = f"stiffness: {_reason(exc)}"
        return Outcome(flat, f, shapes, res.n_mechanisms, stiff, reason, bound)


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if isinstance(exc, PinflexError) else f"{type(exc).__name__}: {text}"


def stiffness_value(K: FloatArray, C: FloatArray, entry: str) -> float:
    """One number from a 6x6 Cartesian stiffness ``K`` and compliance ``C`` ([x y z rx ry rz]).

    Args:
        K: (6, 6) stiffness [N/m, N/rad; N m/m, N m/rad].
        C: (6, 6) compliance (its inverse; non-finite where the frame can move freely).
        entry: see :data:`STIFFNESS_ENTRIES`.

    Returns:
        The value; 0 for "min"/"min_rot" when the frame can move freely.

    """
    if entry in _DOF:
        i = _DOF[entry]
        return float(K[i, i])
    block = C[:3, :3] if entry == "min" else C[3:, 3:]
    if not np.all(np.isfinite(block)):
        return 0.0
    lam = float(np.linalg.eigvalsh(0.5 * (block + block.T)).max())
    return 1.0 / lam if lam > 0 else math.inf
