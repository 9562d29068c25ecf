"""Maps: natural frequencies (and stiffness) at every pose of a grid over the workspace.

``pinflex.map(robot, grid={"mot1": values, "mot2": values}, n=6)`` analyses the Cartesian
product of the axis values (C order: the last axis varies fastest) and returns a
:class:`MapResult` of arrays shaped like the grid. A grid is either over actuated joints
(``grid=``) or over the world placement of a frame (``platform=`` with ``frame=``, poses as
:class:`pinflex.Target`).

- Modes are followed from pose to pose by their shape (:mod:`pinflex.maps.tracking`): both the
  sorted (``frequencies_hz``) and the followed (``tracked_hz``) frequencies are kept.
- Poses that fail (a loop that does not close, a singular model) are recorded with the
  reason; the others are still analysed.
- Poses are analysed in chunks (:meth:`pinflex.Analyzer.modes_many`: their assemblies made
  together, each pose's answer what :func:`pinflex.modes` gives it).
- With ``out=FILE.csv`` (or ``.npz``) results are written as they are computed, chunk by
  chunk (an interruption loses at most the chunk being analysed); a rerun with the same
  arguments skips the poses already in the file (the file's header carries a hash of the
  arguments; a file written with other arguments is refused).
- ``processes > 1`` runs chunks of poses in worker processes (forked on Linux);
  ``scheduler="local"`` or ``"tcp://host:8786"`` on Dask (``pip install "dask[distributed]"``).

The result type is :mod:`pinflex.maps.result`, the files :mod:`pinflex.maps.store` (read back
by :func:`pinflex.read_map`), the executors :mod:`pinflex.maps.run`; this module is the
:func:`map` function that ties them together.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import time
from collections.abc import Iterator, Mapping
from itertools import chain
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from pinflex.core.autoreduce import TOLERANCE
from pinflex.errors import ConfigError, PinflexError
from pinflex.maps.files import FORMAT, MapArrays
from pinflex.maps.grid import MAX_POSES, PLATFORM_AXES, check_axes
from pinflex.maps.job import STIFFNESS_ENTRIES, Evaluator, Job, Outcome, stiffness_value
from pinflex.maps.plot import plot_map
from pinflex.maps.result import MapResult, options_record
from pinflex.maps.run import _close_client, _run_dask, _run_inprocess, _run_pool, dask_client
from pinflex.maps.store import _Store, open_store
from pinflex.maps.tracking import ModeTracker
from pinflex.options import JointStiffness, Options, make_options
from pinflex.robot.pose import pose_values
from pinflex.robot.robot import Robot, load

__all__ = [
    "FORMAT", "STIFFNESS_ENTRIES", "Evaluator", "Job", "MapResult", "Outcome",
    "dask_client", "map", "plot_map", "stiffness_value",
]

log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------- map


def _robot_fingerprint(robot: Robot) -> str:
    h = hashlib.sha256()
    try:
        h.update(Path(robot.urdf.path).read_bytes())
    except OSError:
        h.update(str(robot.urdf.path).encode())
    h.update(repr(robot.closures).encode())
    h.update(repr(robot.flex).encode())
    return h.hexdigest()


def _unit(robot: Robot, joint: str) -> str:
    short = robot.model.joints[robot.joint_id(joint)].shortname()
    return "m" if short.removeprefix("JointModel").startswith("P") else "rad"


def map(  # noqa: A001 - pinflex.map, as in the issue
    robot: Robot | str | Path,
    grid: Mapping[str, ArrayLike] | None = None,
    platform: Mapping[str, ArrayLike] | None = None,
    frame: str | None = None,
    n: int = 6,
    pose: str | Mapping[str, float] | None = None,
    formulation: str | None = None,
    options: Options | Mapping[str, Any] | None = None,
    stiffness_frame: str | None = None,
    stiffness_entry: str = "min",
    track: bool = True,
    out: str | Path | None = None,
    processes: int = 1,
    scheduler: str | Any | None = None,
    progress: bool = False,
    chunk_size: int | None = None,
    *,
    beam: str | None = None,
    elements: int | None = None,
    lumped: bool | None = None,
    stiffness: Mapping[str, JointStiffness] | None = None,
    reduce: int | bool | str | None = None,
    tolerance: float | None = None,
) -> MapResult:
    """Natural frequencies (and a stiffness entry) at every pose of a grid.

    Args:
        robot: from :func:`pinflex.load`, or what to load (a directory or bundled name).
        grid: {actuated joint: (count,) values [m or rad]}; the poses are the Cartesian
            product (last axis fastest).
        platform: instead of ``grid``: {axis: values} with axes among x, y, z [m], roll,
            pitch, yaw [rad]: the world placement of ``frame`` (poses as
            :class:`pinflex.Target`).
        frame: the frame of a ``platform`` grid.
        n: modes per pose.
        pose: for an actuator grid, the values of the actuated joints not on the grid: a
            pose name from flex.toml or {joint: value}; None: flex.toml's default pose.
        formulation: "exact" or "condensed" (a shortcut for ``options.formulation``).
        options: a :class:`pinflex.Options`, or a mapping of its fields (formulation,
            beam, elements, lumped, stiffness, reduce, tolerance).
        stiffness_frame: also compute the Cartesian stiffness at this frame.
        stiffness_entry: which number of it to keep, see :data:`STIFFNESS_ENTRIES`.
        track: follow modes by shape (MAC) into ``tracked_hz``.
        out: write the map to this .csv or .npz as it is computed; a rerun with the same
            arguments continues where it stopped.
        processes: worker processes (forked on Linux, spawned elsewhere); 1: in this
            process.
        scheduler: Dask: "local" (a LocalCluster with ``processes`` workers, or one per
            core), an address "tcp://host:8786", or a ``dask.distributed.Client``.
        progress: draw a progress bar (poses done, poses/s, time left) on stderr, or
            tqdm's widget in a notebook; in a log, a line every 10 s (see
            :mod:`pinflex.maps.progress`).
        chunk_size: poses per task for processes or Dask (default: automatic).
        beam: element kind for every flexible link (a shortcut for ``options.beam``,
            applied on top of it, as the shortcuts below, as in :func:`pinflex.modes`).
        elements: elements per flexible link.
        lumped: lumped beam mass instead of consistent.
        stiffness: extra joint stiffness {joint: [N/m or N m/rad] or "locked"}.
        reduce: ``"auto"``, ``False`` (the full mesh as given at every pose) or K.
        tolerance: with ``reduce="auto"``, the bound on each mode's relative frequency
            error against the full mesh.

    Returns:
        The :class:`MapResult`.

    Raises:
        PinflexError: bad input (empty or reversed grid, more than :data:`MAX_POSES`
            poses, unknown joint, axis or frame, an output file that is a directory, not a
            map, written with other arguments or not writable), a scheduler that does not
            answer, or no pose of the grid could be analysed (a frame target unreachable
            everywhere).

    Other exceptions than :data:`pinflex.maps.job.POSE_FAILURES` raised while analysing a
    pose are bugs: they stop the map (what was computed stays in ``out``).

    """
    t0 = time.monotonic()
    if not isinstance(robot, Robot):
        robot = load(robot)
    n = int(n)
    if n < 1:
        raise ConfigError(f"number of modes n = {n} must be >= 1")
    if processes < 1:
        raise ConfigError(f"processes = {processes} must be >= 1")
    if stiffness_entry not in STIFFNESS_ENTRIES:
        raise ConfigError(f"stiffness entry {stiffness_entry!r} is unknown; valid: "
                          f"{', '.join(STIFFNESS_ENTRIES)}")
    if (grid is None) == (platform is None):
        raise ConfigError("give either grid= (actuated joints) or platform= (a frame's "
                          "placement), not both or neither")
    base: dict[str, float] = {}
    if grid is not None:
        kind = "actuators"
        axes = check_axes(grid, robot.actuated, "grid", "actuated joint")
        units = tuple(_unit(robot, a) for a in axes)
        if frame is not None:
            robot.frame_id(frame, "map")
        base = {k: v for k, v in pose_values(robot, pose)[1].items() if k not in axes}
    else:
        platform = cast("Mapping[str, ArrayLike]", platform)  # checked above: one of the two
        kind = "platform"
        if frame is None:
            raise ConfigError("a platform grid needs frame= (the frame whose placement is "
                              "given)")
        robot.frame_id(frame, "map")
        if pose is not None:
            raise ConfigError("pose= sets actuated joints off an actuator grid: it does not "
                              "apply to a platform grid")
        axes = check_axes(platform, PLATFORM_AXES, "platform", "platform axis")
        units = tuple("m" if a in ("x", "y", "z") else "rad" for a in axes)
    if stiffness_frame is not None:
        robot.frame_id(stiffness_frame, "map stiffness")
    names = tuple(axes)
    values = tuple(axes[a] for a in names)
    shape = tuple(v.size for v in values)
    total = math.prod(shape)
    if total > MAX_POSES:
        raise ConfigError(f"the grid has {total:.3g} poses ({' x '.join(str(c) for c in shape)}): "
                          f"more than {MAX_POSES:.0e}; map it in parts")
    # the mapping's fields, then the shortcuts given (a None shortcut is "not given": it
    # does not undo the mapping's value)
    opts = make_options(options, formulation=formulation, beam=beam, elements=elements,
                        lumped=lumped, stiffness=stiffness, reduce=reduce,
                        tolerance=tolerance)

    header: dict[str, Any] = {
        "robot": robot.name, "kind": kind, "frame": frame, "n": n,
        "axes": {a: [float(v[0]), float(v[-1]), int(v.size)]
                 for a, v in zip(names, values, strict=True)},
        "formulation": opts.formulation, "stiffness_frame": stiffness_frame,
        "stiffness_entry": stiffness_entry if stiffness_frame else None, "track": track,
    }
    key_src = {**header, "values": [v.tolist() for v in values], "base": sorted(base.items()),
               "options": _options_key(opts),
               "robot_hash": _robot_fingerprint(robot)}
    header["hash"] = hashlib.sha256(json.dumps(key_src, sort_keys=True, default=str)
                                    .encode()).hexdigest()
    # what read_map needs to rebuild the result; not in the hash, so files of 0.1.0 resume
    header.update(values={a: v.tolist() for a, v in zip(names, values, strict=True)},
                  units=list(units), pose=base, options=options_record(opts))

    arrays = MapArrays.empty(shape, n, stiffness_frame is not None)
    tracker = ModeTracker(shape, n) if track else None
    store: _Store | None = None
    if out is not None:
        store = open_store(Path(out), header, arrays)
        rows, state = store.load()
        arrays.put_rows(store.path, rows)
        if rows:
            log.info("%s: %d of %d poses already there, continuing", out, len(rows), total)
            if tracker is not None:
                if state is not None:
                    tracker.restore(state)
                elif len(rows) < total:
                    log.warning("%s: no mode-tracking memory next to it: modes computed now "
                                "are followed from their own neighbours only", out)
        store.open()

    todo = [int(i) for i in np.flatnonzero(~arrays.done.ravel())]
    job = Job(
        key=str(header["hash"]), robot=robot, kind=kind,
        axes=names, values=tuple(tuple(float(x) for x in v) for v in values), frame=frame,
        base=tuple(sorted(base.items())), n=n, formulation=opts.formulation,
        options=opts, stiffness_frame=stiffness_frame,
        stiffness_entry=stiffness_entry, track=track,
    )
    chunk = chunk_size or max(1, min(64, math.ceil(len(todo) / (8 * max(processes, 2)))))
    client = None
    own_client = False
    computed = 0
    from pinflex.maps.progress import Progress  # tqdm is imported when a map runs

    try:
        with Progress(len(todo), progress) as bar:
            outcomes: Iterator[Outcome]
            if not todo:
                outcomes = iter(())
            elif scheduler is not None:
                if isinstance(scheduler, str):
                    client = dask_client(scheduler, processes)
                    own_client = True
                else:
                    client = scheduler
                primed, rest = _primed(job, todo), todo[1:]
                outcomes = chain(primed, _run_dask(job, rest, client, chunk) if rest else ())
            elif processes > 1:
                primed, rest = _primed(job, todo), todo[1:]  # before the workers are forked
                outcomes = chain(primed, _run_pool(job, rest, processes, chunk) if rest else ())
            else:
                outcomes = _run_inprocess(job, todo, Evaluator(job))
            for o in outcomes:
                _put(arrays, tracker, o)
                computed += 1
                if store is not None:
                    store.append(o.flat, arrays.record(o.flat, names, values))
                    store.flush(tracker)
                bar.update()
    finally:
        if store is not None:
            store.flush(tracker, final=True)
            store.close()
        if own_client and client is not None:
            _close_client(client)

    seconds = time.monotonic() - t0
    res = MapResult(
        robot=robot.name, kind=kind, frame=frame, axes=names, values=values, units=units, n=n,
        frequencies_hz=arrays.freq, tracked_hz=arrays.tracked, mac_min=arrays.mac,
        mechanisms=arrays.mech, stiffness=arrays.stiff,
        # as read_map gives it back: None from a file written without the estimates
        error_estimate=arrays.bound if store is None or store.estimates else None,
        stiffness_entry=stiffness_entry if stiffness_frame else None, ok=arrays.ok,
        errors={tuple(int(i) for i in np.unravel_index(k, shape)): v
                for k, v in sorted(arrays.errors.items())},
        computed=computed, seconds=seconds, out=str(out) if out is not None else None,
        pose=base, options=opts, stiffness_frame=stiffness_frame,
    )
    ok = arrays.ok
    log.info("map of %s: %d poses (%d computed, %d failed) in %.2f s", robot.name, total,
             computed, int(total - ok.sum()), seconds)
    if not ok.any():
        first = next(iter(res.errors.items()))
        where = ", ".join(f"{a}={v:g}" for a, v in res.pose_at(first[0]).items())
        if kind == "platform":
            raise PinflexError(f"frame {frame!r}: the robot reaches no pose of the platform "
                               f"grid (at {where}: {first[1]})")
        raise PinflexError(f"no pose of the grid could be analysed (at {where}: {first[1]})")
    return res


def _primed(job: Job, todo: list[int]) -> list[Outcome]:
    """The first pose of ``todo`` analysed in this process, before the workers start.

    What the robot builds once and keeps in its cache (the sections cut from its meshes,
    the reduction's sizing, the assembly plans) is then built here, its warnings said once,
    and the workers get it with the robot (inherited when forked, pickled when spawned or
    sent to Dask) instead of each building it again and repeating the warnings. The cache
    is keyed by value: a worker's answers are the same either way (tests/test_maps.py).
    """
    return list(_run_inprocess(job, todo[:1], Evaluator(job)))


def _put(arrays: MapArrays, tracker: ModeTracker | None, o: Outcome) -> None:
    """Store the outcome of one pose (following its modes when tracking)."""
    idx = np.unravel_index(o.flat, arrays.shape)
    arrays.done[idx] = True
    if o.frequencies is not None:
        arrays.ok[idx] = True
        arrays.freq[idx] = o.frequencies
        if o.error_estimate is not None:
            arrays.bound[idx] = o.error_estimate
        arrays.mech[idx] = o.mechanisms
        if arrays.stiff is not None:
            arrays.stiff[idx] = o.stiffness
        if tracker is not None and o.shapes is not None:
            m = tracker.update(o.flat, o.shapes)
            arrays.tracked[idx] = o.frequencies[m.order]
            arrays.mac[idx] = m.mac_min
        else:
            arrays.tracked[idx] = o.frequencies
    if o.reason:
        arrays.errors[o.flat] = o.reason


def _options_key(opts: Options) -> str:
    """The options' part of a map's hash.

    Their repr, without the fields added since 0.1.0 while those have their default value
    (so that maps written by 0.1.0 still resume).
    """
    added = {"tolerance": TOLERANCE}
    return "Options(" + ", ".join(
        f"{f.name}={getattr(opts, f.name)!r}" for f in dataclasses.fields(opts)
        if f.name not in added or getattr(opts, f.name) != added[f.name]) + ")"
