"""The structural model of a robot at one pose: beams, rigid bodies, joints, closures.

This is the numerical core's input; it knows nothing of URDF or Pinocchio. Everything is
expressed in world coordinates at the analysed pose.

* The ground is the body named :data:`GROUND`; it does not move.
* Every other body (a :class:`Beam` or a :class:`RigidBody`) is the child of exactly one
  :class:`Joint` (the spanning tree of the mechanism); a body hangs on its parent through
  that joint. Loops are closed by :class:`Closure` constraints.
* An :class:`Attachment` is a point of a body. On a beam it is tied to the nearest beam
  node through a rigid offset; on a rigid body to the body's reference point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, TypeAlias, TypeVar

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.inertia import Inertia
from pinflex.core.sections import Material, Section
from pinflex.errors import AnalysisError, ModelError

FloatArray = NDArray[np.float64]
LinkMatrix: TypeAlias = FloatArray | sp.csr_matrix
"""A link's stiffness or mass: dense, or CSR above :data:`~pinflex.core.storage.DENSE_MAX`
DOFs (a finely meshed link)."""
_T = TypeVar("_T")


def evolve(obj: _T, **changes: Any) -> _T:
    """``dataclasses.replace`` for the frozen value types of this module, without ``__init__``.

    They have no ``__post_init__`` (nothing is re-checked on construction) and no cached
    attributes, so a copy of the instance's fields with the changed ones set is the object
    ``replace`` makes. Copied as the instance dictionary: about 2.3 us to change one of a
    Beam's 16 fields, against 3.4 us through ``copy.copy`` and 6.3 us for ``replace``; a
    pose of the 6-UPS places and truncates 36 such objects.

    Raises:
        TypeError: a name that is not a field, or a class with a ``__post_init__`` or
            without an instance dictionary (slots).
    """
    cls = type(obj)
    fields = getattr(obj, "__dataclass_fields__", {})
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"evolve: {cls.__name__} has a __post_init__; use replace")
    state = getattr(obj, "__dict__", None)
    if state is None:
        raise TypeError(f"evolve: {cls.__name__} has slots; use replace")
    unknown = changes.keys() - fields.keys()
    if unknown:
        raise TypeError(f"evolve: {cls.__name__} has no field {min(unknown)!r}")
    new = object.__new__(cls)
    values = new.__dict__
    values.update(state)
    values.update(changes)
    return new


GROUND = "ground"
MASS_MODELS = ("consistent", "lumped")


@dataclass(frozen=True)
class SpectrumTail:
    """What a family with only its first ``m`` modes needs for its residual vectors.

    A finely meshed link (:data:`pinflex.core.families.FAMILY_MAX`) has no whole spectrum
    to sum its residual vectors' forms over. ``K_ii`` solves give ``S = K_ii^-1 B`` and
    ``S2 = K_ii^-1 M_ii S``, whose products are the sums over the whole spectrum; the
    modes it has, ``Phi``, give the share of any ``k`` kept modes. That share is computed
    with the modes as they are (their round-off consistent with ``S``'s): through the exact
    identities (``P1 = C / omega^2``, ``P2 = I``, ``P3 = C / omega^4``) the forms of a few
    kept modes cancel to a few digits (measured: 7e-4 on the link's spectrum with 6 modes
    kept, 100 elements per link; through these, within 2e-8).

    Attributes:
        H1: (nb, nb) ``S^T M_ii S``: the sum of ``c_j^T c_j / omega_j^4`` over every mode.
        H2: (nb, nb) ``S^T M_ii S2``: the same with ``/ omega_j^6``.
        P1: (m, nb) ``Phi^T M_ii S``.
        P2: (m, m) ``Phi^T M_ii Phi``.
        P3: (m, nb) ``Phi^T M_ii S2``.
    """

    H1: FloatArray
    H2: FloatArray
    P1: FloatArray
    P2: FloatArray
    P3: FloatArray


@dataclass(frozen=True)
class LinkReduction:
    """A Craig-Bampton link's fixed-interface spectrum and residual form (local axes).

    With ``B = M_ii Psi + M_ib`` (the inertia the static modes leave in the interior), a
    reduced mode's residual on the full mesh of the link, in the ``K^-1`` norm, is
    ``omega^4 u_b^T E u_b`` with ``E = G - C^T diag(1/omega2) C`` over the kept modes
    (:mod:`pinflex.core.autoreduce`).

    A link may also carry residual vectors (:func:`pinflex.core.families.with_residual`):
    the interior's static response to the inertia the kept modes leave, ``X = F_r B``
    (``F_r`` the residual flexibility), in ``r`` directions of the boundary motion. With
    their amplitudes ``a = V zeta`` and ``d = a - theta u_b``, the interior residual's
    ``K^-1`` norm is ``d^T E d - 2 theta d^T E1 a + theta^2 a^T E2 a``: the form ``Q``
    over ``[d; theta a]`` (:func:`pinflex.core.autoreduce.error_estimates`).

    Attributes:
        omega2: (k,) kept fixed-interface eigenvalues [rad^2/s^2], ascending.
        cut: the first fixed-interface eigenvalue not kept [rad^2/s^2] (inf: none left).
        G: (nb, nb) ``B^T K_ii^-1 B``.
        C: (k, nb) ``Phi^T B`` (mass-normalised fixed-interface modes ``Phi``).
        V: (nb, r) the residual vectors' directions, or None (none kept).
        Q: (2 nb, 2 nb) ``[[E, -E1], [-E1, E2]]`` with ``V``, or None: ``E``, ``E1``,
            ``E2`` the sums of ``c_j^T c_j / omega_j^2``, ``/ omega_j^4`` and
            ``/ omega_j^6`` over the modes not kept (``c_j`` the row of ``Phi^T B`` of
            mode ``j``).
        tail: for a family with only its first modes (a finely meshed link), what its
            residual vectors' forms are made from (:class:`SpectrumTail`); None otherwise.
        static: with ``tail``, (n, nb) ``K_ii^-1 B`` on the mesh's DOFs (zero on the
            boundary): the residual vectors' shapes on the mesh are drawn from it.
    """

    omega2: FloatArray
    cut: float
    G: FloatArray
    C: FloatArray
    V: FloatArray | None = None
    Q: FloatArray | None = None
    tail: SpectrumTail | None = None
    static: FloatArray | None = None


@dataclass(frozen=True)
class Beam:
    """A flexible link discretised into two-node beam elements.

    Attributes:
        name: link name.
        nodes: (m, 3) node positions [m], m >= 2, in order along the beam.
        section: cross-section (local axes as in :mod:`pinflex.core.elements.beam`).
        material: material; its density is used for the beam mass.
        theory: ``"euler"`` or ``"timoshenko"``.
        z_ref: (3,) the link frame's z axis (local z is this made perpendicular to x).
        x_ref: (3,) the link frame's x axis (local z when the beam runs along z_ref).
        mass_model: ``"consistent"`` or ``"lumped"``.
        local_K: optional (6 m + e, 6 m + e) stiffness of the whole link in the axes
            ``axes`` over [node DOFs..., e internal coordinates]: a super-element read
            from a file, or a Craig-Bampton reduction of a finer mesh. None: assembled
            from the beam elements between the nodes. Dense, or scipy.sparse CSR for a
            link of more than :data:`~pinflex.core.storage.DENSE_MAX` DOFs.
        local_M: the matching mass matrix.
        axes: (3, 3) rows = the axes of ``local_K`` in world coordinates (None: the beam's
            local axes).
        n_internal: number e of internal (modal) coordinates in ``local_K``.
        recovery: optional (stations (f,) [m] from node 0 along the beam, Psi (6 f, 6 m + e))
            giving a finer mesh's displacements in ``axes`` from the link's coordinates.
        kind: ``"elements"``, ``"superelement"``, ``"reduced"`` or ``"continuous"``.
        sections: optional per-element sections (m - 1 of them, node i to i + 1) of a
            tapered or stepped link; None: ``section`` everywhere. A reduced link keeps
            those of the mesh it was reduced from (its matrices are ``local_K``).
        reduction: for a Craig-Bampton link, what its a-posteriori error estimate needs
            (:class:`LinkReduction`, :mod:`pinflex.core.autoreduce`), else None.
    """

    name: str
    nodes: FloatArray
    section: Section
    material: Material
    theory: str = "euler"
    z_ref: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    x_ref: FloatArray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    mass_model: str = "consistent"
    local_K: LinkMatrix | None = None
    local_M: LinkMatrix | None = None
    axes: FloatArray | None = None
    n_internal: int = 0
    recovery: tuple[FloatArray, FloatArray] | None = None
    kind: str = "elements"
    sections: tuple[Section, ...] | None = None
    reduction: LinkReduction | None = None

    @property
    def size(self) -> int:
        """Number of raw coordinates of the link: 6 per node plus internal ones."""
        return 6 * int(self.nodes.shape[0]) + self.n_internal

    @property
    def length(self) -> float:
        """Length along the nodes [m]."""
        return float(np.sum(np.linalg.norm(np.diff(self.nodes, axis=0), axis=1)))

    def nearest_node(self, point: FloatArray) -> int:
        """Index of the node nearest to ``point`` (3,) [m]."""
        d = self.nodes - point
        if d.shape[0] == 2:
            return 0 if d[0] @ d[0] <= d[1] @ d[1] else 1
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))


@dataclass(frozen=True)
class RigidBody:
    """A rigid body: its 6 displacements live at ``reference``.

    Attributes:
        name: body name (the first URDF link of the group).
        reference: (3,) reference point [m] (usually the body's entry joint).
        parts: inertias of the links that make the body (several for fixed-joint groups).
    """

    name: str
    reference: FloatArray
    parts: tuple[Inertia, ...] = ()

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(p.mass for p in self.parts))


@dataclass(frozen=True)
class Attachment:
    """A point of a body.

    Attributes:
        body: body name, or :data:`GROUND`.
        point: (3,) position [m].
    """

    body: str
    point: FloatArray


@dataclass(frozen=True)
class Joint:
    """A joint between a parent body and a child body, at one point.

    Attributes:
        name: joint name (URDF names joined by ``+`` for compound joints).
        parent: attachment on the parent body.
        child: attachment on the child body. Its point is the parent's, except for a
            joint that translates (prismatic, floating...), whose child side is apart from
            its origin on the parent by the joint's travel; the two sides are tied through
            the rigid offset between the points.
        axes: (6, k) joint matrix ``H`` in world axes at the child point; k = 0 for a
            fixed joint or a locked actuator.
        stiffness: (k,) stiffness of each coordinate [N/m or N m/rad]; 0 means free.
        kind: short type label (``"R"``, ``"P"``, ``"U"``, ``"S"``, ``"C"``, ``"fixed"``,
            ``"free"``, ...), for reports.
        actuated: True for an actuator (locked: k = 0, or elastic: stiffness > 0).
        members: URDF joint names that make this joint.
    """

    name: str
    parent: Attachment
    child: Attachment
    axes: FloatArray
    stiffness: FloatArray
    kind: str = "R"
    actuated: bool = False
    members: tuple[str, ...] = ()

    @property
    def dof(self) -> int:
        """Number of joint coordinates."""
        return int(self.axes.shape[1])

    @property
    def free(self) -> bool:
        """True when the joint has coordinates with no stiffness (a passive joint)."""
        return self.dof > 0 and bool(np.all(self.stiffness == 0.0))


@dataclass(frozen=True)
class Closure:
    """A loop closure: two attachments that coincide.

    Attributes:
        name: label (e.g. ``"frameA-frameB"``).
        a: first attachment.
        b: second attachment.
        kind: ``"6d"`` (weld: all 6 displacements equal) or ``"3d"`` (ball: translations).
    """

    name: str
    a: Attachment
    b: Attachment
    kind: str = "6d"


@dataclass(frozen=True)
class Structure:
    """A robot at one pose, ready to assemble.

    Attributes:
        beams: the flexible links.
        rigid: the rigid bodies (not the ground).
        joints: one joint per non-ground body, whose child is that body.
        closures: loop closures.
        name: robot name.
    """

    beams: tuple[Beam, ...]
    rigid: tuple[RigidBody, ...]
    joints: tuple[Joint, ...]
    closures: tuple[Closure, ...] = ()
    name: str = "robot"

    def body_names(self) -> list[str]:
        """Names of all non-ground bodies, beams first."""
        return [b.name for b in self.beams] + [r.name for r in self.rigid]

    def validate(self) -> None:
        """Check the tree structure and the data.

        Raises:
            ModelError: duplicate names, a body that is not the child of exactly one joint,
                an attachment on an unknown body, a joint whose two points differ, an
                invalid closure kind, or nothing elastic.
        """
        names = self.body_names()
        if len(set(names)) != len(names) or GROUND in names:
            dup = sorted({n for n in names if names.count(n) > 1 or n == GROUND})
            raise ModelError(f"body name {dup[0]!r} is used twice (or is reserved)")
        known = set(names) | {GROUND}
        children: dict[str, str] = {}
        for j in self.joints:
            for att, role in ((j.parent, "parent"), (j.child, "child")):
                if att.body not in known:
                    raise ModelError(f"joint {j.name!r}: {role} body {att.body!r} is unknown")
            if j.child.body == GROUND:
                raise ModelError(f"joint {j.name!r}: the ground cannot be a child")
            if j.child.body in children:
                raise ModelError(
                    f"body {j.child.body!r} is the child of two joints "
                    f"({children[j.child.body]!r} and {j.name!r}); close loops with a Closure"
                )
            children[j.child.body] = j.name
            if j.axes.shape[0] != 6 or j.stiffness.shape != (j.dof,):
                raise ModelError(f"joint {j.name!r}: axes must be (6, k), stiffness (k,)")
            if np.any(j.stiffness < 0.0) or not np.all(np.isfinite(j.stiffness)):
                raise ModelError(f"joint {j.name!r}: stiffness must be finite and >= 0")
        for n in names:
            if n not in children:
                raise ModelError(f"body {n!r} is not the child of any joint")
        for c in self.closures:
            if c.kind not in ("6d", "3d"):
                raise ModelError(f"closure {c.name!r}: type {c.kind!r} is unknown; valid: 6d, 3d")
            for att in (c.a, c.b):
                if att.body not in known:
                    raise ModelError(f"closure {c.name!r}: body {att.body!r} is unknown")
        for b in self.beams:
            if b.nodes.ndim != 2 or b.nodes.shape[0] < 2 or b.nodes.shape[1] != 3:
                raise ModelError(f"beam {b.name!r}: needs at least two nodes, shape (m, 3)")
            seg = np.linalg.norm(np.diff(b.nodes, axis=0), axis=1)
            if b.local_K is not None:
                d = b.size
                if b.local_K.shape != (d, d) or b.local_M is None or b.local_M.shape != (d, d):
                    raise ModelError(f"link {b.name!r}: local matrices must be {d}x{d}")
            if np.any(seg <= 1e-9 * max(1.0, float(seg.max()))) and b.kind == "elements":
                raise ModelError(
                    f"link {b.name!r}: zero-length beam (its two attachment points coincide "
                    f"at {np.round(b.nodes[0], 6).tolist()} m); give its ends in flex.toml"
                )
            if (b.sections is not None and b.local_K is None
                    and len(b.sections) != b.nodes.shape[0] - 1):
                raise ModelError(
                    f"beam {b.name!r}: {len(b.sections)} sections for "
                    f"{b.nodes.shape[0] - 1} elements"
                )
            if b.mass_model not in MASS_MODELS:
                raise ModelError(
                    f"beam {b.name!r}: mass model {b.mass_model!r} is unknown; "
                    f"valid: {', '.join(MASS_MODELS)}"
                )
        if not self.elastic:  # a valid model that has nothing to analyse
            raise AnalysisError(
                f"robot {self.name!r}: nothing is elastic (no flexible link in flex.toml and "
                f"no actuator or joint stiffness): it has no natural frequencies"
            )

    @property
    def elastic(self) -> bool:
        """True if something deforms: a beam, or a joint with a stiffness."""
        return bool(self.beams) or any(
            j.dof > 0 and bool(np.any(j.stiffness > 0.0)) for j in self.joints
        )

    def tree_order(self) -> list[Joint]:
        """The joints ordered from the ground outwards (parents before children)."""
        by_parent: dict[str, list[Joint]] = {}
        for j in self.joints:
            by_parent.setdefault(j.parent.body, []).append(j)
        order: list[Joint] = []
        stack = [GROUND]
        while stack:
            body = stack.pop()
            for j in by_parent.get(body, []):
                order.append(j)
                stack.append(j.child.body)
        if len(order) != len(self.joints):
            loose = sorted({j.name for j in self.joints} - {j.name for j in order})
            raise ModelError(
                f"joint {loose[0]!r} is not connected to the ground through the joint tree"
            )
        return order
