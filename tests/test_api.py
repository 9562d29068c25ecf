"""The public API, the CLI's JSON contract, the bundled robots and the examples."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import pinflex
from pinflex.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pinflex", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def test_json_contract() -> None:
    proc = cli("modes", str(ROOT / "robots" / "2prrr"), "--json", "-n", "6")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)  # one JSON object and nothing else on stdout
    assert {"robot", "pose", "formulation", "dofs", "frequencies_hz", "modes",
            "mechanism_modes"} <= set(out)
    assert out["robot"] == "2prrr" and out["pose"] == "home" and out["formulation"] == "exact"
    f = out["frequencies_hz"]
    assert len(f) == 6 and f == sorted(f) and f[0] > 0
    m = out["modes"][0]
    assert m["index"] == 1 and m["frequency_hz"] == f[0]
    assert abs(sum(m["strain_energy"].values()) - 1) < 1e-4
    assert abs(sum(m["kinetic_energy"].values()) - 1) < 1e-4
    # The planar 2-PRRR with both sliders locked keeps 3 rigid-body dof (Grubler,
    # benchmarks.md): reported apart, described on stderr, never as tiny frequencies.
    assert out["mechanism_modes"] == 3
    assert proc.stderr.count("zero-stiffness motion") == 3


def test_table_and_condensed() -> None:
    proc = cli("modes", "2prrr", "--formulation", "condensed", "-n", "3")
    assert proc.returncode == 0, proc.stderr
    assert "condensed" in proc.stdout and "freq [Hz]" in proc.stdout


def test_readme_output_is_what_the_command_prints() -> None:
    """The README's "What it prints" block, stderr lines then stdout, byte for byte."""
    text = (ROOT / "README.md").read_text()
    block = text.split("$ pinflex modes 2prrr -n 4\n", 1)[1].split("```", 1)[0]
    proc = cli("modes", "2prrr", "-n", "4")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr + proc.stdout == block
    assert "of the full mesh as given" in proc.stdout  # the bound is in the table too


def test_robots_listing() -> None:
    proc = cli("robots", cwd=Path("/"))
    assert proc.returncode == 0
    names = proc.stdout.split()
    for name in ("2prrr", "3t1r", "ur5flex"):
        assert name in names
    assert set(names) == set(pinflex.bundled_robots())


@pytest.mark.parametrize("name", pinflex.bundled_robots())
def test_bundled_robot_solves(name: str) -> None:
    robot = pinflex.load(name)
    res = pinflex.modes(robot, n=6)
    assert res.frequencies_hz.size == 6
    assert np.all(np.diff(res.frequencies_hz) >= 0) and res.frequencies_hz[0] > 0
    for d in res.strain_energy + res.kinetic_energy:
        assert abs(sum(d.values()) - 1.0) < 1e-9


def test_condensed_bounds_exact_on_2prrr() -> None:
    # Condensation is a Rayleigh-Ritz restriction of the exact model: every frequency is
    # higher or equal (theory). How close (regression check, pinflex's own numbers): the
    # first 6 with 4 elements per link agree within 2.3e-5 (measured on wt/trust); the
    # bound is 1e-4, was 1 %.
    robot = pinflex.load("2prrr")
    # on the mesh as given (both formulations of the same full mesh)
    ex = pinflex.modes(robot, n=10, formulation="exact", reduce=False)
    co = pinflex.modes(robot, n=10, formulation="condensed", reduce=False)
    assert co.dofs < ex.dofs
    assert np.all(co.frequencies_hz >= ex.frequencies_hz * (1 - 1e-9))
    assert np.all(co.frequencies_hz[:6] <= ex.frequencies_hz[:6] * (1 + 1e-4))


