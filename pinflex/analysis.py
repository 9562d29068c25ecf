"""The pipeline: load -> pose -> structure -> assemble -> solve -> result."""

from __future__ import annotations

import logging
from collections.abc import Mapping, MutableMapping, Sequence
from dataclasses import replace
from typing import Any, cast

import numpy as np
import pinocchio as pin
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.linalg import ArpackError

from pinflex._blas import one_blas_thread
from pinflex.core.assembly import Assembly, assemble, dense
from pinflex.core.assembly.batch import assemble_many
from pinflex.core.autoreduce import (
    error_estimates,
    error_estimates_many,
    family_key,
    link_sizing,
    sized_trial,
    solve_auto,
    trial_holds,
)
from pinflex.core.solvers.batch import BATCH_ROWS_MAX, solve_many
from pinflex.core.solvers.modal import Eigen, solve
from pinflex.core.solvers.roundoff import roundoff_estimates
from pinflex.core.solvers.statics import frame_stiffness, principal
from pinflex.core.solvers.wittrick_williams import solve_continuous
from pinflex.core.structure import Attachment, Structure
from pinflex.errors import ClosureError, ConfigError, PinflexError
from pinflex.options import AUTO, JointStiffness, Options, check_count, make_options
from pinflex.results import ModalResult
from pinflex.robot.motion import (
    REFERENCES,
    FrameStiffness,
    check_reference,
    frame_index,
    reference_map,
)
from pinflex.robot.pose import Pose, Target, pose_at, solve_pose, solve_poses
from pinflex.robot.robot import Robot
from pinflex.robot.sizes import check_assembled, check_finite, check_memory
from pinflex.robot.structure import check_elastic, structure_at
from pinflex.robot.topology import link_body

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

ANALYSIS_FAILURES: tuple[type[Exception], ...] = (PinflexError, np.linalg.LinAlgError,
                                                  ArpackError)
"""What makes the analysis of a pose fail without being a bug: a
:class:`~pinflex.errors.PinflexError` (a loop that does not close, a target out of reach, a
singular model) or a numerical failure of the solvers (a singular or not positive definite
matrix: :class:`numpy.linalg.LinAlgError`, also scipy.linalg's; ARPACK not converging:
:class:`scipy.sparse.linalg.ArpackError`). A map records them with the pose and goes on."""


def assemble_at(
    robot: Robot,
    q: FloatArray,
    formulation: str | None = None,
    beam: str | None = None,
    elements: int | None = None,
    lumped: bool | None = None,
    stiffness: Mapping[str, JointStiffness] | None = None,
    reduce: int | bool | str | None = None,
    *,
    options: Options | Mapping[str, Any] | None = None,
) -> Assembly:
    """Assembled K and M of ``robot`` at a configuration ``q`` the caller already has.

    Args:
        robot: from :func:`pinflex.load`.
        q: (nq,) Pinocchio configuration with the loops closed (not checked here; use
            :func:`pinflex.solve_pose` to find one).
        formulation: shortcut for :attr:`Options.formulation <pinflex.options.Options>`
            (every shortcut that is not None is applied on top of ``options``).
        beam: shortcut for ``Options.beam``.
        elements: shortcut for ``Options.elements``.
        lumped: shortcut for ``Options.lumped``.
        stiffness: shortcut for ``Options.stiffness`` (a mapping {joint: value}).
        reduce: shortcut for ``Options.reduce`` (``"auto"``, with no band to choose
            from, assembles the full mesh).
        options: the analysis options (default: :class:`~pinflex.options.Options()`), or a
            mapping of their fields.

    Returns:
        The :class:`~pinflex.core.assembly.Assembly` (``K``, ``M``, ``T``, ...).
    """
    opts = make_options(options, formulation=formulation, beam=beam, elements=elements,
                        lumped=lumped, stiffness=stiffness, reduce=reduce)
    if opts.reduce == AUTO:  # no frequency band to choose modes from: the mesh as given
        opts = replace(opts, reduce=False)
    return _assemble(robot, np.asarray(q, dtype=float), opts)


def _assemble(robot: Robot, q: FloatArray, opts: Options) -> Assembly:
    s = _checked_structure(robot, q, opts)
    a = assemble(s, opts.formulation, plans=robot.cache)
    check_assembled(a.K, a.M, robot.name)
    return a


