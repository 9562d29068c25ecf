"""Pictures a designer reads: bent link geometry, a camera that crops nothing, the all-modes
page in a real browser, PNG grids, a user's Pinocchio viewer left as it was, and the live
viewer stopped by SIGTERM / SIGHUP."""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pinflex
import pinflex.viz as viz
from pinflex.errors import ConfigError
from pinflex.viz.bending import beam_field, link_slices, skin, station_motions, visual_mesh
from pinflex.viz.camera import MARGIN, parse_camera
from pinflex.viz.centreline import hermite_centreline
from pinflex.viz.frames import mode_frames
from pinflex.viz.live import port_free
from pinflex.viz.scene import camera_for, drawn_points

ROOT = Path(__file__).resolve().parents[1]
CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def prrr() -> tuple[pinflex.Robot, pinflex.ModalResult]:
    robot = pinflex.load("2prrr")
    return robot, pinflex.modes(robot, n=4)


@pytest.fixture(scope="module")
def t3r1() -> tuple[pinflex.Robot, pinflex.ModalResult]:
    robot = pinflex.load("3t1r")
    return robot, pinflex.modes(robot, n=3)


# ---------------------------------------------------------------- bent geometry


def _cubic_beam() -> tuple[np.ndarray, np.ndarray, tuple[float, ...]]:
    # A beam along x bent into v(x) = a x^3 + b x^2 (y), w(x) = c x^2 (z), twisted by
    # phi(x) = k x, stretched by 0.01 x; nodal slopes rz = v', ry = -w', rx = phi.
    a, b, c, k = 0.3, -0.2, 0.15, 0.4
    x = np.linspace(0.0, 1.2, 4)
    nodes = np.c_[x, np.zeros(4), np.zeros(4)]
    disp = np.zeros((4, 6))
    disp[:, 0] = 0.01 * x
    disp[:, 1] = a * x**3 + b * x**2
    disp[:, 5] = 3 * a * x**2 + 2 * b * x
    disp[:, 2] = c * x**2
    disp[:, 4] = -2 * c * x
    disp[:, 3] = k * x
    return nodes, disp, (a, b, c, k)


def test_beam_field_is_the_exact_cubic_and_its_section_rotation() -> None:
    # Euler-Bernoulli kinematics: the section turns by (phi, -w', v'); the cubic Hermite
    # shape functions reproduce a cubic field exactly, the twist is linear: exact values.
    nodes, disp, (a, b, c, k) = _cubic_beam()
    xs = np.linspace(0.0, 1.2, 37)
    u = beam_field(nodes, disp, xs)
    np.testing.assert_allclose(u[:, 0], 0.01 * xs, atol=1e-12)
    np.testing.assert_allclose(u[:, 1], a * xs**3 + b * xs**2, atol=1e-12)
    np.testing.assert_allclose(u[:, 2], c * xs**2, atol=1e-12)
    np.testing.assert_allclose(u[:, 3], k * xs, atol=1e-12)
    np.testing.assert_allclose(u[:, 4], -2 * c * xs, atol=1e-12)
    np.testing.assert_allclose(u[:, 5], 3 * a * xs**2 + 2 * b * xs, atol=1e-12)
    # on the axis the drawn geometry is the drawn centreline
    line = hermite_centreline(nodes, disp, 0.7, 12)
    on_axis = np.c_[np.linspace(0, 1.2, 37), np.zeros(37), np.zeros(37)]
    np.testing.assert_allclose(skin(nodes, disp, on_axis, 0.7), line, atol=1e-12)


def test_skinned_vertices_turn_with_the_section() -> None:
    # A point offset d from the axis at x is drawn at c0 + s u(x) + exp(s theta(x)) d,
    # theta from the closed form above (Rodrigues' rotation via pin.exp3).
    nodes, disp, (a, b, c, k) = _cubic_beam()
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 1.2, 50)
    d = np.c_[np.zeros(50), rng.uniform(-0.05, 0.05, (50, 2))]
    P = np.c_[x, np.zeros(50), np.zeros(50)] + d
    s = 0.8
    got = skin(nodes, disp, P, s)
    for i in range(50):
        xi = x[i]
        u = np.array([0.01 * xi, a * xi**3 + b * xi**2, c * xi**2])
        th = np.array([k * xi, -2 * c * xi, 3 * a * xi**2 + 2 * b * xi])
        want = np.array([xi, 0, 0]) + s * u + pin.exp3(s * th) @ d[i]
        np.testing.assert_allclose(got[i], want, atol=1e-12)


