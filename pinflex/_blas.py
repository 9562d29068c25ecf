"""BLAS threads: small dense LAPACK calls run faster on one thread.

On a 2-core machine the multi-threaded OpenBLAS spends more time waking its threads than
computing for the matrices of a robot model (tens to hundreds of rows): measured here,
``eigh`` of a 96x96 pencil took 7.1 ms on 2 threads and 2.3 ms on one. Per-pose work is
therefore run with BLAS held to one thread; large sparse solves keep the default.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from typing import Any

try:
    from threadpoolctl import ThreadpoolController
except ImportError:  # pragma: no cover - threadpoolctl is a dependency
    ThreadpoolController = None

_libs: list[Any] | None = None
"""threadpoolctl's controllers of the BLAS libraries loaded when first asked (what
``ThreadpoolController().select(user_api="blas")`` finds; it looks once, and so does this)."""


@contextmanager
def one_blas_thread(enabled: bool = True) -> Iterator[None]:
    """Context in which BLAS uses one thread (no-op when ``enabled`` is False)."""
    global _libs
    if not enabled or ThreadpoolController is None:
        with nullcontext():
            yield
        return
    if _libs is None:
        _libs = list(ThreadpoolController().select(user_api="blas").lib_controllers)
    # threadpoolctl's own ``limit`` re-reads every library's state: 24 us a call against
    # 10 us for asking and setting the BLAS libraries directly (measured on 2 OpenBLAS),
    # of which selecting them again was 7 us
    libs = [(c, c.get_num_threads()) for c in _libs]
    for c, threads in libs:
        if threads != 1:
            c.set_num_threads(1)
    try:
        yield
    finally:
        for c, threads in libs:
            if threads != 1:
                c.set_num_threads(threads)