def solve_structure(s: Structure, n: int, opts: Options,
                    sizing: Mapping[str, int] | None = None,
                    plan_cache: MutableMapping[Any, Any] | None = None
                    ) -> tuple[Assembly, Eigen, FloatArray]:
    """Assemble and solve a structure: the lowest ``n`` modes and their error bounds.

    With ``reduce="auto"`` each reduced link keeps the fixed-interface modes the band
    needs (:func:`pinflex.core.autoreduce.solve_auto`, its first trial ``sizing`` if
    given); otherwise one assembly and one solve, the bounds of a ``reduce=K`` model
    stated, 0 for the full mesh. ``plan_cache`` (a Robot's ``cache``) keeps the assembly
    plan of each topology between poses.
    """
    def asm(st: Structure) -> Assembly:
        return _checked(assemble(st, opts.formulation, plans=plan_cache))

    def eigen(a: Assembly, keep: NDArray[np.int64]) -> Eigen:
        return _eigen(a, n, keep)

    continuous = any(b.kind == "continuous" for b in s.beams)
    if opts.reduction == AUTO and not continuous and any(b.reduction is not None
                                                         for b in s.beams):
        return solve_auto(s, asm, eigen, opts.tolerance, start=sizing)
    return _solved(asm(s), n, opts, plan_cache)


def solve_structures(ss: Sequence[Structure], n: int, opts: Options,
                     sizing: Mapping[str, int] | None = None,
                     plan_cache: MutableMapping[Any, Any] | None = None
                     ) -> list[tuple[Assembly, Eigen, FloatArray]]:
    """:func:`solve_structure` of many structures (poses of a map), assembled together.

    The same answers, pose by pose (tests/test_batch.py): the assemblies are made at once
    (:func:`~pinflex.core.assembly.batch.assemble_many`), then each pose is solved and
    bounded as :func:`solve_structure` does. With ``reduce="auto"`` it is each pose's first
    trial with ``sizing`` that is assembled together; a pose whose trial fails its bound
    takes :func:`solve_structure`, which grows it. Continuous links, or an automatic
    reduction without a sizing, are solved pose by pose.

    Raises:
        PinflexError, numpy.linalg.LinAlgError: as :func:`solve_structure`, for the first
            pose that fails (the others are not returned).
    """
    continuous = any(b.kind == "continuous" for s in ss for b in s.beams)
    auto = opts.reduction == AUTO and any(b.reduction is not None for s in ss for b in s.beams)
    if continuous or (auto and not sizing):
        return [solve_structure(s, n, opts, sizing, plan_cache) for s in ss]
    if not auto:
        return [_solved(_checked(a), n, opts, plan_cache)
                for a in assemble_many(ss, opts.formulation, plan_cache)]
    sizing = cast("Mapping[str, int]", sizing)
    memo: dict[tuple[int, ...], tuple[Any, ...]] = {}  # the structures of ss are alive
    trials = [sized_trial(s, sizing, memo) for s in ss]
    asms = assemble_many([t[0] for t in trials], opts.formulation, plan_cache)
    eigs = eigens([_checked(a) for a in asms], n)
    # the bounds of poses of one layout, families and mode count at once (the same numbers)
    alike: dict[tuple[Any, ...], list[int]] = {}
    for k, (a, e) in enumerate(zip(asms, eigs, strict=True)):
        alike.setdefault((id(a.layout), family_key(a.structure), e.shapes.shape), []).append(k)
    est: list[FloatArray] = [np.zeros(0)] * len(ss)
    for at in alike.values():
        got = error_estimates_many([asms[k] for k in at], np.array([eigs[k].omega2 for k in at]),
                                   [eigs[k].shapes for k in at])
        for k, e in zip(at, got, strict=True):
            est[k] = e
    return [(a, e, b) if trial_holds(s, e, b, ks, opts.tolerance)
            else solve_structure(s, n, opts, sizing, plan_cache)
            for s, (_, ks), a, e, b in zip(ss, trials, asms, eigs, est, strict=True)]


def _checked(a: Assembly) -> Assembly:
    check_assembled(a.K, a.M, a.structure.name)  # no NaN/inf reaches the eigensolver
    return a


