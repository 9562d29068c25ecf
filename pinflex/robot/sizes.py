"""Size limits checked before anything large is allocated (documented, one-line errors).

* :data:`MAX_LINKS` URDF links: a 500-link chain took 70 s and 8 GB here (2 cores), a
  2000-link one ended in MemoryError inside Pinocchio; 256 links took 3 s and 1.2 GB.
* The memory of an analysis: up to :data:`~pinflex.core.storage.DENSE_MAX` DOFs its
  matrices are dense, about :data:`BYTES_PER_DOF2` bytes per DOF squared (a few MB at
  most); above, they are sparse (a link's too), about :data:`BYTES_PER_DOF` bytes per DOF.
  A model or a link whose estimate exceeds the memory available is refused before it is
  built, with its DOF count and the estimate.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import scipy.sparse

from pinflex.core.storage import DENSE_MAX
from pinflex.core.structure import Structure
from pinflex.errors import AnalysisError, ModelError

#: Largest number of links of a URDF.
MAX_LINKS = 300
#: Estimated peak memory of a dense analysis per DOF squared [bytes] (measured ~24, margin).
BYTES_PER_DOF2 = 32
#: Estimated peak memory of a sparse analysis per DOF [bytes]: measured (2026-12-24, the
#: 2-PRRR, peak RSS above the loaded robot's) 2.4 and 2.1 kB on its full mesh with 1000 and
#: 5000 elements per link (24 and 120 k DOFs), 0.6 kB a mesh DOF with automatic reduction
#: (5000 and 20000 elements per link); margin. With dense link matrices the 1000-element
#: full mesh had peaked at 12.8 GB.
BYTES_PER_DOF = 8192


def analysis_bytes(n_dofs: int) -> int:
    """Estimated peak memory [bytes] of an analysis (or a link) of ``n_dofs`` DOFs."""
    if n_dofs <= DENSE_MAX:
        return BYTES_PER_DOF2 * n_dofs * n_dofs
    return BYTES_PER_DOF * n_dofs


def check_links(n_links: int, source: str) -> None:
    """Refuse a URDF with more than :data:`MAX_LINKS` links (before Pinocchio builds it)."""
    if n_links > MAX_LINKS:
        raise ModelError(f"{source}: {n_links} links; pinflex analyses robots of up to "
                         f"{MAX_LINKS} links")


def available_memory() -> int:
    """Memory available to this process [bytes] (MemAvailable on Linux, else physical)."""
    try:
        fd = os.open("/proc/meminfo", os.O_RDONLY)
        try:
            text = os.read(fd, 1 << 16)
        finally:
            os.close(fd)
        for line in text.splitlines():
            if line.startswith(b"MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 1 << 34


def free_memory() -> int | None:
    """Free physical memory [bytes] (MemFree: one ``sysinfo`` call), None where unknown.

    Less than what :func:`available_memory` reads, but for the kernel's small reserve
    (MemAvailable >= MemFree - reserve): what needs half of it fits without reading
    /proc/meminfo (20 times slower).
    """
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None  # not on this system: available_memory() decides


def estimated_dofs(s: Structure) -> int:
    """DOFs of a structure before assembly (beam nodes, rigid bodies, joint axes)."""
    n = 6 * len(s.rigid)
    for b in s.beams:
        n += 6 * int(b.nodes.shape[0]) + int(b.n_internal)
    for j in s.joints:
        n += int(j.axes.shape[1])
    return n


def check_finite(s: Structure) -> None:
    """Refuse a NaN or inf in a mass, inertia, beam node or joint axis, naming it.

    A backstop: the readers refuse such values first.

    Raises:
        ModelError: naming the URDF link or the joint.
    """
    values = [b.nodes for b in s.beams]
    for j in s.joints:
        values += (j.axes, j.parent.point, j.child.point)
    for r in s.rigid:
        for p in r.parts:
            values += (np.asarray(p.mass, dtype=float), p.com, p.inertia)
    if not values or np.isfinite(np.concatenate(values, axis=None)).all():
        return  # all finite (the common case: one test); else name the first
    for r in s.rigid:
        for p in r.parts:
            if not (np.isfinite(p.mass) and np.all(np.isfinite(p.com))
                    and np.all(np.isfinite(p.inertia))):
                raise ModelError(f"link {p.name!r}: its inertial (mass {p.mass!r} kg, centre of "
                                 f"mass, inertia) has a NaN or infinite value")
    for b in s.beams:
        if not np.all(np.isfinite(b.nodes)):
            raise ModelError(f"link {b.name!r}: its beam ends are not finite (a NaN or inf "
                             f"origin in the URDF?)")
    for j in s.joints:
        if not (np.all(np.isfinite(j.axes)) and np.all(np.isfinite(j.parent.point))
                and np.all(np.isfinite(j.child.point))):
            raise ModelError(f"joint {j.name!r}: its axis or origin is not finite (a NaN or "
                             f"inf in the URDF?)")


def check_assembled(K: Any, M: Any, where: str) -> None:
    """Refuse assembled matrices with a NaN or inf before the eigensolver sees them.

    Values in range one by one can overflow in products (a 1e308 m inertial origin).

    Raises:
        AnalysisError: naming the matrix.
    """
    for A, what in ((K, "stiffness"), (M, "mass")):
        data = A.data if scipy.sparse.issparse(A) else np.asarray(A)
        if not np.all(np.isfinite(data)):
            raise AnalysisError(f"{where}: the assembled {what} matrix has NaN or infinite "
                                f"entries (a value out of range in robot.urdf or flex.toml, "
                                f"e.g. 1e308)")


def check_link_memory(n_dofs: int, where: str) -> None:
    """Refuse one link whose mesh (its matrices, reduced afterwards) would not fit.

    Raises:
        ModelError: naming the link, its DOFs, the estimate and what is available.
    """
    _refuse_above_memory(n_dofs, f"{where}: the link's mesh")


def check_memory(s: Structure, where: str) -> None:
    """Refuse a structure whose analysis would not fit in memory.

    Raises:
        ModelError: naming the DOF count, the estimate and what is available.
    """
    _refuse_above_memory(estimated_dofs(s), f"{where}: the model")


def _refuse_above_memory(n_dofs: int, what: str) -> None:
    """ModelError when ``n_dofs`` DOFs would need more memory than is available."""
    need = analysis_bytes(n_dofs)
    free = free_memory()
    if free is not None and 2 * need <= free:
        return
    avail = available_memory()
    if need > avail:
        raise ModelError(
            f"{what} has {n_dofs} DOFs and would need about {need / 2**30:.3g} GiB of "
            f"memory, {avail / 2**30:.3g} GiB are available: use fewer elements per link"
        )
