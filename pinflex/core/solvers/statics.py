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
        if not np.all(np.isfinite(w)):
            raise AnalysisError(f"frame {self.frame!r}: the wrench {w.tolist()} must be six "
                                f"finite numbers [N, N m]")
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
    a: Assembly, att: Attachment, R: FloatArray, X: FloatArray | None = None,
    what: str = "the frame",
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Stiffness, compliance and free directions of a point of a body, in axes ``R``.

    Args:
        a: the assembly (K and the generalised coordinates).
        att: the frame's origin on its body.
        R: (3, 3) the frame's axes in world coordinates (columns).
        X: optional (6, 6) map from the point's displacements (world axes) to the
            coordinates wanted instead of frame axes (e.g. a motion at another point).
        what: the frame as messages name it, e.g. ``"frame 'platform'"``.

    Returns:
        stiffness (6, 6), compliance (6, 6) and free directions (6, r), in frame axes.

    Raises:
        AnalysisError: the frame does not move (on the ground, or on a body held by locked
            joints only) in some direction: its stiffness is infinite there.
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
    if CU.size and not np.any(CU):
        raise AnalysisError(f"{what} does not move (it is on the ground, or on a body held by "
                            f"locked joints only): its stiffness is infinite")
    try:
        cu = sla.cho_factor(CU)
    except np.linalg.LinAlgError:
        raise AnalysisError(f"{what} does not move in some direction (held by the ground or "
                            f"locked joints only): its stiffness is infinite there") from None
    Kc = U @ sla.cho_solve(cu, U.T)
    Kc = 0.5 * (Kc + Kc.T)
    Cc = U @ CU @ U.T
    if V.size:
        Cc = Cc + np.where(np.abs(V @ V.T) > 1e-12, np.inf, 0.0)
    return Kc, Cc, V


def principal(C_block: FloatArray, free: FloatArray | None = None
              ) -> tuple[FloatArray, FloatArray]:
    """Principal stiffnesses of a 3x3 compliance block and their directions.

    Forces (or moments) that work on a zero-stiffness motion meet no stiffness: along the
    span of ``free`` the principal stiffness is 0, whatever the directions' axes; on the
    orthogonal complement it is 1 / the eigenvalues of the finite compliance there. A
    direction of zero compliance (held rigidly) has infinite stiffness.

    Args:
        C_block: (3, 3) compliance block [m/N or rad/(N m)]; entries along free directions
            may be ``inf`` (they are not used when ``free`` is given).
        free: (3, r) this block's part of the frame's free directions, or None: then the
            free directions are taken as the axes whose diagonal entry is ``inf``.

    Returns:
        stiffness (3,) [N/m or N m/rad], in order of increasing compliance, and the
        directions (3, 3) as columns.

    Raises:
        AnalysisError: the finite compliance has a negative eigenvalue (an indefinite
            stiffness: no physical principal stiffness exists).
    """
    C = np.asarray(C_block, dtype=float)
    if free is None:
        free = np.eye(3)[:, ~np.isfinite(np.diag(C))]
    C = np.where(np.isfinite(C), C, 0.0)
    C = 0.5 * (C + C.T)
    Q = sla.orth(free) if free.size else np.zeros((3, 0))
    W = sla.null_space(Q.T) if Q.shape[1] else np.eye(3)
    if W.shape[1] == 0:
        return np.zeros(3), Q
    w, E = np.linalg.eigh(W.T @ C @ W)
    scale = float(np.max(np.abs(w)))
    if scale == 0.0 or not np.isfinite(scale):
        tol = 0.0
    else:
        tol = 1e-12 * scale
    if np.any(w < -max(tol, 1e-300)):
        raise AnalysisError(f"the compliance has a negative eigenvalue {w.min():.3g}: the "
                            f"stiffness is indefinite, no principal stiffness exists")
    k_fin = np.full(w.shape, np.inf)
    pos = w > tol
    k_fin[pos] = 1.0 / w[pos]
    k = np.concatenate([k_fin, np.zeros(Q.shape[1])])
    return k, np.hstack([W @ E, Q])