def eigens(asms: list[Assembly], n: int) -> list[Eigen]:
    """The lowest ``n`` modes of each assembly (poses of a map): the same pairs, bit for bit.

    What :func:`solve_structure` solves at each pose. Poses of one size without
    mechanisms, dense and small (:data:`~pinflex.core.solvers.batch.BATCH_ROWS_MAX`), are
    solved together (:func:`~pinflex.core.solvers.batch.solve_many`); the others, and those
    it leaves, alone.
    """
    out: list[Eigen | None] = [None] * len(asms)
    alike: dict[int, list[int]] = {}
    for k, a in enumerate(asms):
        if isinstance(a.K, np.ndarray) and not a.mechanisms.shape[1] and a.n <= BATCH_ROWS_MAX:
            alike.setdefault(a.n, []).append(k)
    for at in alike.values():
        if len(at) > 1:
            got = solve_many(np.stack([asms[k].K for k in at]),
                             np.stack([asms[k].M for k in at]), n)
            for k, e in zip(at, got, strict=True):
                out[k] = e
    return [e if e is not None else _eigen(a, n, np.arange(a.n))
            for a, e in zip(asms, out, strict=True)]


def _eigen(a: Assembly, n: int, keep: NDArray[np.int64]) -> Eigen:
    """The lowest ``n`` modes of an assembly over its coordinates ``keep``."""
    # an assembly is exactly symmetric, and so its blocks (tests/test_invariants.py)
    if keep.size == a.n:
        return solve(a.K, a.M, n, a.mechanisms, check_symmetric=False)
    if sp.issparse(a.K):
        Ks, Ms = a.K[keep][:, keep], a.M[keep][:, keep]
    else:
        ix = np.ix_(keep, keep)
        Ks, Ms = dense(a.K)[ix], dense(a.M)[ix]
    return solve(Ks, Ms, n, a.mechanisms[keep], check_symmetric=False)


def _solved(a: Assembly, n: int, opts: Options, plan_cache: MutableMapping[Any, Any] | None
            ) -> tuple[Assembly, Eigen, FloatArray]:
    """One solve of an assembly (no automatic reduction), and its bounds."""
    continuous = any(b.kind == "continuous" for b in a.structure.beams)
    eig = solve_continuous(a, n) if continuous else solve(a.K, a.M, n, a.mechanisms,
                                                          check_symmetric=False)
    if sp.issparse(a.K) and not any(b.reduction is not None for b in a.structure.beams):
        _warn_roundoff(a, eig, opts.tolerance, plan_cache)
    return a, eig, error_estimates(a, eig.omega2, eig.shapes)


def _warn_roundoff(a: Assembly, eig: Eigen, tolerance: float,
                   cache: MutableMapping[Any, Any] | None) -> None:
    """Say so when a large full mesh's round-off may exceed the reductions' tolerance.

    A finely meshed link's stiffness entries grow as the cube of its element count; a low
    mode's frequency then carries their rounding (the 3T1R with 400 Euler elements per
    link: 7.9e-4 off its converged first frequency, the default reduction 7.6e-10).
    Estimated once per model size in ``cache`` (a Robot's: the first pose of a map or an
    Analyzer says it, the next poses of the same mesh cost nothing more).
    """
    key = ("round-off checked", a.n)
    if cache is not None:
        if key in cache:
            return
        cache[key] = True
    est = roundoff_estimates(a.K, a.M, eig.omega2, eig.shapes)
    if est.size and float(est.max()) > tolerance:
        k = int(np.argmax(est))
        log.warning("robot %r: the full mesh (%d DOFs) may carry round-off of up to %.1e in "
                    "its frequencies (mode %d, a first-order estimate); the default "
                    "reduction (reduce=\"auto\") keeps the links' digits",
                    a.structure.name, a.n, float(est[k]), k + 1)


