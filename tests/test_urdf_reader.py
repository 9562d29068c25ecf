"""The URDF reader (yourdfpy): bad values named in one line, Pinocchio kept quiet, meshes
kept inside the package (issue 9 items 2, 3, 7; issue 12 item 1).

Each case mutates the bundled five-bar's URDF (a copy in tmp_path) in one place; before
this reader, these were accepted (NaN, bad inertias, zero axes), or were a traceback /
Pinocchio's own multi-line output (unknown type, duplicate names).
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import ROBOTS

import pinflex
from pinflex.errors import InputFileError, PinflexError
from pinflex.io.meshes import load_mesh, package_roots, resolve_mesh
from pinflex.io.urdf import read_urdf

SRC = ROBOTS / "fivebar"
INERTIA = ('<inertia ixx="3.169093370281154e-05" ixy="0" ixz="0" iyy="0.0009104630623463116" '
           'iyz="0" izz="0.0009104630623463116"/>')


def _package(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    d = tmp_path / "fivebar"
    shutil.copytree(SRC, d)
    text = (d / "robot.urdf").read_text()
    assert old in text, old
    (d / "robot.urdf").write_text(text.replace(old, new, count))
    return d


CASES = [
    # (old text, new text, words the one line must contain)
    ('<mass value="0.17176657833502193"/>', '<mass value="x"/>', ["proximal_1", "'x'"]),
    ('<mass value="0.17176657833502193"/>', '<mass value="nan"/>', ["proximal_1", "mass", "nan"]),
    ('<mass value="0.17176657833502193"/>', '<mass value="-1"/>', ["proximal_1", "negative mass"]),
    ('ixx="3.169093370281154e-05"', 'ixx="inf"', ["proximal_1", "inertia", "inf"]),
    ('<origin xyz="0.125 0 0" rpy="0 0 0"/>', '<origin xyz="0.125 nan 0" rpy="0 0 0"/>',
     ["proximal_1", "inertial", "nan"]),
    ('<origin xyz="0.125 0 0" rpy="0 1.5707963267948966 0"/>\n      <geometry><cylinder '
     'radius="0.015" length="0.25"/></geometry>\n    </collision>',
     '<origin xyz="0.125 0 0" rpy="0 inf 0"/>\n      <geometry><cylinder radius="0.015" '
     'length="0.25"/></geometry>\n    </collision>', ["proximal_1", "collision", "inf"]),
    ('ixx="3.169093370281154e-05"', 'ixx="-3e-05"', ["proximal_1", "positive semi-definite"]),
    ('<axis xyz="0 0 1.0"/>', '<axis xyz="0 0 0"/>', ["mot1", "axis", "zero"]),
    ('<joint name="mot1" type="revolute">', '<joint name="mot1" type="hinge">',
     ["mot1", "hinge", "revolute"]),
    ('<joint name="elbow_1" type="revolute">', '<joint name="mot1" type="revolute">',
     ["mot1", "twice"]),
    ('<link name="distal_1">', '<link name="proximal_1">', ["proximal_1", "twice"]),
    ('<origin xyz="-0.1 0 0" rpy="0 0 2.0943951023931953"/>',
     '<origin xyz="-0.1 0" rpy="0 0 2.0943951023931953"/>', ["mot1", "origin"]),
    ('<origin xyz="-0.1 0 0" rpy="0 0 2.0943951023931953"/>',
     '<origin xyz="-0.1 0 0" rpy="0 nan 2.0943951023931953"/>', ["mot1", "origin", "nan"]),
    # refused by Pinocchio with "The XML stream does not contain a valid URDF model."
    ('<limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" '
     'velocity="10"/>', "", ["mot1", "limit", "effort"]),
    ('<robot name="fivebar">', "<robot>", ["<robot>", "name"]),
    ('<child link="proximal_1"/>', '<child link="ground"/>', ["ground", "mot1", "cycle"]),
    ('<parent link="ground"/>', "<parent/>", ["mot1", "parent"]),
    ('<axis xyz="0 0 1.0"/>', '<axis xyz="0 0"/>', ["mot1", "axis", "3 numbers"]),
]


@pytest.mark.parametrize(("old", "new", "words"), CASES, ids=[c[1][:40] for c in CASES])
def test_bad_urdf_value_is_one_line_naming_the_culprit(tmp_path, capfd, old, new, words):
    d = _package(tmp_path, old, new)
    with pytest.raises(PinflexError) as ei:
        pinflex.load(d)
    msg = str(ei.value)
    assert "\n" not in msg
    assert "robot.urdf" in msg
    for w in words:
        assert w in msg, (w, msg)
    out, err = capfd.readouterr()
    assert err == "" and out == ""  # nothing from Pinocchio's C++ parser


def test_impossible_inertia_is_analysed_with_a_warning(tmp_path, caplog):
    """A tensor breaking the triangle inequality (izz > ixx + iyy) is still positive
    definite: analysed as given, with a warning naming the file and the link (real CAD
    exports carry such tensors on small parts)."""
    d = _package(tmp_path, 'iyy="0.0009104630623463116" iyz="0" izz="0.0009104630623463116"',
                 'iyy="0.0009104630623463116" iyz="0" izz="0.003"')
    with caplog.at_level("WARNING", logger="pinflex"):
        pinflex.load(d)
    msgs = [r.getMessage() for r in caplog.records if "triangle" in r.getMessage()]
    assert len(msgs) == 1 and "proximal_1" in msgs[0] and "robot.urdf" in msgs[0], msgs


def test_slender_rod_inertia_is_accepted(tmp_path):
    """A zero principal moment (a slender rod about its own axis, ixx = 0 as exported by
    many tools) is positive semi-definite and physically possible (0 + I >= I)."""
    d = _package(tmp_path, 'ixx="3.169093370281154e-05"', 'ixx="0"')
    robot = pinflex.load(d)
    assert robot.urdf.links["proximal_1"].inertia[0, 0] == 0.0


def test_pinocchio_refusal_is_captured(tmp_path, capfd):
    """What Pinocchio's C++ parser prints when it refuses a file goes into the one-line
    error, never to file descriptor 2 (called directly on a URDF pinflex would refuse
    first: no robot name)."""
    from pinflex.robot.quiet import build_model

    d = _package(tmp_path, '<robot name="fivebar">', "<robot>")
    with pytest.raises(InputFileError, match="Pinocchio cannot read it") as ei:
        build_model(d / "robot.urdf")
    assert "\n" not in str(ei.value)
    out, err = capfd.readouterr()
    assert err == "" and out == ""


def test_the_facts_read(tmp_path):
    """Regression check of what the reader keeps (values as written in make.py's URDF)."""
    info = read_urdf(SRC / "robot.urdf")
    assert info.name == "fivebar" and info.root == "ground"
    p1 = info.links["proximal_1"]
    assert p1.mass == pytest.approx(0.17176657833502193)
    np.testing.assert_allclose(p1.com, [0.125, 0, 0])
    assert p1.collision is not None and p1.collision[0] == "cylinder"
    assert p1.collisions[0].size == (0.015, 0.25) and p1.visuals[0].kind == "cylinder"
    j = info.joints["mot1"]
    assert (j.type, j.parent, j.child) == ("revolute", "ground", "proximal_1")
    np.testing.assert_allclose(j.axis, [0, 0, 1])
    assert j.lower == pytest.approx(-np.pi) and j.upper == pytest.approx(np.pi)


@pytest.mark.parametrize("xyz", ["0 0 1e300", "0 0 1.7e308", "0 0 3e-200"])
def test_huge_and_tiny_axes_keep_their_direction(tmp_path: Path, xyz: str) -> None:
    """An axis is a direction: "0 0 1e300" is z. Its norm overflowed to inf before, and the
    axis became 0 0 0 with no error (a mutation test's RuntimeWarning); a tiny one is zero."""
    d = _package(tmp_path, '<axis xyz="0 0 1.0"/>', f'<axis xyz="{xyz}"/>')
    if float(xyz.split()[2]) < 1e-12:
        with pytest.raises(PinflexError, match="mot1.*axis.*zero"):
            read_urdf(d / "robot.urdf")
        return
    np.testing.assert_array_equal(read_urdf(d / "robot.urdf").joints["mot1"].axis, [0, 0, 1])


# ---------------------------------------------------------------- meshes stay inside


def _mesh_package(tmp_path: Path, filename: str) -> tuple[Path, Path]:
    """The five-bar with a visual mesh on the tool, and a 'secret' mesh outside it."""
    secret = tmp_path / "outside" / "secret.stl"
    secret.parent.mkdir()
    trimesh.creation.box((0.01, 0.01, 0.01)).export(secret)
    vis = f'<visual><geometry><mesh filename="{filename}"/></geometry></visual>'
    d = tmp_path / "pkg" / "fivebar"
    d.parent.mkdir()
    shutil.copytree(SRC, d)
    text = (d / "robot.urdf").read_text()
    text = re.sub(r'(<link name="tool"\s*>)', rf"\1{vis}", text, count=1)
    (d / "robot.urdf").write_text(text)
    return d, secret


@pytest.mark.parametrize("name", [
    "package://fivebar/../../outside/secret.stl",
    "package://x/../../../outside/secret.stl",
    "../../outside/secret.stl",
    "file://{secret}",
    "{secret}",
])
def test_meshes_outside_the_package_are_skipped_with_a_warning(tmp_path, name, caplog):
    from pinflex.viz.frames import read_visuals

    secret = tmp_path / "outside" / "secret.stl"
    d, secret = _mesh_package(tmp_path, name.format(secret=secret))
    robot = pinflex.load(d)
    g = robot.urdf.links["tool"].visuals[0]
    assert g.mesh is None and g.missing
    vis, warnings = read_visuals(robot.urdf.path, robot.package_dir)
    assert [v.kind for v in vis["tool"]][0] == "line"
    assert any("secret.stl" in w and "tool" in w for w in warnings)
    assert all(v.mesh is None or secret.resolve() != v.mesh for vs in vis.values() for v in vs)


def test_symlink_out_of_the_package_is_refused(tmp_path):
    d, secret = _mesh_package(tmp_path, "package://fivebar/link.stl")
    (d / "link.stl").symlink_to(secret)
    assert pinflex.load(d).urdf.links["tool"].visuals[0].mesh is None


def test_html_page_never_embeds_a_file_outside_the_package(tmp_path):
    """A planted file outside the package never reaches ``pinflex view --html``."""
    if os.environ.get("CI", "").lower() not in ("1", "true", "yes"):
        pytest.importorskip("meshcat")  # CI: a missing meshcat fails, never skips
    from pinflex.viz import page as pages

    secret = tmp_path / "outside" / "secret.stl"
    d, secret = _mesh_package(tmp_path, f"file://{secret}")
    secret.write_text("solid PLANTED_SECRET_MARKER\nendsolid\n")
    robot = pinflex.load(d)
    res = pinflex.modes(robot, n=1)
    import base64

    one = pages.write_html(res, 1, tmp_path / "m.html", robot=robot).read_bytes()
    every = pages.write_modes_html(res, tmp_path / "all.html", robot=robot).read_bytes()
    for page in (one, every):
        assert b"PLANTED_SECRET_MARKER" not in page
        for shift in range(3):  # the marker's bytes at any offset of a base64 stream
            enc = base64.b64encode(b"x" * shift + b"PLANTED_SECRET_MARKER")[4:20]
            assert enc not in page


def test_package_dir_and_ros_package_path(tmp_path, monkeypatch):
    """package://other/... resolves in a package the user names, and only there."""
    d, _ = _mesh_package(tmp_path, "package://tools_pkg/meshes/tool.stl")
    other = tmp_path / "elsewhere" / "tools_pkg" / "meshes"
    other.mkdir(parents=True)
    trimesh.creation.box((0.02, 0.02, 0.02)).export(other / "tool.stl")
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    assert pinflex.load(d).urdf.links["tool"].visuals[0].mesh is None
    r = pinflex.load(d, package_dir=other.parent)
    assert r.urdf.links["tool"].visuals[0].mesh == (other / "tool.stl").resolve()
    r = pinflex.load(d, package_dir=other.parent.parent)  # a directory of packages
    assert r.urdf.links["tool"].visuals[0].mesh == (other / "tool.stl").resolve()
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(other.parent.parent))
    assert pinflex.load(d).urdf.links["tool"].visuals[0].mesh == (other / "tool.stl").resolve()


