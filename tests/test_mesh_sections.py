"""Sections cut from mesh links (issue 12 item 2): ``section = "auto"`` on STL geometry.

The bundled five-bar (a spatial model: its out-of-plane modes twist the links, so torsion
J counts) with its four flexible links' collision cylinders replaced by STL meshes written
here with trimesh: a tube, a solid rod and a rectangular bar. The reference is the same
robot with the analytic sections of pinflex.core.sections (closed forms: pi r^4 / 4,
b h^3 / 12, the tube's and circle's exact J = 2 I; the rectangle's J from Roark's series,
which the finite-element J of sectionproperties matches to 0.04 % for 20 x 12 mm).
The meshes are 128-sided polygons (area -0.04 %, I -0.08 %): frequencies agree to 0.5 %.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import ROBOTS

import pinflex
from pinflex.errors import MissingExtraError, ModelError
from pinflex.io import mesh_sections as ms

if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    import sectionproperties  # noqa: F401  (CI: a missing reference tool fails, never skips)
else:
    pytest.importorskip("sectionproperties")

SRC = ROBOTS / "fivebar"
FLEXIBLE = {"proximal_1": 0.25, "proximal_2": 0.25, "distal_1": 0.35, "distal_2": 0.35}
# per link kind: (outer or width, inner or height) [m]
DIMS = {
    "tube": {"proximal": (0.015, 0.012), "distal": (0.012, 0.010)},
    "rod": {"proximal": (0.015, 0.0), "distal": (0.012, 0.0)},
    "bar": {"proximal": (0.020, 0.012), "distal": (0.016, 0.010)},
}
FLEX_HEAD = """[materials.aluminium]
E = 70e9
nu = 0.33
rho = 2700

[defaults]
material = "aluminium"
beam = "{beam}"
elements = 4

[links.tool]
rigid = true