def modes(
    robot: Robot,
    pose: str | Mapping[str, float] | Target | None = None,
    n: int | None = None,
    formulation: str | None = None,
    beam: str | None = None,
    elements: int | None = None,
    lumped: bool | None = None,
    stiffness: Mapping[str, JointStiffness] | None = None,
    reduce: int | bool | str | None = None,
    *,
    tolerance: float | None = None,
    options: Options | Mapping[str, Any] | None = None,
    q: Any = None,
) -> ModalResult:
    """Natural frequencies and mode shapes of a robot at a pose.

    Args:
        robot: from :func:`pinflex.load`.
        pose: a pose name of flex.toml, a dict {actuated joint: value [m or rad]}, a
            :class:`~pinflex.robot.pose.Target` (a frame's placement), or None (flex.toml's
            ``analysis.pose``, else actuated joints at 0).
        n: number of modes (default: flex.toml's ``analysis.modes``, else 10).
        formulation: "exact" (joint coordinates kept) or "condensed" (eliminated by
            strain-energy minimisation, the seed paper's eqs. 11-16 and 19).
        beam: element kind for every flexible link, or None for flex.toml's.
        elements: elements per flexible link, or None for flex.toml's.
        lumped: lumped beam mass instead of consistent.
        stiffness: extra joint stiffness {joint: [N/m or N m/rad] or "locked"}.
        reduce: ``"auto"`` (default: each meshed link reduced onto its attachment nodes
            with the modes the band needs, an error bound per mode in the result),
            ``False`` (the full mesh as given) or K (Craig-Bampton, K modes per link).
        tolerance: with ``reduce="auto"``, the bound on each mode's relative frequency
            error against the full mesh (default 1e-4); larger is faster.
        options: the analysis options (an :class:`~pinflex.options.Options` or a mapping
            of its fields); the shortcuts above are applied on top.
        q: (nq,) a Pinocchio configuration the caller already has (instead of ``pose``):
            the loops are checked there, not solved again.

    Returns:
        The :class:`~pinflex.results.ModalResult`.

    Raises:
        PinflexError: bad input, a loop that does not close (or is open at ``q``: a
            ClosureError naming the closure and the gap), nothing elastic.
    """
    opts = make_options(options, formulation=formulation, beam=beam, elements=elements,
                        lumped=lumped, stiffness=stiffness, reduce=reduce,
                        tolerance=tolerance)
    return _modes(robot, pose, n, opts, q=q)[0]


def _pose(robot: Robot, pose: str | Mapping[str, float] | Target | None, q: Any,
          q0: FloatArray | None = None) -> Pose:
    """The pose of ``q`` (checked) or of ``pose`` (solved)."""
    if q is None:
        return solve_pose(robot, pose, q0=q0)
    if pose is not None:
        raise ConfigError("give either a pose or q, not both")
    return pose_at(robot, q)


def _modes(
    robot: Robot,
    pose: str | Mapping[str, float] | Target | None,
    n: int | None,
    opts: Options,
    q0: FloatArray | None = None,
    q: Any = None,
) -> tuple[ModalResult, Assembly]:
    n_modes = robot.flex.modes if n is None else check_count(n, "number of modes n", 1)
    with one_blas_thread():  # small dense LAPACK work: one thread is faster (see _blas)
        p, s = _prepare(robot, pose, opts, q, q0)
        at_ref = s if pose is None and q is None and q0 is None else None
        sizing = reduction_sizing(robot, n_modes, opts, at_ref) \
            if opts.reduction == AUTO else None
        solved = solve_structure(s, n_modes, opts, sizing, robot.cache)
    return _result(robot, p, opts, solved), solved[0]


def _prepare(robot: Robot, pose: str | Mapping[str, float] | Target | None, opts: Options,
             q: Any = None, q0: FloatArray | None = None) -> tuple[Pose, Structure]:
    """The pose (loops closed) and the structure at it, checked."""
    p = _pose(robot, pose, q, q0)
    return p, _structure(robot, p, opts)


def _structure(robot: Robot, p: Pose, opts: Options) -> Structure:
    """The structure at a pose, checked."""
    return _checked_structure(robot, p.q, opts)


def _checked_structure(robot: Robot, q: FloatArray, opts: Options) -> Structure:
    """The structure at configuration ``q``, checked."""
    s = structure_at(robot, q, opts)
    check_finite(s)
    check_elastic(robot, s)
    check_memory(s, robot.name)  # before anything of the model's size is allocated
    return s


def _result(robot: Robot, p: Pose, opts: Options,
            solved: tuple[Assembly, Eigen, FloatArray]) -> ModalResult:
    a, eig, est = solved
    res = ModalResult(
        robot=robot.name,
        pose=p.name,
        q=p.q,
        formulation=opts.formulation,
        frequencies_hz=eig.frequencies_hz,
        shapes=eig.shapes,
        assembly=a,
        error_estimate=est,
        robot_object=robot,
        actuators=dict(p.actuated),
    )
    if log.isEnabledFor(logging.INFO):
        for i, m in enumerate(res.mechanisms):
            log.info("mechanism mode %d: %s", i + 1, m.describe())
    return res


_UNSIZED = object()
"""What :func:`reduction_sizing` finds in a robot's cache before its first sizing."""


