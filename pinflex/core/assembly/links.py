"""Each flexible link's stiffness and mass: built in its local axes, rotated to the pose.

A straight link's matrices in its own axes depend on its element lengths, section,
material and beam theory, not on the pose: per pose only the rotation
(:func:`rotate_block`) is applied. Who keeps the local matrices between poses is the
caller's business (the Robot adapter stores them in the link's local ``Beam``, and passes
its cache so that equal links share theirs); nothing is cached here otherwise.
"""

from __future__ import annotations

from collections.abc import MutableMapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.elements import beam as beam_elements
from pinflex.core.sections import Material, Section
from pinflex.core.storage import DENSE_MAX
from pinflex.core.structure import Beam, LinkMatrix
from pinflex.errors import ModelError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BeamMatrices:
    """World-axes stiffness and mass of one flexible link over its raw coordinates.

    Attributes:
        K: (6 m + e, 6 m + e) stiffness [N/m, N, N m], nodes then internal coordinates
            (scipy.sparse CSR for a link of more than
            :data:`~pinflex.core.storage.DENSE_MAX` DOFs, as its local matrices).
        M: (6 m + e, 6 m + e) mass.
    """

    K: LinkMatrix
    M: LinkMatrix


def straight_link_matrices(
    lengths: tuple[float, ...], section: Section, material: Material, theory: str, lumped: bool,
    sections: tuple[Section, ...] | None = None,
) -> tuple[LinkMatrix, LinkMatrix]:
    """A straight beam's assembled stiffness and mass in its local axes.

    They depend only on the element lengths, the section, the material and the theory,
    not on the pose: per pose only the rotation is applied. Dense up to
    :data:`~pinflex.core.storage.DENSE_MAX` DOFs, scipy.sparse CSR above (the core's one
    threshold): a 1000-element link's two matrices made dense took 0.8 s and 577 MB, and
    0.7 s more to make them sparse again for its reduction.
    """
    L = np.array(lengths)
    n = L.size
    secs = sections if sections is not None else (section,) * n  # per element
    ky, kz = np.array([s.shear_factors(material.nu) for s in secs]).T
    A, Iy, Iz, J = (np.array([getattr(s, a) for s in secs]) for a in ("A", "Iy", "Iz", "J"))
    E, G, rho = (np.full(n, v) for v in (material.E, material.G, material.rho))
    props = beam_elements.ElementProps(L, A, Iy, Iz, J, E, G, rho, ky, kz)
    sparse = 6 * (n + 1) > DENSE_MAX
    K = beam_elements.assemble_chain(beam_elements.local_stiffness(props, theory), sparse)
    M = beam_elements.assemble_chain(beam_elements.local_mass(props, theory, lumped=lumped),
                                     sparse)
    for A in (K, M):  # shared by equal links (a Robot's cache): read-only
        values = cast(FloatArray, A.data) if sp.issparse(A) else cast(FloatArray, A)
        values.flags.writeable = False
    return K, M


def element_lengths(b: Beam) -> FloatArray:
    """(m - 1,) a meshed link's element lengths [m], as its local matrices are built.

    Rounded to 1e-12 m: links equal to that share their matrices.

    Raises:
        ModelError: an element of zero length.
    """
    L = np.linalg.norm(np.diff(b.nodes, axis=0), axis=1)
    if np.any(L <= 1e-12):
        raise ModelError(f"link {b.name!r}: zero-length beam element")
    return np.round(L, 12)


