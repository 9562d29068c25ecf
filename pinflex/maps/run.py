"""Map executors: the poses of a job in this process, in worker processes, or on Dask.

Each executor yields one :class:`~pinflex.maps.job.Outcome` per pose, in the order of the
poses given. The worker entry functions (:func:`_worker_init`, :func:`_worker_init_file`,
:func:`_pool_chunk`, :func:`_dask_chunk`) stay at module level here because worker
processes and Dask workers find them by module path; each worker keeps one
:class:`~pinflex.maps.job.Evaluator` per job.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import pickle
import sys
import tempfile
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from pinflex._blas import one_blas_thread
from pinflex.errors import ConfigError, MissingExtraError, PinflexError
from pinflex.maps.job import Evaluator, Job, Outcome

log = logging.getLogger(__name__)

SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
"""Protocols of a Dask scheduler address (``tcp://host:8786``)."""

INPROCESS_CHUNK = 32
"""Poses of an in-process map analysed together (:meth:`Evaluator.chunk`)."""

# worker side: one Evaluator per process and job
_WORKERS: dict[str, Evaluator] = {}


def _worker_init(job: Job) -> None:
    _WORKERS.clear()
    _WORKERS[job.key] = Evaluator(job)


def _worker_init_file(path: str) -> None:
    """:func:`_worker_init` of the job pickled in ``path`` (see :func:`_job_file`)."""
    _worker_init(pickle.loads(Path(path).read_bytes()))  # noqa: S301 - this map's own file


def _evaluate(ev: Evaluator, chunk: Sequence[int]) -> list[Outcome]:
    with one_blas_thread():  # once a chunk (each pose's analysis then finds it set)
        return ev.chunk(chunk)


def _pool_chunk(chunk: Sequence[int]) -> list[Outcome]:
    return _evaluate(next(iter(_WORKERS.values())), chunk)


def _dask_chunk(job: Job, chunk: Sequence[int]) -> list[Outcome]:
    ev = _WORKERS.get(job.key)
    if ev is None:
        ev = _WORKERS[job.key] = Evaluator(job)
    return _evaluate(ev, chunk)


# ----------------------------------------------------------------------------- executors


def _chunks(todo: Sequence[int], size: int) -> list[list[int]]:
    return [list(todo[i : i + size]) for i in range(0, len(todo), size)]


def _run_inprocess(job: Job, todo: Sequence[int], ev: Evaluator | None) -> Iterator[Outcome]:
    ev = ev or Evaluator(job)
    # BLAS held to one thread for the whole map, not set and reset at each pose (8 us);
    # poses analysed INPROCESS_CHUNK at a time (assembled together)
    with one_blas_thread():
        for chunk in _chunks(todo, INPROCESS_CHUNK):
            yield from ev.chunk(chunk)


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Spawned workers inherit the environment: one BLAS thread each."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    old = {k: os.environ.get(k) for k in names}
    for k in names:
        os.environ[k] = "1"
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _run_pool(job: Job, todo: Sequence[int], processes: int, chunk: int) -> Iterator[Outcome]:
    # Linux: fork (the workers start with pinflex and the robot already loaded, in
    # milliseconds instead of ~0.7 s, and scripts need no __main__ guard); elsewhere spawn.
    # PINFLEX_MP_START=spawn|fork|forkserver overrides.
    default = "fork" if sys.platform.startswith("linux") else "spawn"
    ctx = multiprocessing.get_context(os.environ.get("PINFLEX_MP_START", default))
    with contextlib.ExitStack() as stack:
        if ctx.get_start_method() == "fork":  # the job is inherited, not pickled
            init: Any = _worker_init
            args: tuple[Any, ...] = (job,)
        else:
            init, args = _worker_init_file, (stack.enter_context(_job_file(job)),)
        with _one_blas_thread():
            pool = ProcessPoolExecutor(processes, mp_context=ctx, initializer=init,
                                       initargs=args)
        try:
            for outs in pool.map(_pool_chunk, _chunks(todo, chunk)):
                yield from outs
        except BrokenProcessPool as exc:
            raise PinflexError(f"a map worker process died ({exc}); with spawned processes "
                               f"(not Linux), put the map under `if __name__ == "
                               f"\"__main__\":`") from None
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _job_file(job: Job) -> Iterator[str]:
    """The job pickled in a temporary file (its path), removed afterwards.

    A spawned worker reads what it is started with only once it has imported the main
    module (``python -m pinflex``: pinflex, 0.4 s), and the parent's write of more than a
    pipe's buffer (64 KiB) waits for that read: the workers then start one after another.
    A robot with its cache is larger (the Gepetto Delta's 364 KB, the 6-UPS's 475 KB, the
    five-bar with 200 elements per link 3 MB). With the Delta's in the initializer's
    arguments and a main module importing pinflex, two spawned workers' 36 poses took
    1.4-2.1 s, against 1.1-1.3 s through this file (three rounds in turn, 2026-12-25).
    """
    fd, path = tempfile.mkstemp(prefix="pinflex-map-", suffix=".pickle")
    try:
        with os.fdopen(fd, "wb") as f:
            pickle.dump(job, f, protocol=pickle.HIGHEST_PROTOCOL)
        yield path
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)