def test_mesh_slices_of_a_robot_link_follow_the_beam(prrr) -> None:
    robot, res = prrr
    f = mode_frames(res, 2, n_frames=8, robot=robot)
    slices = link_slices(f)
    assert set(slices) == {b.name for b in res.assembly.structure.beams}
    k = int(np.argmax(f.scale))
    for link, pieces in slices.items():
        nodes, disp = f.beam_node_points(link), f.beam_disp[link]
        e = (nodes[-1] - nodes[0]) / np.linalg.norm(nodes[-1] - nodes[0])
        # the pieces together are the whole URDF cylinder (same surface area)
        mesh = visual_mesh(f.beam_visuals[link][0])
        area = sum(float(np.sum(np.linalg.norm(np.cross(
            sl.vertices[sl.faces[:, 1]] - sl.vertices[sl.faces[:, 0]],
            sl.vertices[sl.faces[:, 2]] - sl.vertices[sl.faces[:, 0]]), axis=1)) / 2)
            for sl, _ in pieces)
        assert area == pytest.approx(mesh.area, rel=1e-9)
        for sl, T in pieces:
            # exactly: on its station plane a slice moves as the skinned geometry does
            c0 = nodes[0] + sl.station * e
            probe = c0 + 0.02 * np.cross(e, [0.0, 0.0, 1.0])
            moved = T[k, :3, :3] @ probe + T[k, :3, 3]
            np.testing.assert_allclose(moved, skin(nodes, disp, probe[None], f.scale[k])[0],
                                       atol=1e-12)
            np.testing.assert_allclose(station_motions(nodes, disp, sl.station, f.scale), T)
            # every vertex: within what a rigid slice of half-length h can differ from the
            # bent field (second order in h: h |theta| change across the slice, bounded
            # by the largest nodal rotation change per element times the slice share)
            xs = (sl.vertices - nodes[0]) @ e
            h = float(np.max(np.abs(xs - sl.station)))
            V = sl.vertices @ T[k, :3, :3].T + T[k, :3, 3]
            W = skin(nodes, disp, sl.vertices, f.scale[k])
            r = float(np.max(np.linalg.norm(np.cross(sl.vertices - nodes[0], e), axis=1)))
            dth = float(np.max(np.linalg.norm(np.diff(disp[:, 3:], axis=0), axis=1)))
            bound = f.scale[k] * (h + r) * dth * 2.0
            assert float(np.max(np.linalg.norm(V - W, axis=1))) <= bound + 1e-12


# ---------------------------------------------------------------- camera


def _all_geometry(f) -> np.ndarray:
    """Every vertex drawn, every frame (meshes of rigid visuals, slices), (n, k, 3)."""
    out = []
    for v in f.visuals:
        m = visual_mesh(v)
        if m is None:
            continue
        T = f.link_placements[v.link]
        out.append(np.einsum("fij,kj->fki", T[:, :3, :3], m.vertices) + T[:, None, :3, 3])
    for pieces in link_slices(f).values():
        for sl, T in pieces:
            out.append(np.einsum("fij,kj->fki", T[:, :3, :3], sl.vertices) + T[:, None, :3, 3])
    return np.concatenate(out, axis=1)


@pytest.mark.parametrize("camera", [None, "iso", "front", "top", "30,20"])
def test_camera_sees_every_vertex_of_every_frame(prrr, t3r1, camera) -> None:
    for robot, res in (prrr, t3r1):
        for mode in (1, 2):
            f = mode_frames(res, mode, n_frames=12, robot=robot)
            cam = camera_for(f, camera)
            P = _all_geometry(f).reshape(-1, 3)
            uv = cam.project(P)
            depth = -((P - cam.position) @ cam.direction)
            assert depth.min() > 0
            assert np.abs(uv).max() <= MARGIN + 1e-9, (robot.name, mode, camera)
            # and the framing is tight: the extreme point sits near the margin
            assert np.abs(uv).max() > 0.5 * MARGIN
            # the bound used is no smaller than the geometry
            D = drawn_points(f).reshape(-1, 3)
            assert np.all(P.min(0) >= D.min(0) - 1e-9) and np.all(P.max(0) <= D.max(0) + 1e-9)


