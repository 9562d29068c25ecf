"""Every link kind in a robot package: super-elements from files and continuous members.

References: the Euler element's own matrices (a super-element made of them must give the
Euler model exactly); the full 20-element mesh (Guyan is an upper bound, Craig-Bampton
closes the gap); a converged 64-element Euler model and the closed forms of
shared/reference/benchmarks.md for the exact dynamic stiffness.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pinflex
from pinflex.robot.superelement import write_link_superelement

ROBOTS = Path(__file__).resolve().parents[1] / "robots"


def _package(tmp_path: Path, name: str) -> Path:
    d = tmp_path / name
    shutil.copytree(ROBOTS / name, d)
    return d


def _as_superelement(pkg: Path, link: str, spec: object) -> None:
    """Rewrite [links.<link>] of flex.toml to read a super-element."""
    import re

    text = (pkg / "flex.toml").read_text()
    value = spec if isinstance(spec, str) else None
    if value is None:
        raise AssertionError(spec)
    new = f'[links.{link}]\nbeam = "superelement"\nsuperelement = "{value}"\n\n'
    text, n = re.subn(rf"\[links\.{link}\][^\[]*", new, text)
    assert n == 1
    (pkg / "flex.toml").write_text(text)


def test_superelement_of_the_euler_element_is_exact(tmp_path: Path) -> None:
    # distal_2 of the five-bar is turned in its parent and carries the tool on an offset
    # fixed joint: its 1-element Guyan "reduction" is the Euler element itself, written in
    # the link's URDF frame, so the frequencies must agree to round-off.
    pkg = _package(tmp_path, "fivebar")
    robot = pinflex.load(pkg)
    ref = pinflex.modes(robot, n=10, elements=1).frequencies_hz
    spec = write_link_superelement(robot, "distal_2", pkg / "d2.npz", "guyan", elements=1)
    _as_superelement(pkg, "distal_2", Path(str(spec)).name)
    se = pinflex.modes(pinflex.load(pkg), n=10, elements=1)
    np.testing.assert_allclose(se.frequencies_hz, ref, rtol=1e-9)
    assert any(b.kind == "superelement" for b in se.assembly.structure.beams)


@pytest.mark.parametrize("fmt", ["npz", "pch"])
def test_guyan_is_an_upper_bound_and_craig_bampton_closes_the_gap(tmp_path: Path, fmt: str) -> None:
    pkg = _package(tmp_path, "fivebar")
    robot = pinflex.load(pkg)
    full = pinflex.modes(robot, n=6, elements=20).frequencies_hz
    errs = {}
    for method, k in (("guyan", 0), ("craig-bampton", 8)):
        d = _package(tmp_path / method, "fivebar")
        for link in ("proximal_1", "proximal_2", "distal_1", "distal_2"):
            spec = write_link_superelement(robot, link, d / f"{link}.{fmt}", method, k, 20)
            _as_superelement(d, link, Path(str(spec)).name)
        f = pinflex.modes(pinflex.load(d), n=6, elements=20).frequencies_hz
        errs[method] = f / full - 1
    # Guyan (static condensation) is a Rayleigh-Ritz restriction: never below the full
    # model (measured: +6e-5 on mode 1 to +6.5 % on mode 6); Craig-Bampton with 8 modes
    # per link: below 1e-4 (measured 1e-7 on mode 1, at most 2.0e-5).
    assert np.all(errs["guyan"] >= -1e-9)
    assert np.max(errs["guyan"]) > 1e-4
    assert np.max(np.abs(errs["craig-bampton"])) < 1e-4
    assert np.all(np.abs(errs["craig-bampton"]) <= np.abs(errs["guyan"]) + 1e-12)


@pytest.mark.parametrize("name", ["fivebar", "2prrr", "stewart"])
def test_continuous_links_match_converged_fe(name: str) -> None:
    # One exact member per link against 64 Euler elements per link (converged to ~1e-8):
    # the target is 0.05 % on the first 10 modes; measured <= 6e-8, mechanisms
    # (2prrr: 3) counted apart by the Wittrick-Williams count.
    robot = pinflex.load(name)
    fe = pinflex.modes(robot, n=10, elements=64, reduce=False)  # the converged mesh itself
    ex = pinflex.modes(robot, n=10, beam="continuous")
    np.testing.assert_allclose(ex.frequencies_hz, fe.frequencies_hz, rtol=5e-4)
    assert np.max(np.abs(ex.frequencies_hz / fe.frequencies_hz - 1)) < 1e-6
    assert len(ex.mechanisms) == len(fe.mechanisms)
    for d in ex.strain_energy + ex.kinetic_energy:
        assert abs(sum(d.values()) - 1) < 1e-6


def test_reduced_links_converge() -> None:
    # Craig-Bampton reduction of every link onto its attachment nodes (for speed):
    # measured on the Stewart platform, 8 elements, 10 modes kept per link: 5e-6.
    robot = pinflex.load("stewart")
    ref = pinflex.modes(robot, n=10, elements=32, reduce=False).frequencies_hz
    red = pinflex.modes(robot, n=10, elements=8, reduce=10)
    assert red.dofs < pinflex.modes(robot, n=10, elements=8, reduce=False).dofs
    assert np.max(np.abs(red.frequencies_hz / ref - 1)) < 2e-5


def test_bad_superelement_file(tmp_path: Path) -> None:
    pkg = _package(tmp_path, "fivebar")
    np.savez(pkg / "bad.npz", K=np.eye(10), M=np.eye(10))
    _as_superelement(pkg, "distal_1", "bad.npz")
    proc = subprocess.run([sys.executable, "-m", "pinflex", "modes", str(pkg)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    line = proc.stderr.strip().splitlines()
    assert len(line) == 1 and "bad.npz" in line[0] and "10x10" in line[0], proc.stderr
    # A stiffness without the six rigid-body modes of the link (wrong DOF order).
    K, M = np.load(pkg / "bad.npz")["K"], None
    del K, M
    good = write_link_superelement(pinflex.load(ROBOTS / "fivebar"), "distal_1",
                                   pkg / "d1.npz", elements=2)
    data = np.load(pkg / Path(str(good)).name)
    perm = np.r_[6:12, 0:6]
    np.savez(pkg / "swapped.npz", K=data["K"][np.ix_(perm, perm)][:, ::-1][::-1],
             M=data["M"])
    _as_superelement(pkg, "distal_1", "swapped.npz")
    proc = subprocess.run([sys.executable, "-m", "pinflex", "modes", str(pkg)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "swapped.npz" in proc.stderr, proc.stderr


def test_condensed_on_a_craig_bampton_superelement_is_said(tmp_path: Path, caplog) -> None:
    """The condensation rows of a super-element with modal coordinates miss what its
    fixed-interface modes add to the joint force (measured: the five-bar's 6th condensed
    mode 6.9 % off the condensed 20-element mesh with 8 modes per link, exact within
    1.2e-5): not silent, a warning names the links; the exact formulation has none."""
    pkg = _package(tmp_path, "fivebar")
    robot = pinflex.load(pkg)
    d = _package(tmp_path / "cb", "fivebar")
    for link in ("distal_1", "distal_2"):
        spec = write_link_superelement(robot, link, d / f"{link}.npz", "craig-bampton", 8, 20)
        _as_superelement(d, link, Path(str(spec)).name)
    se = pinflex.load(d)
    with caplog.at_level("WARNING", logger="pinflex"):
        pinflex.modes(se, n=6, formulation="exact")
    assert "condensed formulation" not in caplog.text
    with caplog.at_level("WARNING", logger="pinflex"):
        pinflex.modes(se, n=6, formulation="condensed")
    assert "condensed formulation on link(s) distal_1, distal_2 with modal" in caplog.text
