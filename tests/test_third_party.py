"""The three Gepetto example-parallel-robots models (BSD-3, in shared/third_party) load as
they are, close and solve, with a flex.toml written for the test in tmp_path.

Links made flexible: the bars of each model (steel rectangles 50 x 20 mm for the 5-bars,
aluminium rods r = 2 mm for the small delta). Links with three attachment points need
``ends``: the Gepetto 5-bar's end_rod (joint free2, the closure joint closedloop1_B, the
fixed joint effector_frame) and the delta's connecting_rod2 (free1_rod2, closedloop1_B
2.5 mm off its axis, closedloop2_A).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import THIRD_PARTY, require

import pinflex


@pytest.fixture(autouse=True)
def _shared_models() -> None:
    require(THIRD_PARTY)  # skipped without ../shared; with CI=true: fails

RECT = '{ shape = "rectangle", width = 0.05, height = 0.02 }'
ROD = '{ shape = "circle", radius = 0.002 }'

FLEX = {
    "5bar_linkage": ("steel", {"rod": RECT, "rod_2": RECT, "rod_3": RECT,
                               "end_rod": (RECT, ["end_rod", "closedloop1_B"])}),
    "5bar_linkage_iso3d": ("steel", {"part_2": RECT, "part_3": RECT, "part_2_2": RECT,
                                     "part_5": RECT}),
    "robot_delta": ("aluminium", {"rod1": ROD, "rod2": ROD, "connecting_rod1": ROD,
                                  "connecting_rod2": (ROD, ["connecting_rod2", "closedloop2_A"])}),
}

# REGRESSION CHECK, not validation: pinflex's own output (exact formulation, 4 Euler
# elements per link, the full mesh: reduce=False), copied from a run of this branch
# (wt/trust, 2026-12-15) at full precision; no independent code has analysed these models.
EXPECTED = {
    # two coaxial revolutes on the welded 654-t marker spheres: they spin (1 mechanism);
    # 1.3e6 kg at the tip: very low first modes
    "5bar_linkage": (1, [0.033295256462546705, 0.208689046139529, 0.6056515489386121,
                         1.2701483824976287, 2.176165686975001]),
    # '3d' closure of two fixed frames: no mechanism
    "5bar_linkage_iso3d": (0, [17.68549919652723, 20.717100604294245, 62.56672220635507,
                               83.10658052894696, 131.20510057497467]),
    # three '6d' loops, each closed through two coaxial revolutes on spheres: 3 spins
    "robot_delta": (3, [374.73093658236536, 688.580508785243, 1679.4976276463808,
                        1800.9329604688644, 2387.6436035252773]),
}
# Tolerance of the regression check: the table was 2e-3 with 5-digit values; rerunning
# reproduces them to round-off (cond(M) = 2e11 for the 654-t spheres), 1e-6 leaves room
# for another BLAS.
REGRESSION_RTOL = 1e-6


def write_flex(path, name):
    mat, links = FLEX[name]
    lines = ["[materials.steel]", "E = 210e9", "nu = 0.3", "rho = 7800", "",
             "[materials.aluminium]", "E = 70e9", "nu = 0.33", "rho = 2700", "",
             "[defaults]", f'material = "{mat}"', 'beam = "euler"', "elements = 4", ""]
    for ln, spec in links.items():
        lines.append(f"[links.{ln}]")
        if isinstance(spec, tuple):
            spec, ends = spec
            lines.append(f'ends = ["{ends[0]}", "{ends[1]}"]')
        lines += [f"section = {spec}", ""]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(params=sorted(FLEX))
def package(request, tmp_path):
    """A copy of the model's urdf/yaml in tmp_path, with the test's flex.toml."""
    name = request.param
    src = THIRD_PARTY / name
    d = tmp_path / name
    d.mkdir()
    for f in ("robot.urdf", "robot.yaml"):
        shutil.copy(src / f, d / f)
    write_flex(d / "flex.toml", name)
    return name, d


def test_loads_closes_and_solves(package):
    name, d = package
    robot = pinflex.load(d)
    pose = pinflex.solve_pose(robot)
    assert pose.gap < 1e-9
    n_mech, first = EXPECTED[name]
    res = pinflex.modes(robot, n=10, reduce=False)  # the mesh as given: what EXPECTED holds
    f = res.frequencies_hz
    assert f.size == 10 and np.all(np.isfinite(f)) and np.all(np.diff(f) >= 0) and f[0] > 0
    assert len(res.mechanisms) == n_mech
    np.testing.assert_allclose(f[:5], first, rtol=REGRESSION_RTOL)  # regression check
    co = pinflex.modes(robot, n=10, formulation="condensed").frequencies_hz
    # condensed >= exact up to round-off; the Gepetto 5-bar's 654-t spheres (cond(M) = 2e11)
    # leave mode 1 (0.0333 Hz) 3.1e-5 *below* exact (its eigen-residual is 2.7e-5)
    assert np.all(co >= f * (1 - 1e-4))


def test_flex_given_as_a_path_to_the_original_files(tmp_path):
    """Pass the original (read-only) urdf and yaml with flex= a path elsewhere."""
    fx = write_flex(tmp_path / "flex.toml", "5bar_linkage_iso3d")
    robot = pinflex.load(THIRD_PARTY / "5bar_linkage_iso3d" / "robot.urdf",
                         closures=THIRD_PARTY / "5bar_linkage_iso3d" / "robot.yaml", flex=fx)
    f = pinflex.modes(robot, n=5, reduce=False).frequencies_hz
    np.testing.assert_allclose(f, EXPECTED["5bar_linkage_iso3d"][1],
                               rtol=REGRESSION_RTOL)  # regression check


def test_gepetto_5bar_end_rod_needs_ends(tmp_path):
    """Without ``ends`` the end_rod (three attachment points) is refused with a message
    naming the link and the fix."""
    d = tmp_path / "g"
    d.mkdir()
    for f in ("robot.urdf", "robot.yaml"):
        shutil.copy(THIRD_PARTY / "5bar_linkage" / f, d / f)
    text = write_flex(d / "flex.toml", "5bar_linkage").read_text()
    (d / "flex.toml").write_text(text.replace('ends = ["end_rod", "closedloop1_B"]\n', ""))
    with pytest.raises(pinflex.PinflexError, match=r"end_rod.*ends"):
        pinflex.modes(pinflex.load(d), n=4)
