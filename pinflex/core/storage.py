"""Dense or sparse: the one size threshold of the core.

Matrices of up to :data:`DENSE_MAX` rows are handled dense (LAPACK, block products);
larger ones sparse (COO assembly, sparse LU, ``eigsh`` in shift-invert mode). The same
number decides the assembly's storage, a meshed link's matrices (CSR above it), the modal
solver's method and how a link's fixed-interface modes are computed; it was chosen by
measurement (see ``benchmarks/bench_threshold.py``).
"""

from __future__ import annotations

from typing import cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

DENSE_MAX = 400
"""Largest matrix size (rows) handled dense.

Measured (``benchmarks/bench_threshold.py``, the full-mesh Stewart platform, 10 modes,
one BLAS thread, 2-core machine): dense eigh 10.7 ms vs sparse shift-invert 16.3 ms at
294 DOFs, 65.5 vs 17.6 ms at 582 DOFs: the crossing is near 400.
"""


def dense(A: FloatArray | sp.spmatrix) -> FloatArray:
    """A matrix of an :class:`~pinflex.core.assembly.Assembly` as a dense array."""
    return cast(sp.spmatrix, A).toarray() if sp.issparse(A) else np.asarray(A)