def test_a_file_that_is_not_a_mesh_is_not_handed_to_trimesh(tmp_path):
    txt = tmp_path / "notes.txt"
    txt.write_text("hello")
    with pytest.raises(InputFileError, match=r"notes\.txt is not a mesh file"):
        load_mesh(txt, "robot.urdf: link 'a'")
    bad = tmp_path / "bad.stl"
    bad.write_bytes(b"\x00\x01garbage" * 3)
    with pytest.raises(InputFileError, match=r"bad\.stl"):
        load_mesh(bad, "robot.urdf: link 'a'")
    from pinflex.viz.frames import mesh_bounds

    assert mesh_bounds(txt) is None


def test_resolve_inside_roots_only(tmp_path):
    root = tmp_path / "pkg"
    (root / "m").mkdir(parents=True)
    (root / "m" / "a.stl").write_text("x")
    roots = package_roots(root)
    urdf = root / "robot.urdf"
    assert resolve_mesh("package://pkg/m/a.stl", urdf, roots).path == (root / "m" / "a.stl")
    assert resolve_mesh("package://anyname/m/a.stl", urdf, roots).path is not None
    assert resolve_mesh("m/a.stl", urdf, roots).path is not None
    assert resolve_mesh("http://host/a.stl", urdf, roots).path is None
    assert resolve_mesh("package://pkg/m/../m/a.stl", urdf, roots).path is None