def reduction_sizing(robot: Robot, n: int, opts: Options, reference: Structure | None = None
            ) -> Mapping[str, int] | None:
    """Modes per reduced link for the first trial of the automatic reduction (cached).

    A :class:`~pinflex.core.autoreduce.Sizing`: {link: modes}, and the links that keep
    residual vectors with their models (made here, once). Predicted by the error bound from
    one solve at the robot's reference pose
    (flex.toml's ``analysis.pose``, else the actuated joints at 0), every fixed-interface
    mode of the first :data:`~pinflex.core.autoreduce.CAP` assembled. It depends on the
    robot and the options only, so a pose's answer does not depend on the poses analysed
    before it; each pose checks it by the bound and grows it where it is not enough.
    None (every assembled mode tried first) if the reference pose does not close.

    Args:
        robot: the robot.
        n: modes per analysis.
        opts: the options.
        reference: the structure at the reference pose, if the caller has it.
    """
    key = ("auto sizing", opts, n)
    found = robot.cache.get(key, _UNSIZED)  # one lookup (None is a sizing: every mode)
    if found is not _UNSIZED:
        return cast("Mapping[str, int] | None", found)
    s = reference
    if s is None:
        try:
            ref = solve_pose(robot, None)
        except ClosureError as exc:
            log.info("automatic reduction: the reference pose does not close (%s); every "
                     "assembled link mode is tried first at each pose", exc)
            robot.cache[key] = None
            return None
        s = _checked_structure(robot, ref.q, opts)
    if not any(b.reduction is not None for b in s.beams):
        robot.cache[key] = None
        return None
    a, eig, _ = solve_structure(s, n, opts, plan_cache=robot.cache)
    # s's links carry their whole families: what residual vectors are made from
    sizing = link_sizing(a, eig, opts.tolerance, {b.name: b for b in s.beams})
    log.debug("automatic reduction: first trial %s link modes", sizing)
    robot.cache[key] = sizing
    return sizing