[actuators]
mot1 = "locked"
mot2 = "locked"
"""


def _mesh(kind: str, dims: tuple[float, float], length: float) -> trimesh.Trimesh:
    """A mesh along z, centred (the URDF collision origin turns z into the link's x)."""
    a, b = dims
    if kind == "tube":
        return trimesh.creation.annulus(r_min=b, r_max=a, height=length, sections=128)
    if kind == "rod":
        return trimesh.creation.cylinder(radius=a, height=length, sections=128)
    # rpy (0, pi/2, 0) maps mesh x to link -z: extents (height, width, L)
    return trimesh.creation.box(extents=(b, a, length))


def _analytic(kind: str, dims: tuple[float, float]) -> str:
    a, b = dims
    if kind == "tube":
        return f'{{ shape = "tube", outer_radius = {a}, inner_radius = {b} }}'
    if kind == "rod":
        return f'{{ shape = "circle", radius = {a} }}'
    return f'{{ shape = "rectangle", width = {a}, height = {b} }}'


def _packages(tmp_path: Path, kind: str, beam: str = "euler", mm: bool = False):
    """(mesh package, analytic package) of the five-bar with ``kind`` links."""
    mesh_dir = tmp_path / f"{kind}_mesh"
    ana_dir = tmp_path / f"{kind}_analytic"
    for d in (mesh_dir, ana_dir):
        shutil.copytree(SRC, d)
    text = (SRC / "robot.urdf").read_text()
    flex_m = FLEX_HEAD.format(beam=beam)
    flex_a = FLEX_HEAD.format(beam=beam)
    (mesh_dir / "meshes").mkdir()
    for ln, L in FLEXIBLE.items():
        dims = DIMS[kind][ln.split("_")[0]]
        m = _mesh(kind, dims, L)
        scale = ""
        if mm:
            m.apply_scale(1000.0)
            scale = ' scale="0.001 0.001 0.001"'
        m.export(mesh_dir / "meshes" / f"{ln}.stl")
        pat = (rf'(<link name="{ln}">.*?<collision>\s*<origin[^>]*/>\s*<geometry>)'
               r"<cylinder[^>]*/>")
        text = re.sub(pat, rf'\1<mesh filename="package://fivebar/meshes/{ln}.stl"{scale}/>',
                      text, count=1, flags=re.S)
        flex_m += f'\n[links.{ln}]\nsection = "auto"\n'
        flex_a += f"\n[links.{ln}]\nsection = {_analytic(kind, dims)}\n"
    assert text.count("meshes/") == 4
    (mesh_dir / "robot.urdf").write_text(text)
    (mesh_dir / "flex.toml").write_text(flex_m)
    (ana_dir / "flex.toml").write_text(flex_a)
    return mesh_dir, ana_dir


@pytest.mark.parametrize(("kind", "beam", "mm"), [
    ("tube", "euler", True), ("rod", "euler", False), ("bar", "euler", False),
    ("bar", "timoshenko", False),
])
def test_mesh_sections_give_the_analytic_frequencies(tmp_path, kind, beam, mm):
    mesh_dir, ana_dir = _packages(tmp_path, kind, beam, mm)
    robot = pinflex.load(mesh_dir)
    f_mesh = pinflex.modes(robot, n=8).frequencies_hz
    f_ana = pinflex.modes(pinflex.load(ana_dir), n=8).frequencies_hz
    np.testing.assert_allclose(f_mesh, f_ana, rtol=5e-3)
    # the cut values themselves (closed forms above; J: 2 I for round, Roark for the bar)
    res = pinflex.modes(robot, n=1)
    for b in res.assembly.structure.beams:
        a, c = DIMS[kind][b.name.split("_")[0]]
        s = b.section
        assert s.shape == "mesh" and "meshes" not in s.source and f"{b.name}.stl" in s.source
        assert b.sections is None  # prismatic: one section
        if kind == "bar":
            ref = pinflex.core.sections.rectangle(a, c)
        elif kind == "tube":
            ref = pinflex.core.sections.tube(a, c)
        else:
            ref = pinflex.core.sections.circle(a)
        for k in ("A", "Iy", "Iz", "J"):
            assert getattr(s, k) == pytest.approx(getattr(ref, k), rel=2e-3), (b.name, k)


def test_rectangle_width_lies_along_local_y(tmp_path):
    """A 20 (local y) x 12 (local z) mm bar: Iy = w h^3 / 12 is the small one; the
    polar moment is not J (J / (Iy + Iz) = 0.66 for this bar)."""
    mesh_dir, _ = _packages(tmp_path, "bar")
    b = next(x for x in pinflex.modes(pinflex.load(mesh_dir), n=1).assembly.structure.beams
             if x.name == "proximal_1")
    assert b.section.Iy == pytest.approx(0.020 * 0.012**3 / 12, rel=1e-3)
    assert b.section.Iz == pytest.approx(0.012 * 0.020**3 / 12, rel=1e-3)
    assert b.section.J / (b.section.Iy + b.section.Iz) == pytest.approx(0.66, abs=0.005)


def test_tapered_mesh_gives_one_section_per_element(tmp_path):
    """A conical rod r = 15 -> 7 mm along proximal_1: four elements, four sections, each
    the circle of the radius at its (clamped) station, pi r(s)^2, within the polygon's
    0.1 %."""
    mesh_dir, _ = _packages(tmp_path, "rod")
    L, r0, r1 = 0.25, 0.015, 0.007
    cone = trimesh.creation.cone(radius=1.0, height=1.0, sections=128)
    # frustum: cut the unit cone between heights 0 and 1 - r1 / r0, then scale
    frustum = cone.slice_plane([0, 0, 1 - r1 / r0], [0, 0, -1], cap=True)
    frustum.apply_scale([r0, r0, L / (1 - r1 / r0)])
    frustum.apply_translation([0, 0, -L / 2])
    assert frustum.is_watertight
    frustum.export(mesh_dir / "meshes" / "proximal_1.stl")
    robot = pinflex.load(mesh_dir)
    res = pinflex.modes(robot, n=4)
    b = next(x for x in res.assembly.structure.beams if x.name == "proximal_1")
    assert b.sections is not None and len(b.sections) == 4
    s_el = ms.stations_for([(k + 0.5) * L / 4 for k in range(4)], L)
    # link x runs along mesh +z (rpy 0 pi/2 0 turns z into x... and the frustum's wide end
    # is at mesh z = -L/2 -> link x = 0)
    for sec, s in zip(b.sections, s_el, strict=True):
        r = r0 + (r1 - r0) * s / L
        assert sec.A == pytest.approx(math.pi * r * r, rel=2e-3)
        assert f"s/L = {s / L:.3g}" in sec.source
    assert all(a.A > c.A for a, c in zip(b.sections[:-1], b.sections[1:], strict=True))
    assert np.all(np.isfinite(res.frequencies_hz))


def test_open_mesh_is_an_error_naming_the_link(tmp_path):
    mesh_dir, _ = _packages(tmp_path, "bar")
    box = trimesh.creation.box(extents=(0.012, 0.02, 0.25))
    box.update_faces(np.arange(len(box.faces) - 1))  # one triangle missing
    box.export(mesh_dir / "meshes" / "distal_2.stl")
    with pytest.raises(ModelError, match=r"links\.distal_2.*distal_2\.stl.*watertight"):
        pinflex.modes(pinflex.load(mesh_dir), n=2)


def test_mesh_that_misses_the_beam_axis_is_named(tmp_path):
    mesh_dir, _ = _packages(tmp_path, "bar")
    box = trimesh.creation.box(extents=(0.012, 0.02, 0.05))  # only the middle 50 mm
    box.export(mesh_dir / "meshes" / "distal_1.stl")
    with pytest.raises(ModelError, match=r"links\.distal_1.*cannot be cut cleanly"):
        pinflex.modes(pinflex.load(mesh_dir), n=2)


def test_without_sectionproperties_the_error_says_how_to_install(tmp_path, monkeypatch):
    mesh_dir, _ = _packages(tmp_path, "rod")
    monkeypatch.setitem(sys.modules, "sectionproperties.analysis.section", None)
    with pytest.raises(MissingExtraError, match=r'pip install "pinflex\[mesh\]"'):
        pinflex.modes(pinflex.load(mesh_dir), n=2)


def test_off_axis_warning_is_said_once_per_robot(tmp_path, caplog):
    """A bar whose cuts sit 4 mm off the beam axis (26 % of sqrt(A)): one warning for the
    link, not one more at every analysis with other options (each cuts its sections again);
    a robot loaded anew says it again."""
    mesh_dir, _ = _packages(tmp_path, "bar")
    box = trimesh.creation.box(extents=(0.012, 0.02, 0.25))
    box.apply_translation([0.0, 0.004, 0.0])
    box.export(mesh_dir / "meshes" / "distal_1.stl")

    def said() -> int:
        return sum("links.distal_1" in r.getMessage() and "off the beam axis" in r.getMessage()
                   for r in caplog.records)

    robot = pinflex.load(mesh_dir)
    with caplog.at_level("WARNING", logger="pinflex.io.mesh_sections"):
        pinflex.modes(robot, n=2)
        assert said() == 1
        for kw in ({"elements": 6}, {"beam": "timoshenko"}, {"reduce": False}):
            pinflex.modes(robot, n=2, **kw)
        assert said() == 1
        pinflex.modes(pinflex.load(mesh_dir), n=2)
        assert said() == 2


def test_other_options_of_the_same_mesh_cut_nothing_again(tmp_path, monkeypatch):
    """A link's sections depend on its geometry and stations, not on the beam theory or
    the reduction: analyses with those changed reuse the cuts (on the Gepetto Delta they
    took 0.07-0.09 s a call); other elements are other stations, cut anew."""
    monkeypatch.setenv("PINFLEX_CACHE_DIR", str(tmp_path / "cache"))  # counts its own cuts
    mesh_dir, _ = _packages(tmp_path, "bar")
    cuts = []
    real = ms.cut_polygons
    monkeypatch.setattr(ms, "cut_polygons", lambda *a, **k: cuts.append(1) or real(*a, **k))
    robot = pinflex.load(mesh_dir)
    first = pinflex.modes(robot, n=2)
    made = len(cuts)
    assert made > 0
    for kw in ({"beam": "timoshenko"}, {"reduce": False}, {"formulation": "condensed"}):
        pinflex.modes(robot, n=2, **kw)
    assert len(cuts) == made
    again = pinflex.modes(robot, n=2)
    np.testing.assert_array_equal(again.frequencies_hz, first.frequencies_hz)
    pinflex.modes(robot, n=2, elements=6)
    assert len(cuts) > made


def _cutting(monkeypatch) -> list[int]:
    """Counts the cuts made (a cache hit makes none)."""
    cuts: list[int] = []
    real = ms.cut_polygons
    monkeypatch.setattr(ms, "cut_polygons", lambda *a, **k: cuts.append(1) or real(*a, **k))
    return cuts


def test_sections_are_kept_on_disk_between_runs(tmp_path, monkeypatch, caplog):
    """A command run again on the same mesh package cuts nothing (pinflex.io.section_cache):
    the reference is the first run's answer, equal bit for bit, with its warning said
    again (the bar 4 mm off axis); a mesh edited is cut again, and a damaged file is
    said and cut again."""
    monkeypatch.setenv("PINFLEX_CACHE_DIR", str(tmp_path / "cache"))
    mesh_dir, _ = _packages(tmp_path, "bar")
    bar = trimesh.creation.box(extents=(0.012, 0.02, 0.25))
    bar.apply_translation([0.0, 0.004, 0.0])
    bar.export(mesh_dir / "meshes" / "distal_1.stl")
    cuts = _cutting(monkeypatch)

    def run() -> tuple[np.ndarray, list[str]]:
        caplog.clear()
        with caplog.at_level("WARNING", logger="pinflex.io.mesh_sections"):
            f = pinflex.modes(pinflex.load(mesh_dir), n=4).frequencies_hz
        return f, [r.getMessage() for r in caplog.records]

    first, said = run()
    made = len(cuts)
    files = sorted((tmp_path / "cache").glob("sections-*.json"))
    assert made > 0 and len(files) == 4  # one per flexible link
    assert len(said) == 1 and "links.distal_1" in said[0] and "off the beam axis" in said[0]
    again, said_again = run()
    assert len(cuts) == made  # nothing cut
    np.testing.assert_array_equal(again, first)
    assert said_again == said
    # an edited mesh is another key: cut again, another answer
    trimesh.creation.box(extents=(0.012, 0.024, 0.25)).export(mesh_dir / "meshes" /
                                                              "distal_1.stl")
    edited, _ = run()
    assert len(cuts) > made and not np.array_equal(edited, first)
    # a damaged file is said and cut again. The answer is the cold run's: the edited run
    # read the proximal links' sections as the first run cut them, where their bar (12 x
    # 20 mm) shared one solve with distal_1's shifted one (same shape: _shape); cut anew,
    # they are solved unshifted: 3.1e-7 apart in frequency (measured), within SAME_SHAPE
    for f in sorted((tmp_path / "cache").glob("sections-*.json")):
        f.write_text("{not json")
    made = len(cuts)
    fixed, said_fixed = run()
    np.testing.assert_allclose(fixed, edited, rtol=1e-6)
    monkeypatch.setenv("PINFLEX_CACHE_DIR", "off")
    np.testing.assert_array_equal(fixed, run()[0])  # the cold run, bit for bit
    assert len(cuts) > made
    assert sum("damaged cache file of mesh sections" in m for m in said_fixed) == 4


def test_a_command_run_again_imports_no_mesh_library(tmp_path):
    """The second ``pinflex modes`` on a mesh package imports neither trimesh nor
    sectionproperties (about 1.4 s of a command on the Gepetto Delta); its output is the
    first's."""
    mesh_dir, _ = _packages(tmp_path, "rod")
    env = {**os.environ, "PINFLEX_CACHE_DIR": str(tmp_path / "cache")}
    code = ("import sys, json, pinflex; r = pinflex.modes(pinflex.load(sys.argv[1]), n=3); "
            "print(json.dumps([list(r.frequencies_hz), [m for m in ('trimesh', "
            "'sectionproperties', 'shapely') if m in sys.modules]]))")
    out = [json.loads(subprocess.run([sys.executable, "-c", code, str(mesh_dir)], env=env,
                                     capture_output=True, text=True, check=True,
                                     timeout=300).stdout) for _ in range(2)]
    assert out[0][1] == ["trimesh", "sectionproperties", "shapely"]  # the first run cuts
    assert out[1] == [out[0][0], []]  # the second reads: the same numbers, nothing imported


def test_no_sections_are_kept_with_the_cache_off(tmp_path, monkeypatch):
    """``PINFLEX_CACHE_DIR=off``: every run cuts (and nothing is written anywhere)."""
    monkeypatch.setenv("PINFLEX_CACHE_DIR", "off")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    mesh_dir, _ = _packages(tmp_path, "rod")
    cuts = _cutting(monkeypatch)
    pinflex.modes(pinflex.load(mesh_dir), n=2)
    made = len(cuts)
    pinflex.modes(pinflex.load(mesh_dir), n=2)
    assert len(cuts) == 2 * made > 0
    assert not (tmp_path / "home").exists() and not (tmp_path / "xdg").exists()


def test_one_shape_cut_at_other_places_is_one_section():
    """A 10 x 2.5 mm bar's cut (with points along its edges, as a mesh cut has) at four
    places in its plane, each solved alone (an empty cache): the same bits. Before, each
    place gave another mesh of the cut, and the torsion constant spread by 4.7e-6 and kz by
    2.0e-6 (measured, 2026-12-25): which cut of a shape was solved first, or kept from an
    earlier run, set the link's section."""
    from shapely.geometry import Polygon

    def bar(x0: float, y0: float) -> Polygon:
        xs, ys = np.linspace(0.0, 0.010, 7), np.linspace(0.0, 0.0025, 3)
        pts = ([(x, 0.0) for x in xs] + [(0.010, y) for y in ys[1:]]
               + [(x, 0.0025) for x in xs[::-1][1:]] + [(0.0, y) for y in ys[::-1][1:-1]])
        return Polygon([(x + x0, y + y0) for x, y in pts])

    places = [(0.0, 0.0), (0.0123456789, -0.0031415926), (-0.02, 0.0005), (1e-3 / 3, 2e-3 / 7)]
    got = [ms._properties([bar(*p)], 0.33, {}) for p in places]
    for k in ("A", "Iy", "Iz", "Iyz", "J", "ky", "kz"):
        assert len({g[k] for g in got}) == 1, k
    for g, (x0, y0) in zip(got, places, strict=True):  # each at its own centroid
        assert g["cy"] == pytest.approx(x0 + 0.005, abs=1e-12)
        assert g["cz"] == pytest.approx(y0 + 0.00125, abs=1e-12)
    # Roark's J of a 4:1 rectangle, b h^3 (1/3 - 0.21 (h/b)(1 - (h/b)^4 / 12)): within 0.1 %
    b, h = 0.010, 0.0025
    J = b * h**3 * (1 / 3 - 0.21 * (h / b) * (1 - (h / b) ** 4 / 12))
    assert got[0]["J"] == pytest.approx(J, rel=1e-3)