def local_link_matrices(b: Beam, cache: MutableMapping[Any, Any] | None = None,
                        key: tuple[Any, ...] | None = None) -> tuple[LinkMatrix, LinkMatrix]:
    """Stiffness and mass of a link in its own axes (:func:`beam_axes`), over its raw DOFs.

    Args:
        b: the link.
        cache: the caller's cache (a Robot's): links with equal element lengths, sections,
            material and theory (the legs of a hexapod) share one pair of read-only
            matrices, keyed by those values.
        key: the link's :func:`link_matrices_key`, if the caller has it.
    """
    if b.local_K is not None and b.local_M is not None:
        return b.local_K, b.local_M
    key = link_matrices_key(b) if key is None else key
    args = (key[1], b.section, b.material, b.theory, b.mass_model == "lumped", b.sections)
    if cache is None:
        return straight_link_matrices(*args)
    hit = cache.get(key)
    if hit is None:
        hit = cache[key] = straight_link_matrices(*args)
    return cast("tuple[LinkMatrix, LinkMatrix]", hit)


def link_matrices_key(b: Beam, lengths: FloatArray | None = None) -> tuple[Any, ...]:
    """What a meshed link's local matrices are made from, as a value key.

    Equal keys, equal matrices (:func:`local_link_matrices`, without matrices of its own):
    the element lengths (its second item, a tuple), the numbers of the sections (not
    where they came from: two links cut from two mesh files of one bar are equal), of the
    material, the theory and the mass model.

    Args:
        b: the meshed link.
        lengths: its :func:`element_lengths`, if the caller has them.
    """
    L = element_lengths(b) if lengths is None else lengths
    secs = None if b.sections is None else tuple(_numbers(s) for s in b.sections)
    m = b.material
    return ("straight link matrices", tuple(L.tolist()), _numbers(b.section),
            (m.E, m.G, m.rho), b.theory, b.mass_model == "lumped", secs)


def _numbers(s: Section) -> tuple[Any, ...]:
    """What of a section the matrices use (its source only names it)."""
    return (s.A, s.Iy, s.Iz, s.J, s.ky, s.kz, s.shape, s.dims)


def beam_axes(b: Beam) -> FloatArray:
    """(3, 3) rows = the axes of the link's local matrices, in world coordinates."""
    if b.axes is not None:
        return b.axes
    return beam_elements.axes_of(b.nodes[0], b.nodes[-1], b.z_ref, b.x_ref)


def rotate_block(A: LinkMatrix, R: FloatArray, n_nodes: int) -> LinkMatrix:
    """``T^T A T`` for ``T`` = blockdiag(R, ..., R (2 per node), I (internal coordinates)).

    Args:
        A: (6 m + e, 6 m + e) matrix in local axes (dense, or scipy.sparse: then the
            product of sparse matrices, CSR).
        R: (3, 3) rows = local axes in world coordinates.
        n_nodes: m.
    """
    k = 2 * n_nodes
    d = 3 * k
    if sp.issparse(A):
        T = sp.kron(sp.identity(k, format="csr"), R, format="csr")
        if A.shape[0] > d:
            T = sp.block_diag([T, sp.identity(A.shape[0] - d)], format="csr")
        return (T.T @ A @ T).tocsr()
    out = np.array(A, dtype=float, copy=True)
    blocks = A[:d, :d].reshape(k, 3, k, 3).transpose(0, 2, 1, 3)  # (k, k, 3, 3)
    out[:d, :d] = (R.T @ blocks @ R).transpose(0, 2, 1, 3).reshape(d, d)
    if A.shape[0] > d:
        out[:d, d:] = (R.T @ A[:d, d:].reshape(k, 3, -1)).reshape(d, -1)
        out[d:, :d] = out[:d, d:].T
    return out


def beam_matrices(b: Beam) -> BeamMatrices:
    """Stiffness and mass of a flexible link in world axes, over its raw coordinates.

    Raises:
        ModelError: zero-length element.
    """
    R = beam_axes(b)
    m = b.nodes.shape[0]
    Kl, Ml = local_link_matrices(b)
    return BeamMatrices(rotate_block(Kl, R, m), rotate_block(Ml, R, m))


