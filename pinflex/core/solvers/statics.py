"""Cartesian stiffness of a frame: static condensation of the assembled K onto its 6 DOFs.

The compliance of frame F is ``C = P K^+ P^T`` where ``P`` (6, n) maps the generalised
coordinates to F's six displacements. Zero-stiffness motions (mechanisms) that move F
give F no stiffness in those directions: the stiffness matrix is then singular there
and the compliance is infinite; wrenches that do no work on them are still resolved.
Everything is returned in F's own axes at its origin, DOF order [x y z rx ry rz].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from pinflex.core.assembly import Assembly, dense
from pinflex.core.rank import motion_scale, rank
from pinflex.core.structure import Attachment
from pinflex.errors import AnalysisError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Stiffness:
    """Stiffness of a frame at a pose.

    Attributes:
        frame: frame name.
        pose: pose name.
        q: (nq,) configuration.
        stiffness: (6, 6) [N/m, N/rad; N m/m, N m/rad] in the frame's axes at its origin.
        compliance: (6, 6) inverse of ``stiffness`` (``inf`` rows/columns along zero-
            stiffness motions of the frame).
        free_directions: (6, r) frame motions (frame axes) that cost no energy.
        principal_translational: (stiffness [N/m] (3,), directions (3, 3) as columns):
            eigen-decomposition of the translational compliance block (moments free).
        principal_rotational: (stiffness [N m/rad] (3,), directions (3, 3)).
    """

    frame: str
    pose: str
    q: FloatArray
    stiffness: FloatArray
    compliance: FloatArray
    free_directions: FloatArray
    principal_translational: tuple[FloatArray, FloatArray]
    principal_rotational: tuple[FloatArray, FloatArray]

    def deflection(self, wrench: FloatArray) -> FloatArray:
        """Displacement [m, rad] of the frame under a wrench [N, N m] (frame axes, (6,)).

        Raises:
            AnalysisError: the wrench works on a zero-stiffness motion (no static answer).
        """
        w = np.asarray(wrench, dtype=float).reshape(6)
        V = self.free_directions
        if V.size and np.linalg.norm(V.T @ w) > 1e-9 * max(float(np.linalg.norm(w)), 1e-300):
            raise AnalysisError(
                f"frame {self.frame!r}: the wrench {w.tolist()} moves a zero-stiffness motion "
                f"of the robot: no static deflection exists"
            )
        C = np.where(np.isfinite(self.compliance), self.compliance, 0.0)
        return C @ w

    def to_dict(self) -> dict[str, object]:
        """JSON-ready: frame, pose, stiffness, compliance (None for infinite entries)."""
        def lst(A: FloatArray) -> list[list[float | None]]:
            return [[float(v) if np.isfinite(v) else None for v in row] for row in A]

        return {"frame": self.frame, "pose": self.pose, "stiffness": lst(self.stiffness),
                "compliance": lst(self.compliance),
                "free_directions": int(self.free_directions.shape[1])}


def frame_stiffness(
    a: Assembly, att: Attachment, R: FloatArray, X: FloatArray | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Stiffness, compliance and free directions of a point of a body, in axes ``R``.

    Args:
        a: the assembly (K and the generalised coordinates).
        att: the frame's origin on its body.
        R: (3, 3) the frame's axes in world coordinates (columns).
        X: optional (6, 6) map from the point's displacements (world axes) to the
            coordinates wanted instead of frame axes (e.g. a motion at another point).

    Returns:
        stiffness (6, 6), compliance (6, 6) and free directions (6, r), in frame axes.
    """
    R6 = np.zeros((6, 6))
    R6[:3, :3] = R6[3:, 3:] = R
    P = (R6.T if X is None else X) @ a.attachment_rows(att)  # (6, n): q -> frame coords
    K = dense(a.K)
    N = a.mechanisms
    V = np.zeros((6, 0))
    if N.size:
        # The rank policy's units: frame rotations times the robot's length, and each
        # mechanism a unit motion in scaled generalised coordinates.
        row = motion_scale(a.length)
        Nu = N / np.maximum(np.linalg.norm(N * a.q_scale[:, None], axis=0), 1e-300)[None, :]
        Ps = P * row[:, None]
        U_, s, _ = np.linalg.svd(Ps @ Nu, full_matrices=True)
        ref = float(np.linalg.norm(Ps / a.q_scale[None, :], 2))
        r = rank(s, reference=ref, what=f"free directions of the frame at {att.body!r}")
        V = np.linalg.qr(U_[:, :r] / row[:, None])[0] if r else np.zeros((6, 0))
        Qn, _ = np.linalg.qr(N)
        K = K + (np.trace(K) / K.shape[0]) * (Qn @ Qn.T)
    U = sla.null_space(V.T) if V.size else np.eye(6)
    try:
        c = sla.cho_factor(K)
    except np.linalg.LinAlgError as exc:
        raise AnalysisError("the stiffness matrix is singular beyond the known mechanisms") from exc
    X = sla.cho_solve(c, P.T @ U)
    CU = U.T @ P @ X
    CU = 0.5 * (CU + CU.T)
    Kc = U @ np.linalg.solve(CU, U.T)
    Kc = 0.5 * (Kc + Kc.T)
    Cc = U @ CU @ U.T
    if V.size:
        Cc = Cc + np.where(np.abs(V @ V.T) > 1e-12, np.inf, 0.0)
    return Kc, Cc, V


def principal(C_block: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Principal stiffnesses (1 / eigenvalues of a 3x3 compliance block) and directions."""
    if not np.all(np.isfinite(C_block)):
        Cf = np.where(np.isfinite(C_block), C_block, 0.0)
        w, V = np.linalg.eigh(Cf)
        inf_dirs = ~np.isfinite(np.diag(C_block))
        k = np.where(w > 0, 1.0 / np.where(w > 0, w, 1.0), np.inf)
        if np.any(inf_dirs):
            k = np.where(np.abs(V[inf_dirs].sum(0)) > 1e-9, 0.0, k)
        return k, V
    w, V = np.linalg.eigh(0.5 * (C_block + C_block.T))
    return 1.0 / w, V
