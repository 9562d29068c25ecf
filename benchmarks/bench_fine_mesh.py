"""Finely meshed links: time and peak memory of a one-off analysis, against OpenSeesPy.

A user who meshes a link finely (hundreds or thousands of elements) gets the default model
(each link reduced, a bound per mode) or the full mesh (``reduce=False``). Each run is a
new process (load, 10 modes at the home pose, imports excluded, the URDF cache off), so
its peak RSS is its own; OpenSeesPy (tests/opensees_models.py) builds and solves the same
mesh in a new process too (ARPACK on ProfileSPD). Imports are made before the clock
starts (pinflex and yourdfpy, which pinflex.load reads the URDF with; openseespy). One run
each: a one-off. Accuracy of each against the converged answer (pinflex's exact
continuous members). Prints the ratios.

    python benchmarks/bench_fine_mesh.py [--cases fivebar:400,fivebar:1000,stewart:1000]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
N = 10


def _one(name: str, elements: int, what: str) -> dict[str, Any]:
    """One measurement in this process (called in a new process by :func:`measure`)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    sys.path.insert(0, str(ROOT / "tests"))
    os.environ["PINFLEX_CACHE_DIR"] = "off"
    if what == "opensees":
        import opensees_models as om
        import openseespy.opensees  # noqa: F401  # imported before the clock, as pinflex

        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t = time.perf_counter()
        f = (om.stewart_frequencies(N, elements, 1e14) if name == "stewart"
             else om.fivebar_frequencies(N, elements))
        dt = time.perf_counter() - t
    else:
        import bench_speed as bs
        import yourdfpy  # noqa: F401  # what pinflex.load reads URDFs with: imported first

        import pinflex

        pkg = bs.user_copy(name, elements, Path(tempfile.mkdtemp()))
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t = time.perf_counter()
        res = pinflex.modes(pinflex.load(pkg), n=N, reduce=False if what == "full" else "auto")
        dt = time.perf_counter() - t
        f = res.frequencies_hz
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"seconds": dt, "peak_mb": peak / 1024, "above_mb": (peak - base) / 1024,
            "frequencies": [float(x) for x in f]}


def measure(name: str, elements: int, what: str) -> dict[str, Any]:
    """:func:`_one` in a new Python process (its own peak memory)."""
    out = subprocess.run([sys.executable, __file__, "--one", name, str(elements), what],
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{name} {elements} {what} failed: {out.stderr[-800:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="fivebar:400,fivebar:1000,stewart:1000")
    ap.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        name, el, what = args.one
        print(json.dumps(_one(name, int(el), what)))
        return
    import pinflex

    for case in args.cases.split(","):
        name, el_s = case.split(":")
        el = int(el_s)
        ref = pinflex.modes(pinflex.load(name), n=N, beam="continuous").frequencies_hz
        rows = {what: measure(name, el, what) for what in ("auto", "full", "opensees")}

        def err(r: dict[str, Any], ref: np.ndarray = ref) -> float:
            return float(np.max(np.abs(np.asarray(r["frequencies"]) / ref - 1)))

        print(f"{name}, {el} elements per link, {N} modes, one-off in a new process "
              f"(load + modes; imports before the clock):")
        for what, label in (("auto", "pinflex default"), ("full", "pinflex reduce=False"),
                            ("opensees", "OpenSees same mesh")):
            r = rows[what]
            print(f"  {label:22s} {r['seconds']:8.2f} s, peak RSS {r['peak_mb']:6.0f} MB "
                  f"({r['above_mb']:5.0f} MB above its imports), error vs converged "
                  f"{err(r):.1e}")
        os_t = rows["opensees"]["seconds"]
        print(f"  ratio to OpenSees: default {os_t / rows['auto']['seconds']:.1f}x, "
              f"full mesh {os_t / rows['full']['seconds']:.1f}x")


if __name__ == "__main__":
    main()
