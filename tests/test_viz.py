"""pinflex.viz.scene: mode frames (numerics), HTML page, PNG, meshcat, live server, real browser."""

from __future__ import annotations

import argparse
import logging
import math
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from conftest import THIRD_PARTY, require

import pinflex
from pinflex.errors import ConfigError, MissingExtraError
from pinflex.viz.centreline import hermite_centreline
from pinflex.viz.frames import GAP_FRACTION, mode_frames
from pinflex.viz.objects import meshcat_module
from pinflex.viz.page import RecordingWindow

ROOT = Path(__file__).resolve().parents[1]
FIVEBAR = THIRD_PARTY / "5bar_linkage"  # ../shared, from the repository's location
FIVEBAR_FLEX = """
[materials.alu]
E = 70e9
nu = 0.33
rho = 2700
[defaults]
material = "alu"
elements = 4
[links.rod]
section = { shape = "circle", radius = 0.005 }
[links.rod_2]
section = { shape = "circle", radius = 0.005 }
[links.rod_3]
section = { shape = "circle", radius = 0.005 }
[links.end_rod]
section = { shape = "circle", radius = 0.005 }
ends = ["end_rod", "closedloop1_B"]
"""


@pytest.fixture(scope="module")
def case(tmp_path_factory: pytest.TempPathFactory) -> tuple[pinflex.Robot, pinflex.ModalResult]:
    try:
        robot = pinflex.load(ROOT / "robots" / "2prrr")
    except pinflex.PinflexError:
        if not FIVEBAR.is_dir():
            raise
        flex = tmp_path_factory.mktemp("fivebar") / "flex.toml"
        flex.write_text(FIVEBAR_FLEX)
        robot = pinflex.load(FIVEBAR, flex=flex)
    return robot, pinflex.modes(robot, n=4)


def _gaps(res: pinflex.ModalResult, f) -> float:
    s = res.assembly.structure
    pairs = [(j.parent, j.child) for j in s.joints] + [(c.a, c.b) for c in s.closures]
    return max(
        float(np.linalg.norm(f.moved(a.body, a.point) - f.moved(b.body, b.point), axis=1).max())
        for a, b in pairs)


# ---------------------------------------------------------------- numerics


@pytest.mark.parametrize("amplitude", [None, 0.37])
def test_nodes_move_by_the_mode_vector_times_amplitude(case, amplitude) -> None:
    robot, res = case
    f = mode_frames(res, 1, n_frames=12, amplitude=amplitude, robot=robot)
    assert f.n_frames == 12
    if amplitude is not None:
        assert f.amplitude == amplitude
    np.testing.assert_allclose(f.scale, f.amplitude * np.sin(2 * np.pi * np.arange(12) / 12))
    motions = res.link_motions(1)
    beams = [m for m in motions.values() if m.kind == "beam"]
    assert beams
    for m in beams:
        k = f.beams[m.body].samples
        drawn = f.centrelines[m.body][:, ::k] - m.points[None]
        expect = f.scale[:, None, None] * m.displacements[None, :, :3]
        np.testing.assert_allclose(drawn, expect, atol=1e-12)
        np.testing.assert_allclose(f.rest_centrelines[m.body][::k], m.points, atol=1e-12)
    for m in motions.values():
        if m.kind == "rigid":  # the reference point of a rigid body moves by s * t exactly
            moved = f.moved(m.body, m.points[0])
            np.testing.assert_allclose(moved - m.points[0],
                                       f.scale[:, None] * m.displacements[0, :3][None], atol=1e-12)


def test_hermite_reproduces_a_cubic_bending_line() -> None:
    # A beam along x bent into v(x) = a x^3 + b x^2 (in y) and w(x) = c x^2 (in z): the
    # Euler shape functions reproduce cubics exactly; slopes are rz = v', ry = -w'.
    a, b, c = 0.3, -0.2, 0.15
    x = np.linspace(0.0, 1.2, 4)
    nodes = np.c_[x, np.zeros(4), np.zeros(4)]
    disp = np.zeros((4, 6))
    disp[:, 0] = 0.01 * x  # linear stretch
    disp[:, 1] = a * x**3 + b * x**2
    disp[:, 5] = 3 * a * x**2 + 2 * b * x
    disp[:, 2] = c * x**2
    disp[:, 4] = -2 * c * x
    pts = hermite_centreline(nodes, disp, 1.0, 10)
    xs = np.linspace(0.0, 1.2, 31)
    np.testing.assert_allclose(pts[:, 0], xs * 1.01, atol=1e-12)
    np.testing.assert_allclose(pts[:, 1], a * xs**3 + b * xs**2, atol=1e-12)
    np.testing.assert_allclose(pts[:, 2], c * xs**2, atol=1e-12)