def test_default_view_is_oblique_to_a_planar_robot(prrr) -> None:
    robot, res = prrr
    for mode in (1, 4):
        f = mode_frames(res, mode, robot=robot)
        d = camera_for(f).direction
        # the 2-PRRR lies in z = const: neither edge-on (sees the plane) nor straight down
        angle = np.degrees(np.arcsin(abs(d[2])))
        assert 20.0 < angle < 80.0, (mode, angle)


def test_bad_camera_names_the_choices() -> None:
    assert parse_camera("iso") == (-50.0, 30.0)
    assert parse_camera("auto") is None
    with pytest.raises(ConfigError, match="iso, front, top, side"):
        parse_camera("diagonal")
    with pytest.raises(ConfigError, match="elevation"):
        parse_camera("10,120")


# ---------------------------------------------------------------- pages and pictures


def _chromium(args: list[str], timeout: float = 90) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", "--enable-unsafe-swiftshader", f"--user-data-dir={profile}",
             *args], capture_output=True, text=True, timeout=timeout, check=False)


def _shot(url: str, out: Path) -> np.ndarray:
    from PIL import Image

    for _ in range(2):
        _chromium(["--virtual-time-budget=600", f"--screenshot={out}", "--window-size=900,600",
                   url])
        if out.is_file():
            return np.asarray(Image.open(out).convert("RGB")).astype(float)
    pytest.fail(f"chromium wrote no screenshot of {url}")


@pytest.mark.skipif(CHROMIUM is None and not CI, reason="chromium is not installed")
def test_all_modes_page_in_headless_chromium(prrr, tmp_path: Path) -> None:
    robot, res = prrr
    page = viz.write_modes_html(res, tmp_path / "modes.html", [1, 2, 3])
    text = page.read_text()
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", text)  # self-contained
    for k in (1, 2, 3):  # the list: every mode, its frequency, where the energy is
        assert f'href="#mode={k}"' in text
        assert f"{res.frequencies_hz[k - 1]:.4g} Hz" in text
    top = max(res.strain_energy[1].items(), key=lambda kv: kv[1])[0]
    assert top in text
    imgs = {}
    for k in (1, 2):
        url = page.as_uri() + f"#mode={k}"
        dom = _chromium(["--virtual-time-budget=600", "--dump-dom", url]).stdout
        title = re.search(r"<title>(.*?)</title>", dom)
        assert title, dom[:300]
        assert title.group(1) == f"2prrr: mode {k}, {res.frequencies_hz[k - 1]:.4g} Hz"
        assert f'id="mode-{k}" href="#mode={k}" class="shown"' in dom or \
            re.search(rf'id="mode-{k}"[^>]*class="shown"', dom)
        imgs[k] = _shot(url, tmp_path / f"m{k}.png")
        assert imgs[k][:, 300:].std() > 20  # the viewer pane is not blank
    diff = np.abs(imgs[1] - imgs[2]).sum(axis=2)[:, 300:] > 40
    assert diff.sum() > 2000, "#mode=1 and #mode=2 show the same picture"


def test_all_modes_page_stores_shared_geometry_once(prrr, tmp_path: Path) -> None:
    robot, res = prrr
    one = viz.write_modes_html(res, tmp_path / "one.html", [1]).stat().st_size
    three = viz.write_modes_html(res, tmp_path / "three.html", [1, 2, 3]).stat().st_size
    # the geometry (and the 1 MB viewer) once; each more mode adds its animation only
    assert three < 1.6 * one, (one, three)