def test_condensed_default_is_the_condensed_full_mesh() -> None:
    """The condensation equations take each link's elastic force at its joint node, which
    a Craig-Bampton link's fixed-interface modes change: with them the 2-PRRR's 6th
    condensed mode came out 186.8 Hz (stated bound 2e-6) where its mesh gives 165.8 Hz.
    With Guyan (reduce=0) the equations are exact but the reduction's bound does not hold
    for them (mode 6: 28 % off, bound 24 %). So condensed analyses the full mesh by
    default and refuses reduce=K. Reference: pinflex's condensed full mesh."""
    robot = pinflex.load("2prrr")
    auto = pinflex.modes(robot, n=10, formulation="condensed")
    full = pinflex.modes(robot, n=10, formulation="condensed", reduce=False)
    np.testing.assert_array_equal(auto.frequencies_hz, full.frequencies_hz)
    assert auto.dofs == full.dofs and np.all(auto.error_estimate == 0.0)
    for k in (0, 4):
        with pytest.raises(ConfigError, match=rf"reduce = {k} with formulation 'condensed'"):
            pinflex.modes(robot, formulation="condensed", reduce=k)
    st = pinflex.stiffness(robot, "platform", formulation="condensed")  # statics: the mesh
    st_full = pinflex.stiffness(robot, "platform", formulation="condensed", reduce=False)
    np.testing.assert_allclose(st.stiffness, st_full.stiffness, rtol=1e-12, atol=1e-6)
    proc = cli("modes", "2prrr", "--formulation", "condensed", "--reduce", "4")
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("pinflex: error: reduce = 4 with formulation "
                                          "'condensed'")


def test_assemble_at_user_configuration() -> None:
    robot = pinflex.load("2prrr")
    pose = pinflex.solve_pose(robot, {"mot1": 0.05, "mot2": -0.02})
    a = pinflex.assemble_at(robot, pose.q)
    assert a.K.shape == a.M.shape == (a.n, a.n)
    assert abs(a.K - a.K.T).max() <= 1e-9 * abs(a.K).max()
    # assemble_at assembles the mesh as given (no band to reduce for)
    res = pinflex.modes(robot, pose={"mot1": 0.05, "mot2": -0.02}, reduce=False)
    assert res.dofs == a.n
    assert pose.gap < 1e-9


def test_mode_shapes_are_mass_normalised() -> None:
    res = pinflex.modes(pinflex.load("2prrr"), n=5)
    a = res.assembly
    G = res.shapes.T @ (a.M @ res.shapes)
    np.testing.assert_allclose(G, np.eye(5), atol=1e-8)
    W = res.shapes.T @ (a.K @ res.shapes)
    np.testing.assert_allclose(np.diag(W), (2 * np.pi * res.frequencies_hz) ** 2, rtol=1e-8)


def test_raw_node_shapes_are_the_raw_nodes_of_each_mode() -> None:
    """The maps' one-product shapes equal :meth:`raw_nodes` mode by mode (to round-off:
    one matrix product against one per mode), without the reduced links' modal rows."""
    res = pinflex.modes(pinflex.load("stewart"), n=6)
    X = res.raw_node_shapes(4)
    assert X.shape == (res.raw_nodes(1).size, 4)
    assert X.shape[0] < res.raw(1).size  # the modal coordinates are left out
    for k in range(4):
        np.testing.assert_allclose(X[:, k], res.raw_nodes(k + 1), rtol=0,
                                   atol=1e-12 * np.abs(X[:, k]).max())
    assert res.raw_node_shapes().shape[1] == 6 and res.raw_node_shapes(99).shape[1] == 6


def test_layout_node_rows_leave_out_the_modal_coordinates_only() -> None:
    """Layout.node_rows (the rows raw_nodes keeps): every raw row but the reduced links'
    internal ones, which sit after each link's 6 rows per node; all rows for a full mesh."""
    robot = pinflex.load("fivebar")
    a = pinflex.modes(robot, n=6).assembly
    lay = a.layout
    internal = sum(b.n_internal for b in a.structure.beams)
    assert internal > 0
    assert lay.node_rows.size == lay.n_raw - internal
    for b in a.structure.beams:
        o = lay.beam_offset[b.name]
        assert lay.beam_size[b.name] == b.size
        assert np.isin(np.arange(o, o + 6 * b.nodes.shape[0]), lay.node_rows).all()
        assert not np.isin(np.arange(o + 6 * b.nodes.shape[0], o + b.size), lay.node_rows).any()
    full = pinflex.modes(robot, n=6, reduce=False).assembly.layout
    np.testing.assert_array_equal(full.node_rows, np.arange(full.n_raw))