def test_joints_stay_connected_in_every_frame(case) -> None:
    robot, res = case
    for mode in range(1, res.frequencies_hz.size + 1):
        f = mode_frames(res, mode, n_frames=16, robot=robot)
        g = _gaps(res, f)
        # Rigid bodies turn by proper rotations while beam nodes move linearly: any gap is
        # second order, and the default amplitude keeps it below GAP_FRACTION of the size.
        assert g <= 1.05 * GAP_FRACTION * f.size, (mode, g, f.size)
        small = mode_frames(res, mode, n_frames=16, amplitude=f.amplitude / 4, robot=robot)
        assert _gaps(res, small) <= g / 16 * 1.05 + 1e-9, mode
        assert 0.01 * f.size < f.max_displacement < 0.2 * f.size


def test_mode_out_of_range_names_the_count(case) -> None:
    robot, res = case
    n = res.frequencies_hz.size
    with pytest.raises(ConfigError, match=f"modes 1 to {n}"):
        mode_frames(res, n + 1, robot=robot)
    with pytest.raises(ConfigError, match="amplitude"):
        mode_frames(res, 1, amplitude=-1.0, robot=robot)


# ---------------------------------------------------------------- outputs


def test_html_is_self_contained_and_loops(case, tmp_path: Path) -> None:
    import base64

    import umsgpack

    import pinflex.viz as viz
    robot, res = case
    out = viz.write_html(res, 2, tmp_path / "m2.html", robot=robot)
    text = out.read_text()
    title = re.search(r"<title>(.*?)</title>", text)
    assert title and "mode 2" in title.group(1)
    assert f"{res.frequencies_hz[1]:.4g} Hz" in title.group(1)
    urls = set(re.findall(r"(?:https?:)?//[\w.-]+\.\w+/[^\s\"')]*", text))
    assert all("w3.org" in u for u in urls if u.startswith(("http", "//"))), urls
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", text)
    cmds = re.findall(r'^"([A-Za-z0-9+/=]+)",?$', text, flags=re.M)
    last = umsgpack.unpackb(base64.b64decode(cmds[-1]))
    assert last["type"] == "set_animation"
    assert last["options"]["play"] is True and math.isinf(last["options"]["repetitions"])
    paths = {a["path"] for a in last["animations"]}
    assert any("/beams/" in p for p in paths) and any("/links/" in p for p in paths)


def test_png_still(case, tmp_path: Path) -> None:
    import pinflex.viz as viz
    robot, res = case
    out = viz.write_png(res, 1, tmp_path / "m1.png", robot=robot)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_drives_a_pinocchio_meshcat_visualizer(case) -> None:
    import meshcat
    import pinocchio as pin
    import umsgpack
    from pinocchio.visualize import MeshcatVisualizer

    import pinflex.viz as viz
    robot, res = case
    try:
        vm = pin.buildGeomFromUrdf(robot.model, str(robot.urdf.path), pin.GeometryType.VISUAL,
                                   package_dirs=[str(robot.package_dir)])
    except (ValueError, RuntimeError) as exc:
        pytest.skip(f"Pinocchio cannot build the visual model: {exc}")
    v = MeshcatVisualizer(robot.model, vm, vm)
    win = RecordingWindow()
    v.initViewer(viewer=meshcat.Visualizer(window=win))
    v.loadViewerModel()
    viz.animate(res, 1, v, robot=robot)
    cmds = [umsgpack.unpackb(c) for c in win.scene_commands()]
    anim = cmds[-1]
    paths = {a["path"] for a in anim["animations"]}
    flexible = set(res.assembly.structure.beams[i].name
                   for i in range(len(res.assembly.structure.beams)))
    for g in vm.geometryObjects:
        link = robot.model.frames[g.parentFrame].name
        node = "/meshcat/" + v.getViewerNodeName(g, pin.GeometryType.VISUAL)
        if link in flexible:
            assert any(c["type"] == "set_property" and c["path"] == node and c["value"] is False
                       for c in cmds), node
        elif any(link in m.links or link == b for b, m in res.link_motions(1).items()):
            assert node in paths, node