@pytest.mark.parametrize(("old", "new"), [
    ('<joint name="mot1" type="revolute">', '<joint name="mot1" type="hinge">'),
    ('<link name="distal_1">', '<link name="proximal_1">'),
    ('<axis xyz="0 0 1.0"/>', '<axis xyz="0 0 nan"/>'),
])
def test_cli_bad_urdf_exit_2_one_line(tmp_path, capfd, old, new):
    from pinflex.cli.main import main

    d = _package(tmp_path, old, new)
    assert main(["modes", str(d), "-n", "2"]) == 2
    out, err = capfd.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and "robot.urdf" in err


def test_a_visual_that_is_not_a_mesh_is_drawn_as_a_line(tmp_path):
    from pinflex.viz.frames import read_visuals

    d, _ = _mesh_package(tmp_path, "package://fivebar/robot.yaml")
    vis, warnings = read_visuals(d / "robot.urdf", d)
    assert vis["tool"][0].kind == "line"
    assert any("robot.yaml is not a mesh file" in w for w in warnings)


# ---------------------------------------------------------------- mutations never crash

NUMBER = re.compile(r'(?<==")-?[0-9][0-9.e+-]*(?=[ "])')
BAD = ["0", "-1", "nan", "inf", "-inf", "1e308", "x", "", "1 2"]


