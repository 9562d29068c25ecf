"""Automatic Craig-Bampton reduction of meshed links, with an a-posteriori error bound.

Every meshed link is reduced onto its attachment nodes (Craig-Bampton). Each link keeps
its first :data:`CAP` fixed-interface modes (all, if it has fewer), and more when the
frequency band asked for needs them: all the link's fixed-interface modes up to
:data:`BAND` times the highest frequency requested, and more until the error bound of
every requested mode is below :data:`TOLERANCE`.

The error bound. A Craig-Bampton model is a Rayleigh-Ritz (Galerkin) projection of the
full mesh, so its eigenvalues are upper bounds (``theta_j >= lambda_j``). The full space
splits K-orthogonally into the reduced space and the link interiors' fixed-interface
modes not kept, and the residual ``r = K phi - theta M phi`` of an expanded reduced
eigenpair is orthogonal to the reduced space. Hence its ``K^-1`` norm is computed link by
link from the boundary motion only:

    eta^2 = ||r||^2_{K^-1} / ||phi||^2_K = theta * sum_links u_b^T E_k u_b,

with ``E_k`` of :class:`~pinflex.core.structure.LinkReduction` (pose-independent, in the
link's axes: one 12x12 quadratic form per link and mode). The full mesh has an eigenvalue
``lambda`` with ``|theta / lambda - 1| <= eta``, so with ``theta >= lambda`` the reported
relative frequency error ``sqrt(1 + eta) - 1`` bounds ``(f_reduced - f_full) / f_full``
(for an isolated mode; within a cluster of modes closer than their bounds, it bounds the
distance to the nearest full-mesh frequency). For the ``exact`` formulation the bound is
rigorous; with ``condensed`` the strain-energy rows are those of the reduced link, and
the bound is the reduction error of the link interiors only.

Residual vectors. A link may keep, instead of some modes, the interior's static response
to the inertia the kept modes leave (:func:`pinflex.core.families.residual_model`): still a
Galerkin projection, whose residual lies in the modes left out, so the same bound holds
with ``u^T E u`` replaced by the residual's norm over ``theta^2`` (:func:`_forms`, three
12x12 forms per link). :func:`link_sizing` chooses them where they reach the bound with
fewer DOFs.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from pinflex.core.assembly import Assembly
from pinflex.core.families import (
    ResidualModel,
    family_size,
    n_boundary,
    residual_basis,
    residual_directions,
    residual_model,
    tail_forms,
    truncate,
    whole_clusters,
    whole_directions,
    with_residual,
)
from pinflex.core.solvers.modal import Eigen
from pinflex.core.structure import Beam, LinkReduction, Structure, evolve

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

BAND = 3.0
"""Fixed-interface modes kept: those below ``BAND`` x the highest requested frequency."""

TOLERANCE = 1e-4
"""Bound on the relative frequency error of every requested mode (0.01 %)."""

SAFETY = 2.0
"""Factor on the second-order estimate (it neglects the interaction of reduced modes)."""

ROUNDOFF = 1e-8
"""Floor of a reduced model's estimate: the dense eigensolvers' relative round-off on a
low mode of a stiff robot (the full mesh and a reduction keeping every fixed-interface
mode differ by up to 1e-9 on the 3-T1R's first mode); differences below it are not
resolved."""

CAP = 12
"""Fixed-interface modes per link assembled and solved for at first (more only if the band
or the bound needs them)."""


def _link_terms(a: Assembly, shapes: FloatArray) -> list[tuple[str, LinkReduction, FloatArray]]:
    """Each reduced link's boundary motion in its local axes, (nb, n) per link."""
    links, ul = _boundary_motions(a, shapes)
    return [(b.name, cast(LinkReduction, b.reduction), ul[i]) for i, b in enumerate(links)]


def _boundary_motions(a: Assembly, shapes: FloatArray
                      ) -> tuple[list[Beam], FloatArray | list[FloatArray]]:
    """The reduced links and their boundary motions in local axes.

    Returns:
        The links, and their motions: one (L, nb, n) array when they have as many
        attachment nodes, else a list of (nb_i, n).
    """
    return _motions_many([a], [shapes])


def _motions_many(asms: list[Assembly], shapes: list[FloatArray]
                  ) -> tuple[list[Beam], FloatArray | list[FloatArray]]:
    """:func:`_boundary_motions` of poses of one layout, poses as more columns.

    Each link's columns are pose after pose, each its ``n`` modes: (L, nb, P n), or a list
    of (nb_i, P n).
    """
    a = asms[0]
    n = shapes[0].shape[1]
    at = [i for i, b in enumerate(a.structure.beams) if b.reduction is not None]
    links = [a.structure.beams[i] for i in at]
    if not links:
        return [], []
    nbs = [n_boundary(b) for b in links]
    offsets = a.layout.beam_offset
    starts = np.array([offsets[b.name] for b in links])
    eye = np.eye(3)
    R = np.array([[eye if (r := x.structure.beams[i].axes) is None else r for i in at]
                  for x in asms])  # (P, L, 3, 3)
    nb = nbs[0]
    if nbs.count(nb) == len(nbs):  # links with as many attachment nodes: one block
        rows = (starts[:, None] + np.arange(nb)).ravel()
        ub = np.array([x.raw_rows(v, rows) for x, v in zip(asms, shapes, strict=True)]).reshape(
            len(asms), len(links), nb // 3, 3, n)  # world axes, one product per pose
        ul = np.matmul(R[:, :, None], ub).reshape(len(asms), len(links), nb, n)
        return links, np.ascontiguousarray(ul.transpose(1, 2, 0, 3)).reshape(
            len(links), nb, -1)
    rows = np.concatenate([np.arange(o, o + k) for o, k in zip(starts, nbs, strict=True)])
    ub = np.array([x.raw_rows(v, rows) for x, v in zip(asms, shapes, strict=True)]
                  ).reshape(len(asms), -1, 3, n)
    flat = np.matmul(np.repeat(R, [k // 3 for k in nbs], axis=1), ub).reshape(len(asms), -1, n)
    ends = np.cumsum(nbs)
    return links, [np.ascontiguousarray(flat[:, e - k : e].transpose(1, 0, 2)).reshape(k, -1)
                   for k, e in zip(nbs, ends, strict=True)]


def family_key(s: Structure) -> tuple[tuple[int, int, int, int], ...]:
    """What :func:`error_estimates_many` needs equal for poses bounded together.

    Per reduced link, the identity of its family's arrays and the modes it keeps: poses of
    one robot sized alike share them.
    """
    return tuple((id(r.G), id(r.C if r.C.base is None else r.C.base), r.omega2.size,
                  id(r.V)) for b in s.beams if (r := b.reduction) is not None)


def _forms(red: LinkReduction, U: FloatArray, L: int, k: int,
           residual: tuple[FloatArray, FloatArray] | None = None) -> tuple[FloatArray, float]:
    """(L, n) ``u^T E_k u`` of links of this family keeping its first ``k`` modes, and the cut.

    ``U``: (nb, L n) the boundary motions of L links of this family side by side (link
    after link, each its n columns): one product for all.

    ``residual``: for links with residual vectors, (r, L n) their amplitudes ``zeta`` and
    (n,) each mode's eigenvalue ``theta`` (all > 0: the elastic modes; else the form
    without them, conservative). The interior residual is then, in the modal
    basis, ``c_j (d - theta a / omega_j^2)`` on each mode ``j`` left out (``a = V zeta``,
    ``d = a - theta u``), none on the modes kept (Galerkin), so its ``K_ii^-1`` norm is
    ``d^T E d - 2 theta d^T E1 a + theta^2 a^T E2 a``, the form ``Q`` of
    :class:`~pinflex.core.structure.LinkReduction` over ``[d; theta a]``; divided by
    ``theta^2`` it takes the place of ``u^T E u`` (what it is with no residual vector,
    ``a = 0``).
    """
    cut = float(red.omega2[k]) if k < red.omega2.size else red.cut
    if (residual is not None and red.V is not None and red.Q is not None
            and np.all(residual[1] > 0.0)):
        Z, theta = residual  # (r, L n) and (n,)
        nb = U.shape[0]
        A = (red.V @ Z).reshape(nb, L, -1)  # a, link after link
        B = np.concatenate([(A - U.reshape(nb, L, -1) * theta).reshape(nb, -1),
                            (A * theta).reshape(nb, -1)])  # [d; theta a]
        f = np.einsum("ij,ij->j", B, red.Q @ B).reshape(L, -1)
        return np.maximum(f / (theta * theta), 0.0), cut
    c = red.C[:k] @ U  # (k, L n)
    q = np.einsum("ij,ij->j", U, red.G @ U) - np.einsum("ij,ij->j", c, c / red.omega2[:k, None])
    return np.maximum(q, 0.0).reshape(L, -1), cut


def _bound(theta: FloatArray, lin: FloatArray, quad: FloatArray) -> FloatArray:
    eta = np.sqrt(theta * lin)
    linear = np.sqrt(1.0 + eta) - 1.0
    delta = theta * quad  # relative eigenvalue error, to second order
    with np.errstate(divide="ignore", invalid="ignore"):
        second = np.where(delta < 0.5, SAFETY * (1.0 / np.sqrt(1.0 - np.minimum(delta, 0.5))
                                                 - 1.0), np.inf)
    return np.minimum(linear, second)


def error_estimates(a: Assembly, omega2: FloatArray, shapes: FloatArray,
                    kept: dict[str, int] | None = None,
                    terms: list[tuple[str, LinkReduction, FloatArray]] | None = None
                    ) -> FloatArray:
    """Relative frequency error bound of each mode against the full mesh (see module).

    Args:
        a: the assembly of a structure with reduced links (others contribute nothing).
        omega2: (n,) eigenvalues [rad^2/s^2].
        shapes: (n_q, n) mass-normalised mode shapes.
        kept: fixed-interface modes each link's shapes use (default: all it has).
        terms: each link's boundary motion, if already at hand (:func:`_link_terms`).

    Returns:
        (n,) bounds on ``(f - f_full) / f_full``, at least :data:`ROUNDOFF`; 0 for a
        structure with no reduced link.
    """
    return _estimates([a], omega2[None], [shapes], kept, terms)[0]


def error_estimates_many(asms: list[Assembly], omega2: FloatArray, shapes: list[FloatArray]
                         ) -> FloatArray:
    """:func:`error_estimates` of poses of one layout at once, the same numbers.

    Each column of the bound's forms is one (link, pose, mode): the poses are more columns
    of the same products. The poses' assemblies must have one layout and reduced links of
    the same families (a map's poses of one assembly plan); each link keeps all its modes.

    Args:
        asms: the assemblies, one per pose.
        omega2: (P, n) their eigenvalues [rad^2/s^2].
        shapes: per pose, (n_q, n) the mass-normalised mode shapes.

    Returns:
        (P, n) the bounds.
    """
    return _estimates(asms, omega2, shapes, None, None)


def _estimates(asms: list[Assembly], omega2: FloatArray, shapes: list[FloatArray],
               kept: dict[str, int] | None,
               terms: list[tuple[str, LinkReduction, FloatArray]] | None) -> FloatArray:
    n_p, n = omega2.shape
    theta = np.maximum(omega2, 0.0).ravel()  # (P n,): pose after pose, each its n modes
    lin = np.zeros(n_p * n)  # sum of u^T E u: the rigorous (linear) residual bound
    quad = np.zeros(n_p * n)  # the same, each link's term divided by its spectral gap
    # Links of one family keeping the same modes (equal links of a symmetric robot) are
    # taken together: their family's G and C are the same arrays.
    if terms is None:
        links, motions = _motions_many(asms, shapes)
        names = [b.name for b in links]
        reds = [cast(LinkReduction, b.reduction) for b in links]
    else:
        names = [t[0] for t in terms]
        reds = [t[1] for t in terms]
        motions = [t[2] for t in terms]
    groups: dict[tuple[int, int], tuple[LinkReduction, list[int]]] = {}
    for i, (name, red) in enumerate(zip(names, reds, strict=True)):
        k = red.omega2.size if kept is None else kept[name]
        groups.setdefault((id(red.G), k), (red, []))[1].append(i)
    if not groups:
        return np.zeros((n_p, n))
    layout = asms[0].layout
    for (_, k), (red, at) in groups.items():
        if isinstance(motions, np.ndarray):  # (L, nb, P n): the group's links side by side
            sel = motions if len(at) == motions.shape[0] else motions[at]
            U = sel.transpose(1, 0, 2).reshape(motions.shape[1], -1)
        else:
            U = np.stack([motions[i] for i in at], axis=1).reshape(motions[at[0]].shape[0], -1)
        res = None
        if red.V is not None:  # residual vectors: their amplitudes, link after link
            nb, r = U.shape[0], red.V.shape[1]
            offs = np.array([layout.beam_offset[names[i]] for i in at]) + nb + k
            rows = (offs[:, None] + np.arange(r)).ravel()
            Z = np.array([x.raw_rows(v, rows) for x, v in zip(asms, shapes, strict=True)])
            res = (Z.reshape(n_p, len(at), r, n).transpose(2, 1, 0, 3).reshape(r, -1), theta)
        q, cut = _forms(red, U, len(at), k, res)
        qs = q.sum(axis=0)
        lin += qs
        gap = 1.0 - theta / cut
        quad += np.where(gap > 0.0, qs / np.where(gap > 0.0, gap, 1.0), np.inf)
    return np.maximum(_bound(theta, lin, quad), ROUNDOFF).reshape(n_p, n)


def _predict(terms: list[tuple[str, LinkReduction, FloatArray]], omega2: FloatArray,
             ks: dict[str, int], tolerance: float) -> dict[str, int]:
    """Modes per link for which the bound, with these mode shapes, is within tolerance.

    Each link gets an equal share of the budget, spent on the sum over the requested
    modes; a link never keeps fewer modes than those of its fixed-interface spectrum
    below :data:`BAND` x the highest frequency.
    """
    theta = np.clip(omega2, 0.0, None)
    if not terms or not theta.size:
        return ks
    share = 0.5 * tolerance / len(terms)  # delta ~ 2 x the frequency error, SAFETY 2
    out = dict(ks)
    top = float(theta.max())
    for name, red, ul in terms:
        kmax = red.omega2.size
        k0 = max(ks[name], int(np.searchsorted(red.omega2, BAND * BAND * top, side="right")))
        g = np.clip(np.einsum("in,ij,jn->n", ul, red.G, ul), 0.0, None)
        c = red.C @ ul  # (kmax, n)
        q = g[None, :] - np.concatenate([np.zeros((1, theta.size)),
                                         np.cumsum(c * c / red.omega2[:, None], axis=0)])
        cuts = np.append(red.omega2, red.cut)  # (kmax + 1,) the first mode left out
        gap = 1.0 - theta[None, :] / cuts[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(gap > 0.0, theta[None, :] * np.clip(q, 0.0, None) / gap, np.inf)
        # Summed over the requested modes: the choice does not depend on which basis a
        # solver returns for repeated frequencies (nor on the robot's placement).
        fine = np.flatnonzero(d.sum(axis=1)[k0:] <= share)
        out[name] = min(kmax, k0 + int(fine[0]) if fine.size else kmax)
    return out


def solve_auto(
    s: Structure,
    assemble: Callable[[Structure], Assembly],
    eigen: Callable[[Assembly, NDArray[np.int64]], Eigen],
    tolerance: float = TOLERANCE,
    start: Mapping[str, int] | None = None,
) -> tuple[Assembly, Eigen, FloatArray]:
    """Solve with each reduced link keeping the fixed-interface modes the band needs.

    The structure is assembled once with every link carrying up to :data:`CAP`
    fixed-interface modes and solved once with all of them: one eigensolve per pose,
    checked by the bound (a choice of fewer modes would be a choice of generalised
    coordinates, a solve on a sub-matrix, but a first trial with fewer modes to predict
    each link's need costs a second eigensolve, more than the modes it saves). Only if
    the bound fails are more modes assembled (4 x :data:`CAP`), starting from the modes
    already tried and grown as each link's share of the bound predicts.

    With ``start`` (the modes per link :func:`link_sizing` predicted from a solve of the
    same robot at a reference pose) the first eigensolve keeps only those modes, over
    the same assembly: a smaller eigenproblem, checked by the same bound and grown the
    same way where it fails. The answer at a pose depends on that pose and ``start``
    only (not on the poses analysed before it).

    Args:
        s: the structure, its reduced links carrying every fixed-interface mode.
        assemble: structure -> assembly.
        eigen: (assembly, q coordinates kept) -> eigenpairs over those coordinates.
        tolerance: bound on every requested mode's relative frequency error.
        start: fixed-interface modes per link of the first trial (default: every mode
            assembled, :data:`CAP` per link).

    Returns:
        (assembly, eigenpairs over all its coordinates (zero on those not kept), bounds).
    """
    if start:
        got = _sized(s, assemble, eigen, start, tolerance)
        if got is not None:
            return got
    cap = CAP
    while start and cap < max(start.values()):  # the caps a sizing solve went through
        cap = 4 * cap
    tried: int | None = None  # modes per link of the first trial at a grown cap
    while True:
        fam = {b.name: truncate(b, whole_clusters(b.reduction.omega2, min(cap, family_size(b))))
               if b.reduction is not None and family_size(b) else b for b in s.beams}
        st = replace(s, beams=tuple(fam[b.name] for b in s.beams))
        a = assemble(st)
        kmax = {name: family_size(b) for name, b in fam.items() if family_size(b)}
        first = _internal_q(a, kmax)
        if first is None:  # a modal coordinate was eliminated: solve with them all
            eig = eigen(a, np.arange(a.n))
            return a, eig, error_estimates(a, eig.omega2, eig.shapes)
        if tried is not None:
            ks = {n: min(tried, k) for n, k in kmax.items()}
        elif start:
            ks = {n: min(start.get(n, k), k) for n, k in kmax.items()}
        else:
            ks = dict(kmax)
        ks = _whole(fam, ks)
        for _ in range(8):
            keep = _kept(a.n, first, kmax, ks)
            eig = _padded(eigen(a, keep), keep, a.n)
            terms = _link_terms(a, eig.shapes)
            est = error_estimates(a, eig.omega2, eig.shapes, ks, terms)
            if not est.size or (float(est.max()) <= tolerance
                                and _band_kept(s, eig.omega2, ks)):
                return a, eig, est
            grow = _predict(terms, eig.omega2, ks, tolerance)
            if grow == ks:
                grow = {name: min(kmax[name], k + max(1, k // 2)) for name, k in ks.items()}
            grow = _whole(fam, grow)
            if grow == ks:
                break
            ks = grow
        if all(cap >= family_size(b) for b in s.beams):
            log.info("automatic reduction: every fixed-interface mode kept; largest error "
                     "bound %.3g", float(est.max()))
            return a, eig, est
        tried = cap
        cap = 4 * cap


def _sized(s: Structure, assemble: Callable[[Structure], Assembly],
           eigen: Callable[[Assembly, NDArray[np.int64]], Eigen], start: Mapping[str, int],
           tolerance: float) -> tuple[Assembly, Eigen, FloatArray] | None:
    """The first trial of a sized robot: each link assembled with its ``start`` modes.

    The same model as the trial over a :data:`CAP` assembly (a truncated family is the
    leading block of the full one), assembled smaller. None if the bound or the band
    fails: :func:`solve_auto` then grows it over a larger assembly.
    """
    st, ks = sized_trial(s, start)
    a = assemble(st)
    eig = eigen(a, np.arange(a.n))
    est = error_estimates(a, eig.omega2, eig.shapes)
    return (a, eig, est) if trial_holds(s, eig, est, ks, tolerance) else None


def sized_trial(s: Structure, start: Mapping[str, int],
                memo: dict[tuple[int, ...], tuple[Any, ...]] | None = None
                ) -> tuple[Structure, dict[str, int]]:
    """The structure of :func:`solve_auto`'s first trial with a sizing, and its modes per link.

    Each reduced link truncated to its ``start`` modes (whole clusters), or as the sizing's
    residual model keeps it. ``memo``: :func:`~pinflex.core.families.truncate`'s, shared
    by structures alive together (the poses of a map's chunk: their links' truncations are
    then the same arrays, made once); None: one for this structure.
    """
    sized = {b.name: b for b in s.beams if family_size(b)}
    ks = _whole(sized, {name: min(start.get(name, family_size(b)), family_size(b))
                        for name, b in sized.items()})
    if memo is None:
        memo = {}  # equal links truncated once
    models = start.models if isinstance(start, Sizing) else {}
    st = evolve(s, beams=tuple(
        (with_residual(b, models[b.name]) if b.name in models
         else truncate(b, ks[b.name], memo)) if b.name in ks else b for b in s.beams))
    return st, ks


def trial_holds(s: Structure, eig: Eigen, est: FloatArray, ks: dict[str, int],
                tolerance: float) -> bool:
    """True when a sized trial's answer stands: its bound within ``tolerance``, its band kept.

    Else :func:`solve_auto` grows the trial (logged at DEBUG level).
    """
    if est.size and (float(est.max()) > tolerance or not _band_kept(s, eig.omega2, ks)):
        log.debug("automatic reduction: the sized trial's bound %.3g fails; grown",
                  float(est.max()))
        return False
    return True


MARGIN = 0.5
"""Share of the tolerance a sizing aims at (room for the other poses of the robot)."""


@dataclass(frozen=True, eq=False)
class Sizing(Mapping[str, int]):
    """Fixed-interface modes per reduced link (the mapping), and residual vectors per link.

    A mapping {link: modes} as the sizing always was; ``models`` {link: its family with
    those modes and residual vectors} for the links that also keep residual vectors
    (:func:`pinflex.core.families.residual_model`, made once with the sizing; equal links
    share one).
    """

    modes: Mapping[str, int]
    models: Mapping[str, ResidualModel] = field(default_factory=dict)

    @property
    def residual(self) -> dict[str, int]:
        """Residual vectors per link that keeps some."""
        return {name: int(cast(FloatArray, m.reduction.V).shape[1])
                for name, m in self.models.items()}

    def __getitem__(self, name: str) -> int:
        return self.modes[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.modes)

    def __len__(self) -> int:
        return len(self.modes)

    def __repr__(self) -> str:
        return f"Sizing({dict(self.modes)!r}, residual={self.residual!r})"


def _predicted_forms(red: LinkReduction, k: int, ul: FloatArray, theta: FloatArray
                     ) -> Iterator[tuple[int, FloatArray, FloatArray]]:
    """Per number ``r`` of residual vectors, ascending: the bound's predicted (n,) terms.

    For a whole family ``red`` keeping ``k`` modes; a repeated direction is never split
    (:func:`~pinflex.core.families.whole_directions`). As in :func:`_forms`, with the
    residual amplitudes predicted quasi-static, ``a = theta P u`` (``P`` the projection on
    the vectors' ``r`` directions): ``u_o^T E u_o + 2 theta u_o^T E1 u_p + theta^2 u_p^T E2
    u_p`` with ``u_p = P u``, ``u_o = u - u_p``; ``ul``: (L, nb, n) the boundary motions of
    the family's L links (local axes).
    """
    E, E1, E2 = tail_forms(red, k)
    lam, U = residual_basis(E)
    L = ul.shape[0]
    # the motions in the directions, largest first: (nb, L n), link after link
    y = U.T @ ul.transpose(1, 0, 2).reshape(U.shape[0], -1)
    F1, F2 = U.T @ E1 @ U, U.T @ E2 @ U
    th = np.tile(theta, L)
    gap = 1.0 - theta / float(red.omega2[k])
    for r in range(1, U.shape[1] + 1):
        if whole_directions(lam, r) != r:  # a repeated direction is kept whole
            continue
        yp, yo = y[:r], y[r:]
        per = (lam[r:] @ (yo * yo)
               + 2.0 * th * np.einsum("ij,ij->j", yo, F1[r:, :r] @ yp)
               + th * th * np.einsum("ij,ij->j", yp, F2[:r, :r] @ yp))
        q = np.clip(per.reshape(L, -1).sum(axis=0), 0.0, None)
        with np.errstate(divide="ignore", invalid="ignore"):
            yield r, q, np.where(gap > 0.0, q / np.where(gap > 0.0, gap, 1.0), np.inf)


def link_sizing(a: Assembly, eig: Eigen, tolerance: float = TOLERANCE,
                families: Mapping[str, Beam] | None = None) -> Sizing:
    """Fixed-interface modes per reduced link that the bound predicts are enough.

    From a solve's mode shapes (:func:`solve_auto`'s answer at a reference pose): equal
    links (one Craig-Bampton family) keep equal modes and are sized together. Each family
    starts from its modes below :data:`BAND` x the highest frequency; then the family
    whose next mode lowers the predicted bound most per DOF added gets it, until the
    worst mode's bound is within :data:`MARGIN` x ``tolerance``. The bound of a
    truncation is the one of :func:`error_estimates` with these shapes, so it is a
    prediction; the poses that use it as their first trial (``start`` of
    :func:`solve_auto`) check it.

    Equal links sized together: where the requested band ends inside a repeated
    frequency of a symmetric robot, the solver's pick of vectors in it (BLAS- and
    driver-dependent) would otherwise size its equal legs apart and split its pairs
    (seen: the 6-UPS's 204.8 Hz pair by 8.5e-6 with n=10).

    Residual vectors. With ``families`` (each reduced link with its whole family, as the
    structure at the pose carries them), a family whose modes beyond the band were added
    for the bound may keep fewer modes and residual vectors instead
    (:func:`pinflex.core.families.with_residual`): the fewest modes plus vectors per link,
    never fewer modes than the band needs, for which the predicted bound stays within
    :data:`MARGIN` x ``tolerance`` (:func:`_predicted_forms`); only where that is fewer
    DOFs than the modes alone. Measured on the 6-UPS as a user meshes it (10 elements per
    leg link, 10 modes): no mode and 5 vectors per link at the default tolerance (138 DOFs
    instead of 150, within 6.8e-7 of the full mesh instead of 2.2e-5), 2 modes and 6 vectors
    at 1e-6 (174 DOFs instead of 426).
    """
    terms = _link_terms(a, eig.shapes)
    theta = np.clip(eig.omega2, 0.0, None)
    if not terms or not theta.size:
        return Sizing({})
    top = BAND * BAND * float(theta.max())
    fams: dict[int, list[tuple[str, LinkReduction, FloatArray]]] = {}
    for t in terms:
        fams.setdefault(id(t[1].G), []).append(t)
    groups = list(fams.values())
    lins, quads, ks = [], [], []
    for members in groups:
        red = members[0][1]
        ul = np.stack([m[2] for m in members])  # (L, nb, n)
        g = np.clip(np.sum(ul * (red.G @ ul), axis=1), 0.0, None)  # (L, n)
        c = red.C @ ul  # (L, kmax, n)
        q = np.clip(g[:, None, :] - np.concatenate(
            [np.zeros((len(members), 1, theta.size)),
             np.cumsum(c * c / red.omega2[:, None], axis=1)], axis=1),
            0.0, None).sum(axis=0)  # (kmax + 1, n): u^T E_k u summed over the members
        gap = 1.0 - theta[None, :] / np.append(red.omega2, red.cut)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            quads.append(np.where(gap > 0.0, q / np.where(gap > 0.0, gap, 1.0), np.inf))
        lins.append(q)
        ks.append(whole_clusters(red.omega2, int(np.searchsorted(red.omega2, top, side="right"))))

    def worst(ks: list[int]) -> FloatArray:
        lin = sum(q[k] for q, k in zip(lins, ks, strict=True))
        quad = sum(q[k] for q, k in zip(quads, ks, strict=True))
        return _bound(theta, np.asarray(lin), np.asarray(quad))

    band = list(ks)
    est = worst(ks)
    while float(est.max()) > MARGIN * tolerance:
        # The gain of a family's next mode on the sum over the requested modes: it does
        # not depend on which basis the solver returned for repeated frequencies. Gains
        # that tie (to round-off) grow together, so the choice does not hang on the last
        # digits of the BLAS in use.
        nxt = [whole_clusters(groups[i][0][1].omega2, k + 1) for i, k in enumerate(ks)]
        gain = np.array([float(theta @ (quads[i][k] - quads[i][j])) / ((j - k) * len(groups[i]))
                         if k < lins[i].shape[0] - 1 else -np.inf
                         for i, (k, j) in enumerate(zip(ks, nxt, strict=True))])
        best = float(gain.max())
        if not np.isfinite(best):
            break  # every link keeps all its modes
        for i in np.flatnonzero(gain >= best - 1e-6 * abs(best)):
            ks[i] = nxt[i]
        est = worst(ks)
    residual = _residual_sizing(groups, lins, quads, ks, band, theta, tolerance, families)
    return Sizing({name: k for members, k in zip(groups, ks, strict=True)
                   for name, _, _ in members},
                  {name: model for i, model in residual.items() for name, _, _ in groups[i]})


def _residual_sizing(groups: list[list[tuple[str, LinkReduction, FloatArray]]],
                     lins: list[FloatArray], quads: list[FloatArray], ks: list[int],
                     band: list[int], theta: FloatArray, tolerance: float,
                     families: Mapping[str, Beam] | None) -> dict[int, ResidualModel]:
    """Which families keep residual vectors (group index -> model); ``ks`` updated in place.

    See :func:`link_sizing`. Families taken in turn, each with the others as they stand; one
    model per family (its links share it).
    """
    out: dict[int, ResidualModel] = {}
    if families is None:
        return out
    lin = [q[k] for q, k in zip(lins, ks, strict=True)]
    quad = [q[k] for q, k in zip(quads, ks, strict=True)]
    for i, members in enumerate(groups):
        full = families.get(members[0][0])
        if full is None or full.reduction is None:
            continue
        ul = np.stack([m[2] for m in members])
        w2 = full.reduction.omega2
        others_lin = sum((x for j, x in enumerate(lin) if j != i), np.zeros_like(theta))
        others_quad = sum((x for j, x in enumerate(quad) if j != i), np.zeros_like(theta))
        best: tuple[int, int, FloatArray, FloatArray] | None = None
        k = band[i]
        while k + 1 < (ks[i] if best is None else best[0] + best[1]):  # fewer DOFs only
            most = min(residual_directions(full, k), ks[i] - k - 1)
            for r, ql, qq in _predicted_forms(full.reduction, k, ul, theta) if most else ():
                if r > most or (best is not None and k + r >= best[0] + best[1]):
                    break
                if float(_bound(theta, others_lin + ql, others_quad + qq).max()) \
                        <= MARGIN * tolerance:
                    best = (k, r, ql, qq)
                    break
            k = whole_clusters(w2, k + 1)
        model = None if best is None else residual_model(full, best[0], best[1])
        if model is not None and best is not None:
            ks[i], out[i], lin[i], quad[i] = best[0], model, best[2], best[3]
    return out


def _whole(beams: Mapping[str, Beam], ks: Mapping[str, int]) -> dict[str, int]:
    """``ks`` with no repeated fixed-interface eigenvalue split (:func:`whole_clusters`).

    Found once per spectrum and count: equal links share their family's spectrum.
    """
    found: dict[tuple[int, int], int] = {}
    out = {}
    for name, k in ks.items():
        w = cast(LinkReduction, beams[name].reduction).omega2
        if (id(w), k) not in found:
            found[id(w), k] = whole_clusters(w, k)
        out[name] = found[id(w), k]
    return out


def _band_kept(s: Structure, omega2: FloatArray, ks: dict[str, int]) -> bool:
    """Every link keeps its fixed-interface modes below :data:`BAND` x the top frequency."""
    top = BAND * BAND * float(np.clip(omega2, 0.0, None).max(initial=0.0))
    below: dict[int, int] = {}  # per spectrum: equal links share their family's
    for b in s.beams:
        if b.reduction is None or b.name not in ks:
            continue
        w = b.reduction.omega2
        k = below.get(id(w))
        if k is None:
            k = below[id(w)] = int(np.searchsorted(w, top, side="right"))
        if k > ks[b.name]:
            return False
    return True


def _internal_q(a: Assembly, kmax: dict[str, int]) -> dict[str, int] | None:
    """Q index of each reduced link's first modal coordinate (None: one was eliminated)."""
    masters = a.elimination.masters
    out = {}
    for name, k in kmax.items():
        z0 = a.builder.internal_z[name]
        i = int(np.searchsorted(masters, z0))
        if i + k > masters.size or not np.array_equal(masters[i : i + k], z0 + np.arange(k)):
            return None
        out[name] = i
    return out


def _kept(n: int, first: dict[str, int], kmax: dict[str, int], ks: dict[str, int]
          ) -> NDArray[np.int64]:
    drop = np.zeros(n, dtype=bool)
    for name, i in first.items():
        drop[i + ks[name] : i + kmax[name]] = True
    return np.flatnonzero(~drop)


def _padded(eig: Eigen, keep: NDArray[np.int64], n: int) -> Eigen:
    V = np.zeros((n, eig.shapes.shape[1]))
    V[keep] = eig.shapes
    return replace(eig, shapes=V)