def dask_client(scheduler: str, processes: int = 1, timeout: float = 5.0) -> Any:
    """Connect to Dask: a new LocalCluster for "local", else the scheduler at an address.

    Raises:
        MissingExtraError: dask.distributed is not installed.
        ConfigError: neither "local" nor an address with a known protocol (:data:`SCHEMES`).
        PinflexError: no scheduler answers at the address within ``timeout`` [s].

    """
    scheme, sep, _ = scheduler.partition("://")
    if scheduler != "local" and (not sep or scheme not in SCHEMES):
        raise ConfigError(f"--scheduler {scheduler!r}: give 'local' or an address such as "
                          f"tcp://host:8786 (protocols: {', '.join(SCHEMES)})")
    try:  # optional (pinflex[map]): imported when asked for
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise MissingExtraError(
            f"--scheduler {scheduler}: Dask is not installed: pip install \"dask[distributed]\""
        ) from None
    if scheduler == "local":
        with _one_blas_thread():
            cluster = LocalCluster(n_workers=processes if processes > 1 else None,
                                   threads_per_worker=1, processes=True,
                                   dashboard_address=None)
        return Client(cluster)
    try:
        return Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError) as exc:  # no answer, a malformed address
        msg = " ".join(str(exc).split())[:200]
        raise PinflexError(f"--scheduler {scheduler}: no Dask scheduler answers at this "
                           f"address within {timeout:g} s ({type(exc).__name__}: {msg})") from None


def _run_dask(job: Job, todo: Sequence[int], client: Any, chunk: int) -> Iterator[Outcome]:
    from dask.distributed import as_completed  # optional; installed: a client exists

    job_f = client.scatter(job, broadcast=True)
    chunks = _chunks(todo, chunk)
    futs = [client.submit(_dask_chunk, job_f, c, pure=False) for c in chunks]
    pos = {f.key: i for i, f in enumerate(futs)}
    ready: dict[int, list[Outcome]] = {}
    nxt = 0
    try:
        for fut in as_completed(futs):
            ready[pos[fut.key]] = fut.result()
            while nxt in ready:
                yield from ready.pop(nxt)
                nxt += 1
    finally:
        client.cancel([f for f in futs if not f.done()])


def _close_client(client: Any) -> None:
    """Close a client (and the LocalCluster it started); a failure to close is logged."""
    import asyncio  # here, not at import: only Dask maps need it

    failures = (OSError, RuntimeError, TimeoutError, asyncio.TimeoutError)
    cluster = getattr(client, "cluster", None)
    for what in (client, cluster):
        if what is None:
            continue
        try:
            what.close()
        except failures as exc:  # the map is done: do not lose it to a shutdown
            log.warning("closing the Dask %s failed: %s: %s", type(what).__name__,
                        type(exc).__name__, exc)
