#!/usr/bin/env python3
"""Workspace maps of the bundled planar robots: poses per second against issue 11's target.

For each robot, in this process: the full mesh of its flex.toml (``reduce=False``) over a
grid, in one process, is the reference run; then the default options (automatic
reduction, mode tracking) in one and two processes, and ``reduce=2`` in one. Each run is
a new ``pinflex.map`` on a robot loaded once and warmed by one analysis (what it caches is
built before the clock starts, as a user's second map would find it). Prints poses/s, the
ratio to the target (1000 poses/s, one process, a five-bar class robot) and to the
reference, and the largest deviation of the first 6 frequencies from the full mesh at the
same poses (target 0.05 %). ``bench_speed.py`` compares the same maps with OpenSeesPy.

    python benchmarks/bench_maps.py [--side 21]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import pinflex

TARGET = 1000.0
"""Issue 11: poses/s of a five-bar class robot's map in one process."""
ACCURACY = 5e-4
"""Issue 11: largest deviation from the full mesh."""
GRIDS = {"fivebar": ("mot1", "mot2", 0.15), "2prrr": ("mot1", "mot2", 0.2)}


def run(robot: pinflex.Robot, name: str, side: int, options: dict, processes: int,
        track: bool) -> tuple[float, pinflex.MapResult]:
    a, b, h = GRIDS[name]
    grid = {a: np.linspace(-h, h, side), b: np.linspace(-h, h, side)}
    t = time.perf_counter()
    res = pinflex.map(robot, grid=grid, n=6, options=options, processes=processes,
                      track=track)
    return time.perf_counter() - t, res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--side", type=int, default=21, help="grid points per axis")
    args = ap.parse_args()
    n_poses = args.side**2
    for name in GRIDS:
        robot = pinflex.load(name)
        for opts in ({"reduce": False}, {}, {"reduce": 2}):
            pinflex.modes(robot, n=6, **opts)  # warm: the caches a second map finds
        t_ref, ref = run(robot, name, args.side, {"reduce": False}, 1, track=False)
        print(f"{name}: {n_poses} poses, 6 modes, target {TARGET:.0f} poses/s in one process")
        print(f"  reference (full mesh, 1 process): {n_poses / t_ref:7.1f} poses/s")
        for label, opts, procs, track in (("default, 1 process", {}, 1, True),
                                          ("default, 2 processes", {}, 2, True),
                                          ("reduce=2, 1 process", {"reduce": 2}, 1, True)):
            t, res = run(robot, name, args.side, opts, procs, track)
            # tracked frequencies are reordered along the tracks: compare them ascending
            ok = ref.ok & res.ok
            dev = np.nanmax(np.abs(np.sort(res.frequencies_hz[ok], axis=-1)
                                   / ref.frequencies_hz[ok] - 1))
            rate = n_poses / t
            verdict = "within" if dev <= ACCURACY else "beyond"
            print(f"  {label:<22} {rate:7.1f} poses/s = {rate / TARGET:.2f} x target, "
                  f"{t_ref / t:.2f} x reference; max deviation of f1..f6 {dev:.1e} "
                  f"({verdict} {ACCURACY:.0e})")


if __name__ == "__main__":
    main()