class Analyzer:
    """Repeated analyses of one robot with fixed options, for maps and optimisation loops.

    What does not change with the pose (the topology, each link's matrices in its own
    axes, reductions) is built on the first call and reused (cached on the Robot, keyed
    by value). With ``warm_start`` each pose's loop closure starts from the previous
    pose's configuration, so neighbouring poses stay on one assembly branch; it is off by
    default because a robot whose pose the actuators do not determine (the 2-PRRR keeps 3
    rigid-body dof) would then drift along its free motions and give other numbers than
    :func:`modes`.

    Args:
        robot: from :func:`pinflex.load`.
        n: modes per pose.
        formulation, beam, elements, lumped, stiffness, reduce: shortcuts for
            :class:`~pinflex.options.Options` fields, as in :func:`modes`.
        warm_start: start each loop closure from the previous pose.
        tolerance: shortcut for ``Options.tolerance``, as in :func:`modes`.
        options: the analysis options (an :class:`~pinflex.options.Options` or a
            mapping of its fields); the shortcuts are applied on top.
    """

    def __init__(self, robot: Robot, n: int | None = None, formulation: str | None = None,
                 beam: str | None = None, elements: int | None = None,
                 lumped: bool | None = None,
                 stiffness: Mapping[str, JointStiffness] | None = None,
                 reduce: int | bool | str | None = None, warm_start: bool = False, *,
                 tolerance: float | None = None,
                 options: Options | Mapping[str, Any] | None = None) -> None:
        self.robot = robot
        self.n = None if n is None else check_count(n, "number of modes n", 1)
        self.options = make_options(options, formulation=formulation, beam=beam,
                                    elements=elements, lumped=lumped, stiffness=stiffness,
                                    reduce=reduce, tolerance=tolerance)
        self._q: FloatArray | None = None
        self.warm_start = warm_start

    def modes(self, pose: str | Mapping[str, float] | Target | None = None, *,
              q: Any = None) -> ModalResult:
        """Natural frequencies and modes at a pose, or at a configuration ``q`` (:func:`modes`)."""
        if q is not None:
            res, _ = _modes(self.robot, pose, self.n, self.options, q=q)
            self._q = res.q
            return res
        try:
            q0 = self._q if self.warm_start else None
            res, _ = _modes(self.robot, pose, self.n, self.options, q0=q0)
        except ClosureError as exc:
            if self._q is None or not self.warm_start:
                raise
            log.warning("pose %s: the loop closure from the previous pose failed (%s); solved "
                        "again from the URDF zero pose, which may be another assembly branch",
                        pose if isinstance(pose, str) else "given", exc)
            res, _ = _modes(self.robot, pose, self.n, self.options)  # from the URDF zero pose
        self._q = res.q
        return res

    def modes_many(self, poses: Sequence[str | Mapping[str, float] | Target | None], *,
                   errors: str = "raise") -> list[ModalResult | Exception]:
        """:meth:`modes` at many poses, the same answers, faster: assembled together.

        Each pose's loops are closed as :meth:`modes` closes them, the poses' Newton
        iterations together (:func:`~pinflex.robot.pose.solve_poses`), and its structure
        made; the assemblies of all poses are then made at once
        (:func:`~pinflex.core.assembly.batch.assemble_many`) and each pose solved. What a
        pose gives does not depend on the others (nor on ``warm_start``, which this method
        does not use). A map analyses its poses in chunks this way.

        Args:
            poses: as :meth:`modes`' ``pose``, one per analysis.
            errors: ``"raise"``: the first pose that fails raises; ``"return"``: its
                entry is the exception (one of :data:`ANALYSIS_FAILURES`), the other
                poses are analysed.

        Returns:
            One :class:`~pinflex.results.ModalResult` (or exception) per pose, in order.
        """
        if errors not in ("raise", "return"):
            raise ConfigError(f"errors = {errors!r} is unknown; valid: raise, return")
        robot, opts = self.robot, self.options
        n_modes = robot.flex.modes if self.n is None else self.n
        out: list[ModalResult | Exception | None] = [None] * len(poses)
        ready: list[tuple[int, Pose, Structure]] = []
        with one_blas_thread():
            for i, p in enumerate(solve_poses(robot, poses)):  # their Newtons together
                try:
                    if isinstance(p, Exception):
                        raise p
                    ready.append((i, p, _structure(robot, p, opts)))
                except ANALYSIS_FAILURES as exc:  # this pose only
                    if errors == "raise":
                        raise
                    out[i] = exc
            sizing = reduction_sizing(robot, n_modes, opts) if opts.reduction == AUTO \
                and ready else None
            solved: list[tuple[Assembly, Eigen, FloatArray]] | None = None
            try:
                solved = solve_structures([r[2] for r in ready], n_modes, opts, sizing,
                                          robot.cache)
            except ANALYSIS_FAILURES as exc:
                if errors == "raise":
                    raise
                log.debug("a pose failed in the solve of %d poses together (%s): each "
                          "solved alone", len(ready), exc)
            for k, (i, p, s) in enumerate(ready):
                if solved is not None:
                    out[i] = _result(robot, p, opts, solved[k])
                    continue
                try:
                    out[i] = _result(robot, p, opts,
                                     solve_structure(s, n_modes, opts, sizing, robot.cache))
                except ANALYSIS_FAILURES as exc:
                    out[i] = exc
        return cast("list[ModalResult | Exception]", out)

    def stiffness(self, frame: str | int,
                  pose: str | Mapping[str, float] | Target | None = None, *,
                  q: Any = None, reference: Any = pin.LOCAL) -> FrameStiffness:
        """Cartesian stiffness of a frame at a pose (or ``q``) with this Analyzer's options."""
        return stiffness(self.robot, frame, pose, options=self.options, q=q,
                         reference=reference)