def test_missing_mesh_is_named_and_drawn_as_a_line(case, tmp_path: Path, caplog) -> None:
    import pinflex.viz as viz
    robot, res = case
    text = robot.urdf.path.read_text()
    rigid = next(m for m in res.link_motions(1).values() if m.kind == "rigid")
    link = rigid.links[0]
    extra = ('<visual><geometry><mesh filename="package://nowhere/meshes/gone.stl"/></geometry>'
             '</visual>')
    text = re.sub(rf'(<link name="{link}"\s*>)', rf"\1{extra}", text, count=1)
    d = tmp_path / "robot"
    shutil.copytree(robot.package_dir, d) if robot.package_dir else d.mkdir()
    (d / robot.urdf.path.name).write_text(text)
    r2 = pinflex.load(d / robot.urdf.path.name, closures=robot.closures.source or None,
                      flex=robot.flex.source if robot.flex.source else None)
    res2 = pinflex.modes(r2, n=2)
    with caplog.at_level(logging.WARNING, logger="pinflex"):
        f = mode_frames(res2, 1, robot=r2)
    assert any("gone.stl" in w and link in w for w in f.warnings)
    assert any("gone.stl" in r.getMessage() for r in caplog.records)
    assert any(v.kind == "line" and v.link == link for v in f.visuals)
    assert viz.write_html(res2, 1, tmp_path / "m.html", frames=f).stat().st_size > 100_000


def test_meshcat_missing_says_how_to_install(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "meshcat", None)
    with pytest.raises(MissingExtraError, match=re.escape('pip install "pinflex[viz]"')):
        meshcat_module()


def test_cli_view_writes_files_and_rejects_bad_modes(case, tmp_path: Path, capsys) -> None:
    from pinflex.cli.view import add_view_parser, run_view

    robot, _ = case
    p = argparse.ArgumentParser()
    add_view_parser(p.add_subparsers(dest="command"))
    src = str(robot.package_dir)
    extra = [] if robot.name == "2prrr" else ["--flex", str(robot.flex.source)]
    args = p.parse_args(["view", src, "--mode", "1", "--html", str(tmp_path / "a.html"),
                         "--png", str(tmp_path / "a.png"), *extra])
    assert run_view(args) == 0
    assert (tmp_path / "a.html").is_file() and (tmp_path / "a.png").is_file()
    assert "mode 1" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="numbered from 1"):
        run_view(p.parse_args(["view", src, "--mode", "0", "--png", str(tmp_path / "b.png"),
                               *extra]))


# ---------------------------------------------------------------- live server


def test_live_server_listens_on_localhost_only() -> None:
    import pinflex.viz as viz
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.listen()
        with pytest.raises(ConfigError, match=rf"port {port} .*in use.*--port \d+"):
            viz.serve(port)
    with viz.serve() as srv:
        assert srv.url.startswith("http://127.0.0.1:")
        assert srv.zmq_url.startswith("tcp://127.0.0.1:")
        with urllib.request.urlopen(srv.url, timeout=10) as r:
            assert r.status == 200
        web_port = int(srv.url.split(":")[2].split("/")[0])
        infos = socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)
        others = {str(info[4][0]) for info in infos} - {"127.0.0.1"}
        for ip in others:
            if ip.startswith("127."):
                continue
            with socket.socket() as c:
                c.settimeout(2)
                assert c.connect_ex((ip, web_port)) != 0, f"server reachable on {ip}"
    assert srv.process.poll() is not None


# ---------------------------------------------------------------- a real browser




def _screenshot(page: Path, out: Path, ms: int) -> np.ndarray:
    from PIL import Image

    chromium = require("chromium|chromium-browser", program=True)
    for _ in range(2):  # the recipe sometimes writes no PNG: retry once
        with tempfile.TemporaryDirectory() as profile:
            subprocess.run(
                [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader",
                 f"--virtual-time-budget={ms}", f"--user-data-dir={profile}",
                 f"--screenshot={out}", "--window-size=800,600", page.as_uri()],
                capture_output=True, timeout=60, check=False)
        if out.is_file():
            return np.asarray(Image.open(out).convert("RGB")).astype(float)
    pytest.fail(f"chromium wrote no screenshot of {page}")


def test_page_plays_in_headless_chromium(case, tmp_path: Path) -> None:
    require("chromium|chromium-browser", program=True)  # CI installs it; CI=true: must exist
    import pinflex.viz as viz
    robot, res = case
    page = viz.write_html(res, 1, tmp_path / "m1.html", robot=robot, ghost=False)
    a = _screenshot(page, tmp_path / "a.png", 500)
    b = _screenshot(page, tmp_path / "b.png", 1000)
    for img in (a, b):
        assert img.std() > 20  # not blank
        r, g, bl = img[..., 0], img[..., 1], img[..., 2]
        orange = (r > 180) & (g > 60) & (g < 170) & (bl < 90)  # the bent flexible links
        assert orange.sum() > 500
    diff = np.abs(a - b).sum(axis=2) > 40
    assert diff.sum() > 300, "two moments of the animation look the same"
