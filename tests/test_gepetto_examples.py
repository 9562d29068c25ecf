"""examples/gepetto_models.py: the Gepetto 5-bar and Delta with sections from their meshes.

The models are read as they are from shared/third_party (with CI=true a missing copy
fails, never skips). Validation: the Delta's bars are 10 x 2.5 mm rectangles in their STL
(measured from the mesh bounds: x 5.0-7.5 mm, y 5-15 mm); the mesh-cut sections must give
the frequencies of the hand-written rectangle in the right orientation (width 10 mm along
local y) within 0.1 %, and not those of the swapped one. Frequencies otherwise are
regression checks (pinflex's own output, 2026-12-15), not validation.
"""

from __future__ import annotations

import os
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, THIRD_PARTY

import pinflex

CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
if not THIRD_PARTY.is_dir():
    if CI:
        raise FileNotFoundError(f"the Gepetto models are missing: {THIRD_PARTY} (CI=true)")
    pytest.skip(f"shared third-party models absent ({THIRD_PARTY})", allow_module_level=True)
if CI:
    import sectionproperties  # noqa: F401  (CI: the reference tool must be there)
else:
    pytest.importorskip("sectionproperties")

EX = runpy.run_path(str(REPO / "examples" / "gepetto_models.py"), run_name="gepetto_models")


def test_delta_mesh_sections_match_the_right_rectangle():
    auto = EX["analyse"]("gepetto_delta", THIRD_PARTY).frequencies_hz
    right = EX["delta_rectangles"](0.010, 0.0025, THIRD_PARTY).frequencies_hz
    swapped = EX["delta_rectangles"](0.0025, 0.010, THIRD_PARTY).frequencies_hz
    np.testing.assert_allclose(auto, right, rtol=1e-3)
    assert swapped[0] < 0.35 * auto[0]
    # regression check (measured): 1154.4 Hz with sections cut from the STL, 332.6 swapped
    assert auto[0] == pytest.approx(1154.4, rel=2e-3)
    assert swapped[0] == pytest.approx(332.6, rel=2e-3)


def test_gepetto_5bar_from_its_meshes():
    res = EX["analyse"]("gepetto_5bar", THIRD_PARTY)
    beams = {b.name: b for b in res.assembly.structure.beams}
    # the bars are 120 x 50 mm in rod.stl (mesh bounds): A = 6e-3 m^2, Iy = 0.12 * 0.05^3 / 12
    assert beams["rod_2"].section.A == pytest.approx(0.006, rel=1e-3)
    assert beams["rod_2"].section.Iy == pytest.approx(0.12 * 0.05**3 / 12, rel=1e-3)
    assert beams["rod_2"].sections is None
    # end_rod.stl doubles its cross-section near the effector: a stepped link, 4 sections
    secs = beams["end_rod"].sections
    assert secs is not None and len(secs) == 4 and secs[3].A == pytest.approx(2 * secs[0].A)
    assert len(res.mechanisms) == 1  # the two coaxial revolutes on the marker spheres
    # regression check (measured): the 654-t marker spheres make these modes low
    np.testing.assert_allclose(res.frequencies_hz[:5], [0.2050, 1.1264, 3.2736, 8.0477, 15.146],
                               rtol=2e-3)


def test_the_script_runs(capsys):
    assert EX["main"]([str(THIRD_PARTY)]) == 0
    out = capsys.readouterr().out
    assert "Delta mode 1" in out and "gepetto_5bar" in out


def test_examples_point_at_files_as_they_are():
    """The example flex.toml files are the only files added: nothing is copied."""
    for ex in ("gepetto_5bar", "gepetto_delta"):
        assert sorted(p.name for p in (Path(REPO) / "examples" / ex).iterdir()) == ["flex.toml"]


def test_cuts_of_one_shape_are_solved_once(monkeypatch, tmp_path):
    """With 20 elements per link the Delta's bars are cut at 80 stations: cuts of the same
    shape, each crossing other triangles of the STL (and off the beam axis), are one
    sectionproperties solve. Reference: the same model solved cut by cut (every cut whose
    exact key differs solved again, 17 solves), whose frequencies these equal bit for bit
    since each cut is solved centred on its centroid (measured, 2026-12-25). Before, the
    cuts were solved where they lay, and cut by cut (84816b6: 11.9 s here, now 1.5 s)
    matched within 1e-10 (the 5-bar's within 7.5e-7); mode 2 was then 1303.0250663 Hz,
    1.5e-8 from now: the section mesh's own accuracy."""
    from pinflex.io import mesh_sections as ms

    monkeypatch.setenv("PINFLEX_CACHE_DIR", str(tmp_path / "cache"))  # counts its own solves
    solves = []
    solve = ms._solve
    monkeypatch.setattr(ms, "_solve", lambda *a: solves.append(1) or solve(*a))
    robot = pinflex.load(THIRD_PARTY / "robot_delta", flex=REPO / "examples" / "gepetto_delta"
                         / "flex.toml")
    f = pinflex.modes(robot, n=6, elements=20).frequencies_hz[:4]
    assert len(solves) == 2  # rod2's cut differs from the other three bars'
    np.testing.assert_allclose(f, [1154.442389, 1303.0250464, 2045.2153013, 2525.8302436],
                               rtol=1e-8)


@pytest.mark.parametrize("start", ["fork", "spawn"])
def test_a_map_in_processes_warns_once(start, tmp_path):
    """``pinflex map --processes 2`` of the Delta: each of its four mesh-section warnings
    once, as in one process. The map's first pose is analysed before the workers start and
    they get the robot with its cache (the sections, the reduction's sizing, the plans);
    before, each worker cut the sections again and said every warning again (8 lines, seen
    with both start methods, 2026-12-25)."""
    env = dict(os.environ, PINFLEX_MP_START=start, PINFLEX_CACHE_DIR=str(tmp_path / "cache"))
    run = subprocess.run(
        [sys.executable, "-m", "pinflex", "map", str(THIRD_PARTY / "robot_delta"), "--flex",
         str(REPO / "examples" / "gepetto_delta" / "flex.toml"), "--grid",
         "mot1_rod1=-0.1:0.1:3,mot1_rod2=-0.1:0.1:3", "-n", "2", "--processes", "2"],
        capture_output=True, text=True, env=env, timeout=300, check=False)
    assert run.returncode == 0, run.stderr
    assert "9 poses, 9 analysed, 0 failed" in run.stdout
    said = [line for line in run.stderr.splitlines() if "off the beam axis" in line]
    for link in ("connecting_rod1", "connecting_rod2", "rod1", "rod2"):
        assert sum(f"links.{link}:" in line for line in said) == 1, run.stderr