def rotate_blocks(A: FloatArray, R: FloatArray, n_nodes: int) -> FloatArray:
    """:func:`rotate_block` of a stack of equal-sized matrices at once (the same numbers).

    Each 3x3 block is rotated as there, ``(R^T A_ij) R``, by a few products of 3-row
    (then 3-column) panels instead of one small product per block.

    Args:
        A: (B, 6 m + e, 6 m + e) matrices in local axes.
        R: (B, 3, 3) rows = local axes of each, in world coordinates.
        n_nodes: m.
    """
    k = 2 * n_nodes
    d = 3 * k
    nb, n = A.shape[0], A.shape[1]
    out = np.array(A, dtype=float, copy=True)
    left = R.transpose(0, 2, 1)[:, None] @ A[:, :d].reshape(nb, k, 3, n)  # R^T A[rows i]
    left = left.reshape(nb, d, n)
    rot = np.ascontiguousarray(left[:, :, :d]).reshape(nb, d * k, 3) @ R  # (.) R per block
    out[:, :d, :d] = rot.reshape(nb, d, d)
    if n > d:
        out[:, :d, d:] = left[:, :, d:]
        out[:, d:, :d] = out[:, :d, d:].transpose(0, 2, 1)
    return out


def grouped_beam_matrices(
    beams: tuple[Beam, ...] | list[Beam], groups: Sequence[tuple[int, ...]]
) -> tuple[dict[str, BeamMatrices], list[FloatArray | None]]:
    """:func:`beam_matrices` of every link, those of a group rotated together.

    Args:
        beams: the links.
        groups: indices of links with equal node counts and matrix sizes; every link in
            one group.

    Returns:
        The matrices of each link (beam order), and per group its (2, B, n, n) stack:
        stiffnesses, then masses (the dict's arrays are views of these); None for a group
        of sparse links (more than :data:`~pinflex.core.storage.DENSE_MAX` DOFs), each
        rotated alone.

    Raises:
        ModelError: zero-length element.
    """
    stacks: list[FloatArray | None] = []
    mats: dict[str, BeamMatrices] = {}
    for idx in groups:
        grp = [beams[i] for i in idx]
        local = [local_link_matrices(b) for b in grp]
        if sp.issparse(local[0][0]):
            for b, (Kl, Ml) in zip(grp, local, strict=True):
                R1, m = beam_axes(b), b.nodes.shape[0]
                mats[b.name] = BeamMatrices(rotate_block(Kl, R1, m), rotate_block(Ml, R1, m))
            stacks.append(None)
            continue
        R = np.stack([beam_axes(b) for b in grp])
        KM = rotate_group(cast("list[tuple[FloatArray, FloatArray]]", local), R,
                          grp[0].nodes.shape[0])
        stacks.append(KM)
        for n, i in enumerate(idx):
            mats[beams[i].name] = BeamMatrices(KM[0, n], KM[1, n])
    return {b.name: mats[b.name] for b in beams}, stacks


def rotate_group(local: Sequence[tuple[FloatArray, FloatArray]], R: FloatArray, n_nodes: int
                 ) -> FloatArray:
    """The world stiffnesses and masses of a rotation group of links at ``P`` poses.

    Args:
        local: each link's dense (K, M) in its local axes (the same at every pose).
        R: (..., B, 3, 3) each link's axes (:func:`beam_axes`), at a pose or at each of
            ``P`` poses.
        n_nodes: the links' node count.

    Returns:
        (..., 2, B, n, n): the stiffnesses then the masses, as :func:`rotate_blocks`
        gives them.
    """
    A = np.stack([L[0] for L in local] + [L[1] for L in local])  # (2 B, n, n)
    lead, B = R.shape[:-3], R.shape[-3]
    n = int(np.prod(lead))
    AA = A if n == 1 else np.concatenate([A] * n)  # pose after pose
    RR = np.concatenate([R, R], axis=-3).reshape(n * 2 * B, 3, 3)
    return rotate_blocks(AA, RR, n_nodes).reshape(*lead, 2, B, *A.shape[1:])
