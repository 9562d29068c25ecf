#!/usr/bin/env python3
"""Print the README's validation table: pinflex beside each reference, from a fresh run.

References: shared/reference/benchmarks.md (NAFEMS FV2, FV4; VPCS SDLL15, SDLL01; closed
forms) and the independent OpenSeesPy models of tests/opensees_models.py.

    python benchmarks/validation_table.py
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import opensees_models as om  # noqa: E402
import test_benchmarks_nafems as nb  # noqa: E402

import pinflex  # noqa: E402


def row(case: str, mesh: str, ours: np.ndarray, ref: np.ndarray, src: str) -> None:
    ours, ref = np.asarray(ours), np.asarray(ref)
    err = np.max(np.abs(ours / ref - 1))
    o = ", ".join(f"{v:.4g}" for v in ours[:4])
    r = ", ".join(f"{v:.4g}" for v in ref[:4])
    print(f"| {case} | {mesh} | {o} ... | {r} ... | {err:.1e} | {src} |")


def main() -> None:
    print("| case | pinflex model | pinflex [Hz] | reference [Hz] | max deviation | reference |")
    print("|---|---|---|---|---|---|")
    a, e = nb._solve(nb.fv2_structure(4), 60)
    frac = nb.direction_energy(a, e.shapes)
    f = e.frequencies_hz[frac[:, [0, 1, 5]].sum(axis=1) > 0.99][:16]
    ref = np.array([11.336] + [17.709] * 7 + [45.345] + [57.390] * 7)
    row("NAFEMS FV2 double cross, 16 in-plane modes", "4 Euler el./arm", f, ref, "NAFEMS R0015")
    s = nb.sdll01_structure("timoshenko")
    row("VPCS SDLL01 Timoshenko, 6 in-plane modes", "40 Timoshenko el.", nb._in_plane(s)[:6],
        nb.SDLL01_T, "code_aster sdll01a")
    fe = nb._in_plane(nb.sdll01_structure("euler"))
    fe = np.array([x for x in fe if abs(x - 1265.924) > 5 and abs(x - 3797.773) > 5][:2])
    row("VPCS SDLL01, Euler instead (bending)", "40 Euler el.", fe, [459.2, 1836.9],
        "benchmarks.md")
    mat = nb.Material.make(E=2.1e11, rho=7800.0, nu=0.3)
    nodes = np.stack([np.linspace(0, 10, 21), np.zeros(21), np.zeros(21)], 1)
    b = nb.Beam("tube", nodes, nb.tube(0.175, 0.16), mat, "euler", nb.Z)
    st = nb.Structure((b,), (nb.point_mass("tip", nodes[-1], 1000.0),),
                      (nb.fixed_joint("clamp", nb.GROUND, "tube", np.zeros(3)),
                       nb.fixed_joint("weld", "tube", "tip", nodes[-1])))
    row("VPCS SDLL15 tube + 1 t tip mass, 10 modes", "20 Euler el.", nb._solve(st, 10)[1]
        .frequencies_hz, [1.65, 1.65, 16.07, 16.07, 50.02, 50.02, 76.47, 80.47, 103.2, 103.2],
        "code_aster sdll15a")
    mat = nb.Material.make(E=200e9, rho=8000.0, nu=0.3)
    nodes = np.stack([np.linspace(0, 10, 6), np.zeros(6), np.zeros(6)], 1)
    end, y = nodes[-1].copy(), np.array([0.0, 2.0, 0.0])
    masses = nb.RigidBody("masses", end, (nb.Inertia("m1", 1e4, end + y, np.zeros((3, 3))),
                                          nb.Inertia("m2", 1e3, end - y, np.zeros((3, 3)))))
    st = nb.Structure((nb.Beam("beam", nodes, nb.circle(0.25), mat, "euler", nb.Z),),
                      (masses,), (nb.fixed_joint("clamp", nb.GROUND, "beam", np.zeros(3)),
                                  nb.fixed_joint("links", "beam", "masses", end)))
    row("NAFEMS FV4 cantilever + offset masses (geometry inferred)", "5 Euler el.",
        nb._solve(st, 6)[1].frequencies_hz, [1.723, 1.727, 7.413, 9.972, 18.155, 26.957],
        "OptiStruct OS-V:0410")
    for name, fn in (("fivebar", om.fivebar_frequencies), ("stewart", om.stewart_frequencies)):
        ours = pinflex.modes(pinflex.load(name), n=10, elements=8, reduce=False).frequencies_hz
        row(f"`{name}` mechanism, 10 modes", "8 Euler el./link", ours, fn(10, 8),
            "OpenSeesPy (independent model)")
        ex = pinflex.modes(pinflex.load(name), n=10, beam="continuous").frequencies_hz
        conv = pinflex.modes(pinflex.load(name), n=10, elements=64, reduce=False).frequencies_hz
        row(f"`{name}`, continuous members", "1 exact member/link", ex, conv,
            "pinflex, 64 el./link")


if __name__ == "__main__":
    main()
