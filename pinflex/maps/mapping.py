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
- With ``out=FILE.csv`` (or ``.npz``) results are written as they are computed; a rerun with
  the same arguments skips the poses already in the file (the file's header carries a hash
  of the arguments; a file written with other arguments is refused).
- ``processes > 1`` runs chunks of poses in worker processes (forked on Linux);
  ``scheduler="local"`` or ``"tcp://host:8786"`` on Dask (``pip install "dask[distributed]"``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pinflex.errors import ConfigError, PinflexError
from pinflex.maps.grid import PLATFORM_AXES, check_axes
from pinflex.maps.job import STIFFNESS_ENTRIES, Evaluator, Job, Outcome, stiffness_value
from pinflex.maps.plot import plot_map
from pinflex.maps.run import _close_client, _run_dask, _run_inprocess, _run_pool, dask_client
from pinflex.maps.store import FORMAT, Progress, _CsvStore, _float, _NpzStore, _Store
from pinflex.maps.tracking import ModeTracker
from pinflex.options import Options, make_options
from pinflex.robot.robot import Robot

__all__ = [
    "FORMAT", "STIFFNESS_ENTRIES", "Evaluator", "Job", "MapResult", "Outcome", "Progress",
    "dask_client", "map", "plot_map", "stiffness_value",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------- result


@dataclass(frozen=True)
class MapResult:
    """Frequencies over a grid of poses.

    Arrays are shaped like the grid, ``shape = tuple(len(v) for v in values)``, index order
    as ``axes``; entries of failed poses are NaN (``mechanisms``: -1).

    Attributes:
        robot: robot name.
        kind: "actuators" (grid over actuated joints) or "platform" (over a frame's placement).
        frame: the frame of a platform grid, else None.
        axes: axis names (actuated joints, or of x, y, z, roll, pitch, yaw).
        values: per axis, the (count,) values [m or rad].
        units: per axis, "m" or "rad".
        n: modes per pose.
        frequencies_hz: shape + (n,) natural frequencies [Hz], ascending at each pose.
        tracked_hz: shape + (n,) the same frequencies followed by mode shape (MAC): column k
            is one mode across the grid, also where it crosses another.
        mac_min: shape, the smallest MAC of the matching at each pose (NaN where nothing to
            compare to, or not tracked).
        mechanisms: shape, number of zero-stiffness motions (-1 where failed).
        stiffness: shape, the chosen stiffness entry [N/m or N m/rad], or None.
        stiffness_entry: which entry (see :data:`STIFFNESS_ENTRIES`), or None.
        ok: shape, True where the pose was analysed.
        errors: grid index -> reason, for every failed pose.
        computed: poses analysed in this call (the others were read back from ``out``).
        seconds: wall time of this call [s].
        out: the output file, or None.

    """

    robot: str
    kind: str
    frame: str | None
    axes: tuple[str, ...]
    values: tuple[FloatArray, ...]
    units: tuple[str, ...]
    n: int
    frequencies_hz: FloatArray
    tracked_hz: FloatArray
    mac_min: FloatArray
    mechanisms: IntArray
    stiffness: FloatArray | None
    stiffness_entry: str | None
    ok: BoolArray
    errors: dict[tuple[int, ...], str] = field(repr=False)
    computed: int = 0
    seconds: float = 0.0
    out: str | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid shape."""
        return tuple(v.size for v in self.values)

    def pose_at(self, index: Sequence[int]) -> dict[str, float]:
        """{axis: value} of the pose at a grid index."""
        return {a: float(v[i]) for a, v, i in zip(self.axes, self.values, index, strict=True)}

    def best(self, mode: int = 1) -> tuple[tuple[int, ...], dict[str, float], float]:
        """Find the pose of highest frequency of a mode (1-based, sorted order).

        Returns:
            (grid index, {axis: value}, frequency [Hz]).

        Raises:
            PinflexError: no pose was analysed.

        """
        return self._extreme(mode, np.nanargmax)

    def worst(self, mode: int = 1) -> tuple[tuple[int, ...], dict[str, float], float]:
        """Find the pose of lowest frequency of a mode (1-based); as :meth:`best`."""
        return self._extreme(mode, np.nanargmin)

    def _extreme(self, mode: int, fn: Callable[[FloatArray], Any]
                 ) -> tuple[tuple[int, ...], dict[str, float], float]:
        if not 1 <= mode <= self.n:
            raise ConfigError(f"mode {mode} does not exist: this map has modes 1 to {self.n}")
        f = self.frequencies_hz[..., mode - 1]
        if not np.any(np.isfinite(f)):
            raise PinflexError("no pose of the map was analysed")
        idx = tuple(int(i) for i in np.unravel_index(int(fn(f)), self.shape))
        return idx, self.pose_at(idx), float(f[idx])

    def to_dict(self) -> dict[str, Any]:
        """Summarise the map for JSON (no per-pose arrays)."""
        n_ok = int(self.ok.sum())
        d: dict[str, Any] = {
            "robot": self.robot,
            "kind": self.kind,
            "frame": self.frame,
            "axes": [
                {"name": a, "unit": u, "start": float(v[0]), "stop": float(v[-1]),
                 "count": int(v.size)}
                for a, v, u in zip(self.axes, self.values, self.units, strict=True)
            ],
            "modes": self.n,
            "poses": int(self.ok.size),
            "ok": n_ok,
            "failed": int(self.ok.size - n_ok),
            "computed": self.computed,
            "seconds": round(self.seconds, 3),
            "poses_per_s": round(self.computed / self.seconds, 2) if self.seconds > 0 else None,
            "out": self.out,
        }
        if n_ok:
            f1 = self.frequencies_hz[..., 0]
            bi, bp, bf = self.best()
            wi, wp, wf = self.worst()
            d["f1_hz"] = {"min": wf, "max": bf, "mean": float(np.nanmean(f1))}
            d["best"] = {"index": list(bi), "pose": bp, "f1_hz": bf}
            d["worst"] = {"index": list(wi), "pose": wp, "f1_hz": wf}
            mech = self.mechanisms[self.ok]
            d["mechanism_modes"] = {"min": int(mech.min()), "max": int(mech.max())}
            if self.stiffness is not None and np.any(np.isfinite(self.stiffness)):
                d["stiffness"] = {"entry": self.stiffness_entry,
                                  "min": float(np.nanmin(self.stiffness)),
                                  "max": float(np.nanmax(self.stiffness))}
        d["errors"] = [{"index": list(k), "pose": self.pose_at(k), "reason": v}
                       for k, v in list(self.errors.items())[:20]]
        return d

    def plot(self, path: str | Path, mode: int = 1, tracked: bool = False,
             title: str | None = None) -> Path:
        """Draw the map of one frequency to an image file; see :func:`plot_map`."""
        return plot_map(self, path, mode=mode, tracked=tracked, title=title)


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
) -> MapResult:
    """Natural frequencies (and a stiffness entry) at every pose of a grid.

    Args:
        robot: from :func:`pinflex.load`, or what to load (a directory or bundled name;
            then worker processes load it themselves).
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
        options: a :class:`pinflex.Options`, or a mapping of its fields (beam, elements,
            lumped, stiffness, reduce).
        stiffness_frame: also compute the Cartesian stiffness at this frame.
        stiffness_entry: which number of it to keep, see :data:`STIFFNESS_ENTRIES`.
        track: follow modes by shape (MAC) into ``tracked_hz``.
        out: write the map to this .csv or .npz as it is computed; a rerun with the same
            arguments continues where it stopped.
        processes: worker processes (forked on Linux, spawned elsewhere); 1: in this
            process.
        scheduler: Dask: "local" (a LocalCluster with ``processes`` workers, or one per
            core), an address "tcp://host:8786", or a ``dask.distributed.Client``.
        progress: draw a progress bar with the time left on stderr.
        chunk_size: poses per task for processes or Dask (default: automatic).

    Returns:
        The :class:`MapResult`.

    Raises:
        PinflexError: bad input (empty or reversed grid, unknown joint, axis or frame, an
            output file written with other arguments), a scheduler that does not answer, or
            no pose of the grid could be analysed (a frame target unreachable everywhere).

    """
    import pinflex

    t0 = time.monotonic()
    load_args: tuple[str, str | None, str | None] | None = None
    if not isinstance(robot, Robot):
        load_args = (str(robot), None, None)
        robot = pinflex.load(robot)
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
        from pinflex.robot.pose import pose_values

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
    total = int(np.prod(shape))
    if isinstance(options, Options) or options is None:
        opts = make_options(options, formulation=formulation)
    else:
        opts = make_options(None, **{**dict(options), "formulation": formulation})

    header = {
        "robot": robot.name, "kind": kind, "frame": frame, "n": n,
        "axes": {a: [float(v[0]), float(v[-1]), int(v.size)]
                 for a, v in zip(names, values, strict=True)},
        "formulation": opts.formulation, "stiffness_frame": stiffness_frame,
        "stiffness_entry": stiffness_entry if stiffness_frame else None, "track": track,
    }
    key_src = {**header, "values": [v.tolist() for v in values], "base": sorted(base.items()),
               "options": repr(opts),
               "robot_hash": _robot_fingerprint(robot)}
    header["hash"] = hashlib.sha256(json.dumps(key_src, sort_keys=True, default=str)
                                    .encode()).hexdigest()

    freq = np.full(shape + (n,), np.nan)
    tracked = np.full(shape + (n,), np.nan)
    mac = np.full(shape, np.nan)
    mech = np.full(shape, -1, dtype=np.int64)
    stiff = np.full(shape, np.nan) if stiffness_frame else None
    ok = np.zeros(shape, dtype=bool)
    errors: dict[int, str] = {}
    done = np.zeros(total, dtype=bool)
    columns = ([f"i_{a}" for a in names] + list(names) + [f"f{k + 1}_hz" for k in range(n)]
               + [f"tracked{k + 1}_hz" for k in range(n)]
               + ["mac_min", "mechanisms", "stiffness", "status", "reason"])

    tracker = ModeTracker(shape, n) if track else None
    store: _Store | None = None
    if out is not None:
        p = Path(out)
        if p.suffix.lower() == ".csv":
            store = _CsvStore(p, header, shape, columns)
        elif p.suffix.lower() == ".npz":
            store = _NpzStore(p, header, shape, {"frequencies_hz": freq, "tracked_hz": tracked,
                                                 "mac_min": mac, "mechanisms": mech,
                                                 "stiffness": stiff, "ok": ok})
        else:
            raise ConfigError(f"output {out}: the suffix must be .csv or .npz")
        rows, state = store.load()
        for flat, r in rows.items():
            idx = np.unravel_index(flat, shape)
            done[flat] = True
            freq[idx] = [_float(r[f"f{k + 1}_hz"]) for k in range(n)]
            tracked[idx] = [_float(r[f"tracked{k + 1}_hz"]) for k in range(n)]
            mac[idx] = _float(r["mac_min"])
            mech[idx] = int(float(r["mechanisms"]))
            if stiff is not None:
                stiff[idx] = _float(r["stiffness"])
            ok[idx] = r["status"] == "ok"
            if r["reason"]:
                errors[flat] = str(r["reason"])
            if isinstance(store, _NpzStore):
                store.append(flat, {"reason": str(r["reason"])})
        if rows:
            log.info("%s: %d of %d poses already there, continuing", out, len(rows), total)
            if tracker is not None:
                if state is not None:
                    tracker.restore(state)
                else:
                    log.warning("%s: no mode-tracking memory next to it: modes computed now "
                                "are followed from their own neighbours only", out)
        if isinstance(store, _CsvStore):
            store.open()

    todo = [int(i) for i in np.flatnonzero(~done)]
    job = Job(
        key=str(header["hash"]), robot=robot if load_args is None else load_args, kind=kind,
        axes=names, values=tuple(tuple(float(x) for x in v) for v in values), frame=frame,
        base=tuple(sorted(base.items())), n=n, formulation=opts.formulation,
        options=opts, stiffness_frame=stiffness_frame,
        stiffness_entry=stiffness_entry, track=track,
    )
    chunk = chunk_size or max(1, min(64, math.ceil(len(todo) / (8 * max(processes, 2)))))
    bar = Progress(len(todo), progress)
    client = None
    own_client = False
    computed = 0
    try:
        outcomes: Iterator[Outcome]
        if not todo:
            outcomes = iter(())
        elif scheduler is not None:
            if isinstance(scheduler, str):
                client = dask_client(scheduler, processes)
                own_client = True
            else:
                client = scheduler
            # Dask workers may be other machines: send the robot itself, not its path
            outcomes = _run_dask(dataclasses.replace(job, robot=robot), todo, client, chunk)
        elif processes > 1:
            outcomes = _run_pool(job, todo, processes, chunk)
        else:
            # the in-process evaluator reuses the loaded robot
            outcomes = _run_inprocess(job, todo, Evaluator(dataclasses.replace(job, robot=robot)))
        for o in outcomes:
            idx = np.unravel_index(o.flat, shape)
            if o.frequencies is not None:
                ok[idx] = True
                freq[idx] = o.frequencies
                mech[idx] = o.mechanisms
                if stiff is not None:
                    stiff[idx] = o.stiffness
                if tracker is not None and o.shapes is not None:
                    m = tracker.update(o.flat, o.shapes)
                    tracked[idx] = o.frequencies[m.order]
                    mac[idx] = m.mac_min
                else:
                    tracked[idx] = o.frequencies
            if o.reason:
                errors[o.flat] = o.reason
            computed += 1
            if store is not None:
                rec: dict[str, Any] = {f"i_{a}": int(i) for a, i in zip(names, idx, strict=True)}
                rec.update({a: float(v[int(i)])
                            for a, v, i in zip(names, values, idx, strict=True)})
                rec.update({f"f{k + 1}_hz": float(freq[idx][k]) for k in range(n)})
                rec.update({f"tracked{k + 1}_hz": float(tracked[idx][k]) for k in range(n)})
                rec.update(mac_min=float(mac[idx]), mechanisms=int(mech[idx]),
                           stiffness=float(stiff[idx]) if stiff is not None else math.nan,
                           status="ok" if ok[idx] else "failed", reason=o.reason)
                store.append(o.flat, rec)
                store.flush(tracker)
            bar.update()
    finally:
        bar.close()
        if store is not None:
            store.flush(tracker, final=True)
            store.close()
        if own_client and client is not None:
            _close_client(client)

    seconds = time.monotonic() - t0
    res = MapResult(
        robot=robot.name, kind=kind, frame=frame, axes=names, values=values, units=units, n=n,
        frequencies_hz=freq, tracked_hz=tracked, mac_min=mac, mechanisms=mech,
        stiffness=stiff, stiffness_entry=stiffness_entry if stiffness_frame else None, ok=ok,
        errors={tuple(int(i) for i in np.unravel_index(k, shape)): v
                for k, v in sorted(errors.items())},
        computed=computed, seconds=seconds, out=str(out) if out is not None else None,
    )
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
