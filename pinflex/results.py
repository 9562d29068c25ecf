"""The result of a modal analysis, and the energy bookkeeping per link."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.core.assembly import Assembly
from pinflex.core.structure import GROUND, Beam

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Mechanism:
    """A zero-stiffness motion.

    Attributes:
        joints: joints that move in it, largest first.
        bodies: bodies that move, largest first.
    """

    joints: tuple[str, ...]
    bodies: tuple[str, ...]

    def describe(self) -> str:
        """One line for people."""
        return (f"joints {', '.join(self.joints) or '-'} move; "
                f"bodies {', '.join(self.bodies) or '-'}")


@dataclass(frozen=True)
class LinkMotion:
    """The modal displacement of one body.

    Attributes:
        body: body name (a flexible link, or a rigid body named after its top link).
        kind: "beam" or "rigid".
        points: (m, 3) world positions [m]: the beam nodes, or the rigid body's reference.
        displacements: (m, 6) [ux uy uz rx ry rz] at those points (mass-normalised mode).
        links: URDF links that move with it.
    """

    body: str
    kind: str
    points: FloatArray
    displacements: FloatArray
    links: tuple[str, ...]


@dataclass(frozen=True)
class ModalResult:
    """Natural frequencies and modes of a robot at a pose.

    Attributes:
        robot: robot name.
        pose: pose name.
        q: (nq,) Pinocchio configuration of the pose.
        formulation: "exact" or "condensed".
        frequencies_hz: (n,) natural frequencies [Hz], ascending (elastic modes only).
        shapes: (dofs, n) mass-normalised mode shapes in generalised coordinates.
        assembly: the assembled model (K, M, DOF map ``T``).
        error_estimate: (n,) bound on each frequency's relative error against the full
            mesh as given, from the reduction (0 for the full mesh; see
            :mod:`pinflex.core.autoreduce`).
        robot_object: the :class:`~pinflex.robot.robot.Robot` analysed (drawing and
            Pinocchio-frame results use it); not compared, not pickled (None after
            unpickling), not in the JSON, which names the robot by ``robot``.
        actuators: every actuated joint's value at the pose [m or rad].
    """

    robot: str
    pose: str
    q: FloatArray
    formulation: str
    frequencies_hz: FloatArray
    shapes: FloatArray
    assembly: Assembly = field(repr=False)
    error_estimate: FloatArray | None = None
    robot_object: Any = field(default=None, repr=False, compare=False)
    actuators: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.error_estimate is None:
            object.__setattr__(self, "error_estimate", np.zeros(self.frequencies_hz.size))

    @property
    def _estimate(self) -> FloatArray:
        return np.zeros(self.frequencies_hz.size) if self.error_estimate is None \
            else self.error_estimate

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("robot_object", None)
        return state

    def frame_motion(self, frame: str | int, mode: int, reference: Any = None) -> Any:
        """The motion of a Pinocchio frame in a mode, as a ``pin.Motion``.

        Args:
            frame: a Pinocchio frame name or id; a frame on a flexible link moves with
                the beam node at its point (every joint and closure frame is a node; a
                frame between nodes follows the nearest node through a rigid offset).
            mode: mode number, 1-based; the shape is mass-normalised
                (``phi^T M phi = 1``), as ``shapes``.
            reference: ``pin.LOCAL`` (default: frame axes at its origin),
                ``pin.LOCAL_WORLD_ALIGNED`` (world axes at its origin) or ``pin.WORLD``
                (spatial motion at the world origin), as Pinocchio defines them.

        Returns:
            ``pin.Motion`` (linear, angular).
        """
        import pinocchio as pin

        from pinflex.robot.motion import frame_rows

        rows, _, _ = frame_rows(self._robot("frame_motion"), self.assembly, self.q, frame,
                                pin.LOCAL if reference is None else reference)
        v = rows @ self.shapes[:, self._col(mode)]
        return pin.Motion(np.ascontiguousarray(v[:3]), np.ascontiguousarray(v[3:]))

    def dq(self, mode: int) -> FloatArray:
        """The mode as a Pinocchio joint-velocity-space vector (nv,), 1-based ``mode``.

        The passive joint coordinates of the exact formulation, in Pinocchio's own
        coordinates of each joint (its Jacobian columns); 0 on locked actuators.
        """
        from pinflex.robot.motion import joint_space

        return joint_space(self._robot("dq"), self.assembly, self.q, self.raw(mode))

    def _robot(self, what: str) -> Any:
        if self.robot_object is None:
            from pinflex.errors import ConfigError

            raise ConfigError(f"{what}: this result keeps no robot (it was unpickled); "
                              f"analyse again with pinflex.modes")
        return self.robot_object

    @property
    def n_mechanisms(self) -> int:
        """Number of zero-stiffness motions (from the rank test; not in ``frequencies_hz``)."""
        return int(self.assembly.mechanisms.shape[1])

    @cached_property
    def mechanisms(self) -> tuple[Mechanism, ...]:
        """The zero-stiffness motions, with the joints and bodies that move (on use)."""
        return describe_mechanisms(self.assembly)

    @cached_property
    def _energies(self) -> tuple[tuple[dict[str, float], ...], tuple[dict[str, float], ...]]:
        strain, kinetic = energies(self.assembly, self.shapes)
        return tuple(strain), tuple(kinetic)

    @property
    def strain_energy(self) -> tuple[dict[str, float], ...]:
        """Per mode, {link or sprung joint: fraction of the strain energy} (computed on use)."""
        return self._energies[0]

    @property
    def kinetic_energy(self) -> tuple[dict[str, float], ...]:
        """Per mode, {link: fraction of the kinetic energy} (computed on use)."""
        return self._energies[1]

    @property
    def dofs(self) -> int:
        """Number of generalised coordinates."""
        return self.assembly.n

    def raw(self, mode: int) -> FloatArray:
        """Raw displacements (every beam node, rigid body and joint coordinate) of a mode.

        Args:
            mode: mode number, 1-based as in the table and the CLI.
        """
        return np.asarray(self.assembly.T @ self.shapes[:, self._col(mode)])

    def raw_nodes(self, mode: int) -> FloatArray:
        """:meth:`raw` without the links' internal (modal) coordinates.

        Its length does not depend on how many fixed-interface modes a reduced link keeps,
        so shapes of different poses compare (mode tracking in maps).

        Args:
            mode: mode number, 1-based.
        """
        return self._nodes(self.raw(mode))

    def raw_node_shapes(self, n: int | None = None) -> FloatArray:
        """(n_nodes_raw, n) :meth:`raw_nodes` of the first ``n`` modes, one column each.

        One call for all of them (what a map's mode tracking takes at every pose), without
        the dense map :meth:`raw` uses (:meth:`~pinflex.core.assembly.Assembly.raw_rows`):
        equal to :meth:`raw_nodes` to rounding, not bit for bit (tests/test_api.py).

        Args:
            n: number of modes (default: all; more than there are gives all).
        """
        k = self.frequencies_hz.size if n is None else max(0, min(n, self.frequencies_hz.size))
        return self.assembly.raw_rows(self.shapes[:, :k], self.assembly.layout.node_rows)

    def _nodes(self, X: FloatArray) -> FloatArray:
        """The rows of raw ``X`` (n_raw, ...) without the reduced links' internal ones."""
        rows = self.assembly.layout.node_rows
        return X[rows] if rows.size < X.shape[0] else X

    def _col(self, mode: int) -> int:
        n = self.frequencies_hz.size
        if not 1 <= mode <= n:
            from pinflex.errors import ConfigError

            raise ConfigError(f"mode {mode} does not exist: this analysis has modes 1 to {n}")
        return mode - 1

    def link_motions(self, mode: int) -> dict[str, LinkMotion]:
        """Displacement of every body in a mode (1-based), for drawing and checks.

        A link reduced onto its attachment nodes (Craig-Bampton, the automatic reduction)
        is expanded back to the nodes of the mesh it was reduced from, so that motion
        inside the link (its fixed-interface modes) is seen, not only its ends.
        """
        x = self.raw(mode)
        a = self.assembly
        s, lay = a.structure, a.layout
        out = {}
        for b in s.beams:
            o = lay.beam_offset[b.name]
            points, d = _beam_motion(b, x[o : o + b.size])
            out[b.name] = LinkMotion(b.name, "beam", points, d, (b.name,))
        for r in s.rigid:
            o = lay.rigid_offset[r.name]
            links = tuple(p.name for p in r.parts) or (r.name,)
            out[r.name] = LinkMotion(r.name, "rigid", r.reference[None, :], x[o : o + 6][None, :],
                                     links)
        return out

    def joint_coordinates(self, mode: int) -> dict[str, FloatArray]:
        """Joint coordinates theta of a mode (1-based) [rad or m], per joint."""
        x = self.raw(mode)
        lay = self.assembly.layout
        return {j.name: x[lay.joint_offset[j.name] : lay.joint_offset[j.name] + j.dof]
                for j in self.assembly.structure.joints if j.dof}

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of the spec (robot, pose, formulation, dofs, frequencies, modes)."""
        return {
            "robot": self.robot,
            "pose": self.pose,
            "formulation": self.formulation,
            "dofs": self.dofs,
            "actuators": dict(self.actuators),
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "error_estimate": [float(e) for e in self._estimate],
            "modes": [
                {
                    "index": i + 1,
                    "frequency_hz": float(f),
                    "error_estimate": float(self._estimate[i]),
                    "strain_energy": {k: round(v, 6) for k, v in self.strain_energy[i].items()},
                    "kinetic_energy": {k: round(v, 6) for k, v in self.kinetic_energy[i].items()},
                }
                for i, f in enumerate(self.frequencies_hz)
            ],
            "mechanism_modes": self.n_mechanisms,
            "mechanisms": [
                {"joints": list(m.joints), "bodies": list(m.bodies)} for m in self.mechanisms
            ],
        }


def _beam_motion(b: Beam, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Node positions (f, 3) [m] and displacements (f, 6) of a link from its coordinates.

    Args:
        b: the link as assembled.
        y: (b.size,) its raw coordinates: node DOFs in world axes, then internal ones.
    """
    m = b.nodes.shape[0]
    if b.recovery is None or b.axes is None:
        return b.nodes, y[: 6 * m].reshape(-1, 6)
    stations, psi = b.recovery
    R = b.axes  # rows: the link's local axes in world coordinates
    local = y.copy()
    local[: 6 * m] = (y[: 6 * m].reshape(-1, 3) @ R.T).ravel()  # world -> local axes
    fine = (psi[:, : y.size] @ local).reshape(-1, 3) @ R  # local -> world axes
    points = b.nodes[0] + np.asarray(stations)[:, None] * R[0]
    return points, fine.reshape(-1, 6)


def energies(
    a: Assembly, shapes: FloatArray
) -> tuple[list[dict[str, float]], list[dict[str, float]]]:
    """Strain and kinetic energy fractions per link (and sprung joint) of each mode.

    Args:
        a: the assembly.
        shapes: (dofs, n) mode shapes.

    Returns:
        (strain, kinetic): one dict per mode, fractions summing to 1.
    """
    X = np.asarray(a.T @ shapes)  # (n_raw, n)
    s, lay = a.structure, a.layout
    n = shapes.shape[1]
    strain: list[dict[str, float]] = [dict() for _ in range(n)]
    kinetic: list[dict[str, float]] = [dict() for _ in range(n)]
    for b in s.beams:
        bm = a.beam_mats[b.name]
        o = lay.beam_offset[b.name]
        xb = X[o : o + b.size]
        se = 0.5 * np.einsum("in,in->n", xb, bm.K @ xb)  # bm.K: dense or (a fine mesh) CSR
        ke = 0.5 * np.einsum("in,in->n", xb, bm.M @ xb)
        for k in range(n):
            strain[k][b.name] = float(se[k])
            kinetic[k][b.name] = float(ke[k])
    for r in s.rigid:
        o = lay.rigid_offset[r.name]
        xr = X[o : o + 6]
        for p in r.parts:
            Mp = p.at(r.reference)
            ke = 0.5 * np.einsum("in,ij,jn->n", xr, Mp, xr)
            for k in range(n):
                kinetic[k][p.name] = kinetic[k].get(p.name, 0.0) + float(ke[k])
    for j in s.joints:
        if j.dof and np.any(j.stiffness > 0):
            o = lay.joint_offset[j.name]
            th = X[o : o + j.dof]
            se = 0.5 * np.einsum("in,i,in->n", th, j.stiffness, th)
            for k in range(n):
                strain[k][j.name] = float(se[k])
    for k in range(n):
        for d in (strain[k], kinetic[k]):
            tot = sum(d.values())
            for key in list(d):
                d[key] = d[key] / tot if tot > 0 else 0.0
    return strain, kinetic


def describe_mechanisms(a: Assembly) -> tuple[Mechanism, ...]:
    """Name the joints and bodies that move in each zero-stiffness motion."""
    s = a.structure
    out = []
    N = a.mechanism_theta
    if N.size == 0:
        return ()
    Q, _ = np.linalg.qr(N)
    X = np.asarray(a.T @ a.mechanisms) if a.mechanisms.size else np.zeros((0, 0))
    for k in range(Q.shape[1]):
        v = Q[:, k]
        big = np.abs(v) > 1e-3 * np.abs(v).max()
        names: list[str] = []
        for (ji, _), on in zip(a.free_coords, big, strict=True):
            if on and s.joints[ji].name not in names:
                names.append(s.joints[ji].name)
        bodies: list[tuple[float, str]] = []
        if X.size:
            x = X[:, min(k, X.shape[1] - 1)]
            for b in s.beams:
                o = a.layout.beam_offset[b.name]
                bodies.append((float(np.abs(x[o : o + 6 * b.nodes.shape[0]]).max()), b.name))
            for r in s.rigid:
                o = a.layout.rigid_offset[r.name]
                bodies.append((float(np.abs(x[o : o + 6]).max()), r.name))
        top = max((v for v, _ in bodies), default=0.0)
        # largest motion first; motions equal to round-off (a rigid-body motion moves
        # several bodies alike) by name, so the order does not hang on the last digits
        rank = sorted(bodies, key=lambda b: (-round(b[0] / top, 9) if top > 0 else 0.0, b[1]))
        moving = tuple(n for v, n in rank if v > 1e-6 * top and n != GROUND)
        out.append(Mechanism(tuple(names), moving))
    return tuple(out)