def stiffness(
    robot: Robot,
    frame: str | int,
    pose: str | Mapping[str, float] | Target | None = None,
    formulation: str | None = None,
    beam: str | None = None,
    elements: int | None = None,
    stiffness: Mapping[str, JointStiffness] | None = None,
    *,
    lumped: bool | None = None,
    reduce: int | bool | str | None = None,
    options: Options | Mapping[str, Any] | None = None,
    q: Any = None,
    reference: Any = pin.LOCAL,
) -> FrameStiffness:
    """Cartesian stiffness of a frame (the platform, the tool) at a pose.

    Static condensation of the assembled stiffness onto the frame's six displacements,
    actuators locked (or with their flex.toml stiffness).

    Args:
        robot: from :func:`pinflex.load`.
        frame: a Pinocchio frame name (link, joint or fixed-joint frame) or id.
        pose: as in :func:`modes`.
        formulation: shortcut for ``Options.formulation``, as in :func:`modes`.
        beam: shortcut for ``Options.beam``.
        elements: shortcut for ``Options.elements``.
        stiffness: shortcut for ``Options.stiffness``.
        lumped: shortcut for ``Options.lumped``.
        reduce: shortcut for ``Options.reduce``.
        options: the analysis options (an :class:`~pinflex.options.Options` or a mapping
            of its fields); the shortcuts are applied on top.
        q: (nq,) a configuration the caller has (instead of ``pose``): loops checked there.
        reference: ``pin.LOCAL`` (frame axes at its origin, the default),
            ``pin.LOCAL_WORLD_ALIGNED`` (world axes at its origin) or ``pin.WORLD``
            (the spatial motion at the world origin), as Pinocchio defines them.

    Returns:
        :class:`~pinflex.robot.motion.FrameStiffness` (a
        :class:`~pinflex.core.solvers.statics.Stiffness`) in ``reference``, DOF order
        [x y z rx ry rz], units [N/m, N/rad; N m/m, N m/rad].
    """
    opts = make_options(options, formulation=formulation, beam=beam, elements=elements,
                        lumped=lumped, stiffness=stiffness, reduce=reduce)
    fid, name = frame_index(robot, frame, "stiffness frame")
    check_reference(reference)
    if opts.reduce == AUTO:
        # A static answer: Guyan condensation onto the attachment nodes is exact for it,
        # unless the frame sits inside a flexible link (then the full mesh).
        on_link = robot.frame_link[name] in {k for k, v in robot.flex.links.items()
                                             if not v.rigid}
        # (condensed: the full mesh, as Options refuses a reduction for it)
        opts = replace(opts, reduce=0 if not on_link and opts.formulation == "exact"
                       else False)
    with one_blas_thread():
        p = _pose(robot, pose, q)
        a = _assemble(robot, p.q, opts)
        return _stiffness_at(robot, a, p.q, fid, name, p.name, reference)


def stiffness_of(result_or_robot: Any, frame_or_result: Any, frame: str | int | None = None,
                 *, reference: Any = pin.LOCAL) -> FrameStiffness:
    """Cartesian stiffness of a frame from a modal analysis already done (its pose and model).

    ``stiffness_of(result, frame)``; the older ``stiffness_of(robot, result, frame)`` works
    too.

    Args:
        result_or_robot: the result (from :func:`modes` or :meth:`Analyzer.modes`), or
            the robot it is of (older form).
        frame_or_result: the frame (name or id), or the result (older form).
        frame: the frame, in the older form.
        reference: as in :func:`stiffness`.
    """
    if isinstance(result_or_robot, ModalResult):
        result, fr = result_or_robot, frame_or_result
        robot = result.robot_object
        if robot is None:
            raise ConfigError("stiffness_of: this result keeps no robot (it was unpickled): "
                              "use stiffness_of(robot, result, frame)")
    else:
        robot, result, fr = result_or_robot, frame_or_result, frame
    fid, name = frame_index(robot, fr, "stiffness frame")
    check_reference(reference)
    with one_blas_thread():
        return _stiffness_at(robot, result.assembly, result.q, fid, name, result.pose,
                             reference)


def _stiffness_at(robot: Robot, a: Assembly, q: FloatArray, fid: int, frame: str,
                  pose_name: str, reference: Any = pin.LOCAL) -> FrameStiffness:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    M = data.oMf[fid]
    body = structure_body(robot, robot.frame_link[frame], a)
    X = None if reference == pin.LOCAL else reference_map(M, reference)
    Kc, Cc, V = frame_stiffness(a, Attachment(body, M.translation.copy()), M.rotation, X,
                                what=f"frame {frame!r}")
    Cf = Cc  # the finite compliance, for wrenches that do no work on the free motions
    if V.size:
        U = sla.null_space(V.T)
        Cf = U @ sla.solve(U.T @ Kc @ U, U.T, assume_a="pos")
    return FrameStiffness(frame, pose_name, q, Kc, Cc, V, principal(Cf[:3, :3], V[:3]),
                          principal(Cf[3:, 3:], V[3:]), REFERENCES[reference])


def structure_body(robot: Robot, link: str, a: Assembly) -> str:
    """Name of the structural body that URDF ``link`` belongs to in an assembly."""
    s = a.structure
    if link in {b.name for b in s.beams}:
        return link
    for r in s.rigid:
        if link == r.name or link in {p.name for p in r.parts}:
            return r.name
    return link_body(robot, link)
