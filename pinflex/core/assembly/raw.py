"""Raw assembly: block matrices of links, rigid bodies (eq. 17) and sprung joints.

Either projected block by block onto the generalised coordinates (small models, dense),
or assembled as sparse COO matrices over the raw coordinates (large models).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.assembly.layout import Layout
from pinflex.core.assembly.links import BeamMatrices
from pinflex.core.structure import Structure

FloatArray = NDArray[np.float64]


def project_blocks(
    s: Structure, layout: Layout, mats: dict[str, BeamMatrices], T: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Dense ``T^T K_raw T`` and ``T^T M_raw T`` from the block-diagonal raw matrices.

    A reduced link, a rigid body and a sprung joint move few generalised coordinates:
    each of their blocks is projected on those only (the columns of its rows of ``T``
    that are not zero). A full-mesh link's block is projected as a whole.
    """
    n = T.shape[1]
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    Kf, Mf = K.reshape(-1), M.reshape(-1)  # views: a block added at flat indices
    for b in s.beams:
        o = layout.beam_offset[b.name]
        Tb = T[o : o + b.size]
        if b.n_internal:  # a reduced link moves few coordinates: project only those
            nz, Tn = _moved(Tb)
            flat = _flat(nz, n)
            Kf[flat] += (Tn.T @ mats[b.name].K @ Tn).ravel()
            Mf[flat] += (Tn.T @ mats[b.name].M @ Tn).ravel()
        else:
            K += Tb.T @ mats[b.name].K @ Tb
            M += Tb.T @ mats[b.name].M @ Tb
    for r in s.rigid:
        if r.parts:
            o = layout.rigid_offset[r.name]
            nz, Tn = _moved(T[o : o + 6])
            Mb = r.parts[0].at(r.reference)
            for p in r.parts[1:]:
                Mb = Mb + p.at(r.reference)
            Mf[_flat(nz, n)] += (Tn.T @ Mb @ Tn).ravel()
    for j in s.joints:
        if j.dof and np.any(j.stiffness > 0):
            o = layout.joint_offset[j.name]
            nz, Tn = _moved(T[o : o + j.dof])
            Kf[_flat(nz, n)] += ((Tn.T * j.stiffness) @ Tn).ravel()
    return 0.5 * (K + K.T), 0.5 * (M + M.T)


def _flat(nz: NDArray[np.int64], n: int) -> NDArray[np.int64]:
    """Flat indices of the (nz, nz) block of an (n, n) C-ordered array."""
    return (nz[:, None] * n + nz[None, :]).ravel()


def _moved(Tb: FloatArray) -> tuple[NDArray[np.int64], FloatArray]:
    """The coordinates a block's rows of ``T`` move, and those columns."""
    nz = np.flatnonzero(Tb.any(axis=0))
    return nz, Tb[:, nz]


def raw_matrices(
    s: Structure, layout: Layout, mats: dict[str, BeamMatrices]
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Sparse ``K_raw`` and ``M_raw`` over the raw coordinates (COO assembly)."""
    rk, ck, vk, vm = [], [], [], []
    for b in s.beams:
        bm = mats[b.name]
        idx = layout.beam_offset[b.name] + np.arange(b.size)
        rk.append(np.repeat(idx, b.size))
        ck.append(np.tile(idx, b.size))
        vk.append(bm.K.ravel())
        vm.append(bm.M.ravel())
    rm, cm, vmr = list(rk), list(ck), list(vm)
    for r in s.rigid:
        if not r.parts:
            continue
        Mb = sum(p.at(r.reference) for p in r.parts)
        idx = layout.rigid_offset[r.name] + np.arange(6)
        rm.append(np.repeat(idx, 6))
        cm.append(np.tile(idx, 6))
        vmr.append(np.asarray(Mb).ravel())
    for j in s.joints:
        if j.dof and np.any(j.stiffness > 0):
            idx = layout.joint_offset[j.name] + np.arange(j.dof)
            rk.append(idx)
            ck.append(idx)
            vk.append(j.stiffness.astype(float))
    n = layout.n_raw

    def coo(r: list, c: list, v: list) -> sp.csr_matrix:
        if not r:
            return sp.csr_matrix((n, n))
        return sp.csr_matrix(
            (np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape=(n, n)
        )

    return coo(rk, ck, vk), coo(rm, cm, vmr)