def test_colour_by_displacement(prrr, tmp_path: Path) -> None:
    from pinflex.viz.scene import displacement_colours

    robot, res = prrr
    f = mode_frames(res, 1, robot=robot)
    cols = displacement_colours(f, link_slices(f))
    # mode 1 moves the platform most (95 % of kinetic energy) and the ground not at all
    assert cols["ground_0"][:3] == pytest.approx((0.17, 0.33, 0.78))
    assert cols["platform_0"][0] > 0.8 and cols["platform_0"][2] < 0.3
    viz.write_html(res, 1, tmp_path / "c.html", colour="displacement")
    with pytest.raises(ConfigError, match="urdf, displacement"):
        viz.write_html(res, 1, tmp_path / "d.html", colour="rainbow")


def test_png_grid_and_title_clear_of_the_axes(prrr, tmp_path: Path) -> None:
    from PIL import Image

    robot, res = prrr
    one = viz.write_png(res, 1, tmp_path / "one.png")
    grid = viz.write_png(res, [1, 2, 3, 4], tmp_path / "grid.png")
    a = np.asarray(Image.open(one).convert("L")).astype(float)
    g = np.asarray(Image.open(grid).convert("L")).astype(float)
    assert g.shape[1] > 1.3 * a.shape[1]  # 3 columns of panels
    # the title's two lines at the top, then a band of at least 8 blank rows before
    # anything of the axes (tick labels included): nothing overlaps the title
    for img in (a, g):
        rows = (img < 200).sum(axis=1)
        first = int(np.argmax(rows > 0))
        blank = [i for i in range(first, img.shape[0] - 8) if not rows[i:i + 8].any()]
        assert blank and blank[0] - first < 60, (blank[:1], first)
        assert rows[blank[0] + 8:].any()  # and the drawing follows


def test_cli_page_grid_and_options(prrr, tmp_path: Path, capsys) -> None:
    import argparse

    from pinflex.cli.view import add_view_parser, run_view

    p = argparse.ArgumentParser()
    add_view_parser(p.add_subparsers(dest="command"))
    args = p.parse_args(["view", "2prrr", "--html", str(tmp_path / "all.html"), "-n", "3",
                         "--png", str(tmp_path / "g.png"), "--camera", "iso",
                         "--color", "displacement"])
    assert run_view(args) == 0
    out = capsys.readouterr().out
    assert "modes 1 to 3 on one page" in out and "modes 1, 2, 3" in out
    assert (tmp_path / "all.html").stat().st_size > 100_000
    with pytest.raises(ConfigError, match="--camera"):
        run_view(p.parse_args(["view", "2prrr", "--png", str(tmp_path / "x.png"),
                               "--camera", "sideways"]))
    with pytest.raises(ConfigError, match="--modes"):
        run_view(p.parse_args(["view", "2prrr", "--png", str(tmp_path / "x.png"),
                               "--modes", "1,x"]))


# ---------------------------------------------------------------- a user's Pinocchio viewer


def test_a_users_pinocchio_viewer_is_left_as_it_was(prrr) -> None:
    import meshcat
    import umsgpack
    from pinocchio.visualize import MeshcatVisualizer

    from pinflex.viz.page import RecordingWindow

    robot, res = prrr
    vm = pin.buildGeomFromUrdf(robot.model, str(robot.urdf.path), pin.GeometryType.VISUAL,
                               package_dirs=[str(robot.package_dir)])
    v = MeshcatVisualizer(robot.model, vm, vm)
    win = RecordingWindow()
    v.initViewer(viewer=meshcat.Visualizer(window=win))
    v.loadViewerModel()
    before = set(win._cmds)
    anim = viz.animate(res, 1, v)  # no robot=: the result's own robot or the bundled one
    cmds = [umsgpack.unpackb(c) for c in win.scene_commands()]
    touched = {c["path"] for c in cmds if c["type"] != "set_animation"}
    # the user's camera, grid, axes and background are not touched; pinflex draws under
    # /pinflex and only moves or hides the user's own robot geometry
    assert not any(p.startswith(("/Cameras", "/Grid", "/Axes", "/Background")) for p in touched)
    assert not any(c[1] == "/meshcat" for c in set(win._cmds) - before)
    root = "/meshcat/" + v.viewerRootNodeName
    assert all(p.startswith(("/meshcat/pinflex", root)) for p in touched), touched
    assert anim.hidden
    with anim:
        pass  # leaving the block clears the mode
    cmds = {(c["type"], c["path"], str(c.get("property", ""))): c
            for c in (umsgpack.unpackb(b) for b in win.scene_commands())}
    assert not any(k[1].startswith("/meshcat/pinflex") for k in cmds)
    for path in anim.hidden:
        assert cmds[("set_property", "/meshcat/" + path, "visible")]["value"] is True


