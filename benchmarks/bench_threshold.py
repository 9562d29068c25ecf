"""Where sparse beats dense: the one dense/sparse threshold of pinflex.core.storage.

Full-mesh Stewart platform (reduce=False) with 2..40 elements per link, first 10 modes:
time of the dense solve (scipy.linalg.eigh, subset) and of the sparse one (eigsh
shift-invert) on the same assembled K, M (best of 3, one BLAS thread, as pinflex runs).
Run: ``PYTHONPATH=$PWD python benchmarks/bench_threshold.py``.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

import pinflex
from pinflex._blas import one_blas_thread
from pinflex.core.solvers.modal import solve


def best(f, k: int = 3) -> float:
    ts = []
    for _ in range(k):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts)


def main() -> None:
    robot = pinflex.load("stewart")
    q = pinflex.solve_pose(robot, None).q
    print(f"{'elements':>8} {'DOFs':>6} {'dense [ms]':>11} {'sparse [ms]':>12} {'ratio':>6}")
    with one_blas_thread():
        for el in (2, 4, 8, 12, 16, 24, 32, 40):
            a = pinflex.assemble_at(robot, q, elements=el, reduce=False)
            K, M = sp.csr_matrix(a.K), sp.csr_matrix(a.M)
            td = best(lambda K=K, M=M, a=a: solve(K, M, 10, a.mechanisms, dense_max=10**9))
            ts = best(lambda K=K, M=M, a=a: solve(K, M, 10, a.mechanisms, dense_max=0))
            fd = solve(K, M, 10, a.mechanisms, dense_max=10**9).omega2
            fs = solve(K, M, 10, a.mechanisms, dense_max=0).omega2
            assert np.allclose(fd, fs, rtol=1e-8)
            print(f"{el:>8} {a.n:>6} {td * 1e3:>11.2f} {ts * 1e3:>12.2f} {td / ts:>6.2f}")


if __name__ == "__main__":
    main()
