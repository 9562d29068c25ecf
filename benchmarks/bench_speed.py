#!/usr/bin/env python3
"""pinflex with default options against OpenSeesPy, on the model as a user writes it.

The 6-UPS Stewart platform and the five-bar written as a user meshes them (flex.toml
``elements = 10`` per leg tube, resp. 20 per link, in a temporary copy of the bundled
package), first 10 modes, default options (automatic reduction). OpenSeesPy runs its
independent models of the same robots (tests/opensees_models.py, elasticBeamColumn with
consistent mass, ARPACK) on the same mesh, in this process. Accuracy of each side is
against a converged reference: pinflex's exact continuous members (Wittrick-Williams),
which agree with 64-element meshes to < 1e-6 (tests/test_link_kinds.py).

What each side caches: pinflex's Robot keeps, between poses, each link's matrices in its
own axes and their Craig-Bampton family (one per distinct link: equal links share it;
built lazily on the first analysis, counted in the one-off time); nothing else is kept
between poses (no mode choice carried from one pose to the next: a pose's answer is that
of a fresh analysis), and the loop closure is solved at every pose. OpenSees keeps
nothing: its model is built and solved at each call (its geometry changes with the pose;
the home pose is timed, the others cost the same).

Timings are best of ``--repeat`` runs (the machine is shared: noisy).

    PYTHONPATH=$PWD python benchmarks/bench_speed.py [--repeat 5] [--map-side 12]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import opensees_models as om  # noqa: E402

import pinflex  # noqa: E402

N = 10


def best(fn: Callable[[], object], repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def user_copy(name: str, elements: int, where: Path) -> Path:
    """The bundled package with ``elements`` per link written in its flex.toml."""
    dest = where / f"{name}_{elements}"
    shutil.copytree(ROOT / "robots" / name, dest)
    toml = dest / "flex.toml"
    text = toml.read_text()
    text, k = re.subn(r"(?m)^elements\s*=\s*\d+", f"elements = {elements}", text)
    if k == 0:
        text = text.replace("[defaults]\n", f"[defaults]\nelements = {elements}\n", 1)
    toml.write_text(text)
    return dest


def machine() -> str:
    blas = "?"
    try:
        cfg = np.show_config(mode="dicts")  # type: ignore[call-arg]
        b = cfg["Build Dependencies"]["blas"]  # type: ignore[index]
        blas = f"{b.get('name')} {b.get('version', '')}".strip()
    except (TypeError, KeyError):
        pass
    return (f"{platform.machine()} {os.cpu_count()} cores, {platform.python_implementation()} "
            f"{platform.python_version()}, numpy {np.__version__} ({blas}), "
            f"pinflex {pinflex.__version__}")


def poses_stewart(k: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(1)
    return [{f"mot_{i}": float(v) for i, v in enumerate(rng.uniform(-0.02, 0.02, 6), 1)}
            for _ in range(k)]


def poses_fivebar(k: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(1)
    return [{"mot1": float(a), "mot2": float(b)} for a, b in rng.uniform(-0.15, 0.15, (k, 2))]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--map-side", type=int, default=12, help="map grid points per axis")
    args = ap.parse_args()
    print("machine:", machine())
    print("(shared with other jobs while measured: best of", args.repeat, "runs)")
    tmp = Path(tempfile.mkdtemp())
    cases = (("stewart", 10, poses_stewart, lambda el: om.stewart_frequencies(N, el, 1e14)),
             ("fivebar", 20, poses_fivebar, lambda el: om.fivebar_frequencies(N, el)))
    for name, el, poses, opensees in cases:
        pkg = user_copy(name, el, tmp)
        robot = pinflex.load(pkg)
        ref = pinflex.modes(robot, n=N, beam="continuous").frequencies_hz
        res = pinflex.modes(robot, n=N)
        full = pinflex.modes(robot, n=N, reduce=False)
        f_os = opensees(el)
        err_pf = float(np.max(np.abs(res.frequencies_hz / ref - 1)))
        err_full = float(np.max(np.abs(full.frequencies_hz / ref - 1)))
        err_os = float(np.max(np.abs(f_os / ref - 1)))
        print(f"\n{name}: {el} Euler elements per link as written, {N} modes, home pose")
        print(f"  accuracy vs converged (continuous members): pinflex default {err_pf:.1e} "
              f"(stated bound vs its full mesh {res.error_estimate.max():.1e}; full mesh "
              f"{err_full:.1e}), OpenSees same mesh {err_os:.1e}")
        print(f"  DOFs: pinflex default {res.dofs} (full mesh {full.dofs})")
        # repeated poses of a loaded robot
        an = pinflex.Analyzer(robot, n=N)
        ps = poses(15)
        an.modes(ps[0])

        def sweep(an: pinflex.Analyzer = an, ps: list[dict[str, float]] = ps) -> None:
            for p in ps:
                an.modes(p)

        t_pf = best(sweep, args.repeat) / len(ps)
        t_os = best(lambda el=el, f=opensees: f(el), args.repeat)
        print(f"  repeated poses: pinflex {t_pf * 1e3:7.2f} ms/pose, OpenSees "
              f"{t_os * 1e3:7.2f} ms/pose -> {t_os / t_pf:5.1f}x")

        # one-off: load + first modes (a new Robot: its caches empty)
        def one_off(pkg: Path = pkg) -> None:
            pinflex.modes(pinflex.load(pkg), n=N)

        t_one = best(one_off, args.repeat)
        print(f"  one-off (load + modes): pinflex {t_one * 1e3:7.2f} ms, OpenSees "
              f"{t_os * 1e3:7.2f} ms -> {t_os / t_one:5.1f}x")
        # map throughput, one process
        side = args.map_side
        if name == "stewart":
            grid = {"mot_1": np.linspace(-0.02, 0.02, side),
                    "mot_2": np.linspace(-0.02, 0.02, side)}
        else:
            grid = {"mot1": np.linspace(-0.15, 0.15, side),
                    "mot2": np.linspace(-0.15, 0.15, side)}
        t = time.perf_counter()
        m = pinflex.map(robot, grid=grid, n=6, processes=1, track=False)
        rate = side * side / (time.perf_counter() - t)
        mf = pinflex.map(robot, grid=grid, n=6, processes=1, track=False,
                         options={"reduce": False})
        ok = m.ok & mf.ok
        dev = float(np.nanmax(np.abs(m.frequencies_hz[ok] / mf.frequencies_hz[ok] - 1)))
        print(f"  map ({side}x{side} poses, 6 modes, 1 process): pinflex {rate:7.1f} poses/s "
              f"(max deviation from the full mesh {dev:.1e}); OpenSees {1 / t_os:7.1f} "
              f"poses/s -> {rate * t_os:5.1f}x")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