def test_mutated_urdf_gives_a_pinflex_error_or_a_robot(tmp_path):
    """Property test (hypothesis): any number of the five-bar's URDF replaced by
    0/-1/nan/inf/1e308/'x'/''/'1 2', or any line deleted or duplicated, gives a
    PinflexError or a loaded robot, never another exception (issue 9's mutation study)."""
    hyp = pytest.importorskip("hypothesis")
    st = hyp.strategies
    text = (SRC / "robot.urdf").read_text()
    spans = [m.span() for m in NUMBER.finditer(text)]
    lines = text.splitlines(keepends=True)
    d = tmp_path / "fivebar"
    shutil.copytree(SRC, d)
    seen = {"ok": 0, "error": 0}

    @hyp.settings(max_examples=60, deadline=None, derandomize=True,
                  suppress_health_check=list(hyp.HealthCheck))
    @hyp.given(st.integers(0, len(spans) - 1), st.sampled_from(BAD),
               st.integers(0, len(lines) - 1), st.sampled_from(["number", "delete", "dup"]))
    def run(k, bad, line, how):
        if how == "number":
            a, b = spans[k]
            mutated = text[:a] + bad + text[b:]
        elif how == "delete":
            mutated = "".join(lines[:line] + lines[line + 1:])
        else:
            mutated = "".join(lines[:line + 1] + lines[line:])
        (d / "robot.urdf").write_text(mutated)
        try:
            pinflex.load(d)
            seen["ok"] += 1
        except PinflexError as exc:
            assert "\n" not in str(exc)
            seen["error"] += 1

    run()
    assert seen["error"] > 0


def test_pose_outside_joint_limits_is_warned(caplog):
    """fivebar's motors are limited to [-pi, pi] in its URDF: mot1 = 4 rad is analysed,
    with a warning naming the joint, its value and the limits; the home pose is silent."""
    import logging

    robot = pinflex.load(SRC)
    with caplog.at_level(logging.WARNING, logger="pinflex"):
        pinflex.solve_pose(robot)
    assert not [r for r in caplog.records if "limits" in r.getMessage()]
    with caplog.at_level(logging.WARNING, logger="pinflex"):
        pinflex.solve_pose(robot, {"mot1": 4.0})
    msgs = [r.getMessage() for r in caplog.records if "limits" in r.getMessage()]
    assert len(msgs) == 1 and "'mot1' at 4 rad" in msgs[0] and "3.14159" in msgs[0]