# ---------------------------------------------------------------- the live viewer and signals


def _children(pid: int) -> list[int]:
    out = []
    for t in Path(f"/proc/{pid}/task").iterdir():
        text = (t / "children").read_text().split()
        out += [int(x) for x in text]
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.split(")")[-1].split()[0] != "Z"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_live(port: int) -> tuple[subprocess.Popen[str], int]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "pinflex", "view", "2prrr", "--port",
                             str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    assert proc.stdout is not None
    t0 = time.monotonic()
    line = ""
    while "open http://127.0.0.1:" not in line:
        line = proc.stdout.readline()
        if proc.poll() is not None or time.monotonic() - t0 > 120:
            proc.kill()
            pytest.fail(f"the live viewer did not start: {proc.stderr.read()[-500:]}")
    kids = _children(proc.pid)
    assert len(kids) == 1 and not port_free(port)
    return proc, kids[0]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_live_viewer_stops_its_server_on_sigterm_and_sighup(sig) -> None:
    port = _free_port()
    proc, server = _start_live(port)
    proc.send_signal(sig)
    assert proc.wait(30) == 0  # as after Ctrl-C
    t0 = time.monotonic()
    while _alive(server) and time.monotonic() - t0 < 10:
        time.sleep(0.1)
    assert not _alive(server), "the meshcat server outlived its viewer"
    assert port_free(port), f"port {port} still held"


def test_server_stops_when_its_viewer_is_killed() -> None:
    # SIGKILL cannot be caught: the server watches its viewer and stops within a second
    port = _free_port()
    proc, server = _start_live(port)
    proc.kill()
    proc.wait(10)
    t0 = time.monotonic()
    while _alive(server) and time.monotonic() - t0 < 10:
        time.sleep(0.1)
    assert not _alive(server)
    assert port_free(port)


def test_drawing_needs_no_robot_when_the_result_keeps_it(prrr) -> None:
    import dataclasses

    robot, res = prrr
    orphan = dataclasses.replace(res, robot="not_a_bundled_robot", robot_object=None)
    with pytest.raises(ConfigError, match="robot=pinflex.load"):
        mode_frames(orphan, 1)
    # the attribute the result keeps its Robot in (issue 10; read with getattr)
    kept = dataclasses.replace(res, robot="not_a_bundled_robot")
    object.__setattr__(kept, "robot_object", robot)
    f = mode_frames(kept, 1)
    ref = mode_frames(res, 1, robot=robot)
    np.testing.assert_allclose(f.centrelines["distal_1"], ref.centrelines["distal_1"])


def test_a_flexible_link_without_visuals_is_drawn_as_a_tube(prrr) -> None:
    import dataclasses

    import meshcat
    import umsgpack

    from pinflex.viz.page import RecordingWindow

    robot, res = prrr
    f = dataclasses.replace(mode_frames(res, 1, robot=robot), beam_visuals={},
                            beam_visual_rest={})
    win = RecordingWindow()
    viz.animate(res, 1, meshcat.Visualizer(window=win), frames=f)
    anim = umsgpack.unpackb(win.scene_commands()[-1])
    paths = {a["path"] for a in anim["animations"]}
    for b in res.assembly.structure.beams:  # one tube segment per centreline sample
        tubes = {p for p in paths if f"/beams/{b.name}/tube/" in p}
        assert len(tubes) == f.centrelines[b.name].shape[1] - 1
    # and the camera bound widens the centreline by the section's radius
    P = drawn_points(f)
    c = np.concatenate(list(f.centrelines.values()), axis=1)
    r = max(max(bd.dims) for bd in f.beams.values())
    for ax in range(3):
        assert P[..., ax].max() >= c[..., ax].max() + r - 1e-12
        assert P[..., ax].min() <= c[..., ax].min() - r + 1e-12