def test_wheel_carries_robots(tmp_path: Path) -> None:
    # -v: the build backend's own output, where setuptools' warnings are
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-v", "-w", str(tmp_path), str(ROOT)],
        capture_output=True, text=True, timeout=300,
    )
    if proc.returncode != 0:
        pytest.skip(f"cannot build a wheel here: {proc.stderr.strip()[-200:]}")
    wheel = next(tmp_path.glob("pinflex-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for robot in pinflex.bundled_robots():
        for f in ("robot.urdf", "flex.toml", "README.md"):
            assert f"pinflex/robots/{robot}/{f}" in names
    # a robot folder Python can import but pyproject.toml does not list: "Package would be
    # ignored" (setuptools >= 69), a warning every user building the wheel sees
    assert "BuildBackendWarning" not in proc.stdout + proc.stderr


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_example_runs(script: Path, tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_readme_python_block_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The README's "Python API" example, run as written (from the repository root).
    import re

    block = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert block is not None
    monkeypatch.chdir(ROOT)
    scope: dict[str, object] = {}
    exec(compile(block.group(1), "README.md", "exec"), scope)  # noqa: S102
    assert scope["k"].shape == (6, 6)  # type: ignore[attr-defined]


def test_mechanism_bodies_moving_alike_are_listed_by_name() -> None:
    """The 2-PRRR's first zero-stiffness motion moves its platform, distal links and dummy
    body by the same amount (equal to 1e-16): they are listed by name, not in an order
    left to the last digits of the BLAS, then the proximal links, which move less."""
    res = pinflex.modes(pinflex.load("2prrr"), n=4)
    assert res.mechanisms[0].bodies[:4] == ("distal_1", "distal_2", "dummy_2", "platform")
    assert set(res.mechanisms[0].bodies[4:]) == {"proximal_1", "proximal_2"}


def test_every_entry_point_takes_options_as_a_mapping() -> None:
    """``options={"tolerance": 1e-3, ...}`` means ``Options(tolerance=1e-3, ...)`` wherever
    options are taken (``pinflex.map`` took a mapping, ``modes`` and ``Analyzer`` refused
    one); the shortcuts still apply on top, and a bad mapping is refused naming the key."""
    robot = pinflex.load("fivebar")
    fields = {"tolerance": 1e-3, "elements": 6}
    given = pinflex.Options(**fields)
    expected = pinflex.modes(robot, n=4, options=given)
    for got in (pinflex.modes(robot, n=4, options=fields),
                pinflex.Analyzer(robot, n=4, options=fields).modes(),
                pinflex.Analyzer(robot, n=4, elements=6, tolerance=1e-3).modes()):
        np.testing.assert_array_equal(got.frequencies_hz, expected.frequencies_hz)
        np.testing.assert_array_equal(got.error_estimate, expected.error_estimate)
    assert pinflex.Analyzer(robot, options=fields, elements=8).options == \
        pinflex.Options(tolerance=1e-3, elements=8)
    k = pinflex.stiffness(robot, "distal_1", options={"elements": 6}).stiffness
    np.testing.assert_array_equal(k, pinflex.stiffness(robot, "distal_1", elements=6).stiffness)
    a = pinflex.assemble_at(robot, pinflex.solve_pose(robot).q, options={"elements": 6})
    assert a.n == pinflex.assemble_at(robot, pinflex.solve_pose(robot).q, elements=6).n
    with pytest.raises(ConfigError, match="unknown option 'tolerence'; valid: .*tolerance"):
        pinflex.modes(robot, options={"tolerence": 1e-3})
    with pytest.raises(ConfigError, match="tolerance"):
        pinflex.Analyzer(robot, options={"tolerance": -1.0})
    with pytest.raises(ConfigError, match=r"options = 3 must be a pinflex.Options or a "
                                          r"mapping of its fields \(formulation, beam, "):
        pinflex.modes(robot, options=3)  # type: ignore[arg-type]
