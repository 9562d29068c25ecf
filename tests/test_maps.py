"""Frequency maps over grids of poses: pinflex.maps (mapping, grid, tracking), the CLI."""

from __future__ import annotations

import csv
import importlib.util
import io
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

import pinflex
import pinflex.maps.mapping as maps
import pinflex.maps.run as run_module
from pinflex.cli.map import main as map_main
from pinflex.errors import PinflexError
from pinflex.maps.grid import parse_grid
from pinflex.maps.mapping import Evaluator, Outcome
from pinflex.maps.progress import Progress
from pinflex.maps.tracking import ModeTracker, mac_matrix

_REAL_CHUNK = Evaluator.chunk
GRID = {"mot1": np.linspace(-0.2, 0.2, 3), "mot2": np.linspace(-0.2, 0.2, 4)}


@pytest.fixture(scope="module")
def robot() -> pinflex.Robot:
    return pinflex.load("2prrr")


@pytest.fixture(scope="module")
def full(robot: pinflex.Robot) -> maps.MapResult:
    return maps.map(robot, grid=GRID, n=4)


class Counter:
    """Counts the poses a map analyses (and can interrupt it after some of them).

    A map analyses its poses in chunks (:meth:`Evaluator.chunk`) and writes each chunk's
    poses when it is done; here a chunk is one pose, so that an interruption falls between
    two poses written.
    """

    def __init__(self, monkeypatch: pytest.MonkeyPatch, stop_after: int | None = None) -> None:
        self.flats: list[int] = []
        real = _REAL_CHUNK
        monkeypatch.setattr(run_module, "INPROCESS_CHUNK", 1)

        def chunk(ev: Evaluator, flats: list[int]) -> list[Outcome]:
            out = []
            for flat in flats:
                if stop_after is not None and len(self.flats) == stop_after:
                    raise KeyboardInterrupt
                self.flats.append(flat)
                out += real(ev, [flat])
            return out

        monkeypatch.setattr(Evaluator, "chunk", chunk)


# ----------------------------------------------------------------------------- grids


def test_parse_grid() -> None:
    g = parse_grid("mot1=-0.2:0.2:5, mot2=0.1")
    assert list(g) == ["mot1", "mot2"]
    np.testing.assert_allclose(g["mot1"], [-0.2, -0.1, 0.0, 0.1, 0.2])
    np.testing.assert_allclose(g["mot2"], [0.1])


@pytest.mark.parametrize("text, words", [
    ("", "empty"),
    ("mot1=0.2:-0.2:5", "reversed"),
    ("mot1=0:1:0", "count 0"),
    ("mot1=0:1:-3", "count -3"),
    ("mot1=0:0:4", "empty but count is 4"),
    ("mot1=0:1:2.5", "not a whole number"),
    ("mot1=a:1:3", "'a' is not a number"),
    ("mot1=0:1", "not start:stop:count"),
    ("mot1", "not NAME=start:stop:count"),
    ("mot1=0:1:3,,mot2=0", "empty item"),
    ("mot1=0:1:3,mot1=0:1:3", "given twice"),
])
def test_parse_grid_bad(text: str, words: str) -> None:
    with pytest.raises(PinflexError, match=words) as exc:
        parse_grid(text)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("kwargs, words", [
    ({"grid": {"hip_1": [0.0]}}, "'hip_1' is not an actuated joint .valid: mot1, mot2"),
    ({"grid": {"mot1": []}}, "no values"),
    ({"grid": {"mot1": [0.2, 0.1]}}, "reversed"),
    ({"grid": {}}, "empty"),
    ({"platform": {"x": [0.0]}}, "needs frame"),
    ({"platform": {"x": [0.0]}, "frame": "nowhere"}, "frame 'nowhere' is not in"),
    ({"platform": {"q": [0.0]}, "frame": "platform"}, "'q' is not a platform axis"),
    ({"grid": {"mot1": [0.0]}, "n": 0}, "n = 0"),
    ({"grid": {"mot1": [0.0]}, "stiffness_frame": "platform", "stiffness_entry": "kk"},
     "stiffness entry 'kk'"),
    ({"grid": {"mot1": [0.0]}, "stiffness_frame": "nowhere"}, "frame 'nowhere'"),
    ({"grid": {"mot1": [0.0]}, "out": "map.txt"}, "must be .csv or .npz"),
    ({"grid": {"mot1": [0.0]}, "pose": "nope"}, "pose 'nope' is not in"),
    ({}, "either grid"),
])
def test_map_bad_input(robot: pinflex.Robot, kwargs: dict, words: str) -> None:
    with pytest.raises(PinflexError, match=words) as exc:
        maps.map(robot, **kwargs)
    assert "\n" not in str(exc.value)


# ----------------------------------------------------------------------------- maps


def test_shapes_and_values(robot: pinflex.Robot, full: maps.MapResult) -> None:
    assert full.shape == (3, 4)
    assert full.axes == ("mot1", "mot2") and full.units == ("m", "m")
    assert full.frequencies_hz.shape == (3, 4, 4) and full.tracked_hz.shape == (3, 4, 4)
    assert full.mechanisms.shape == (3, 4) and full.mechanisms.dtype.kind == "i"
    assert full.ok.all() and not full.errors and full.stiffness is None
    assert np.all(np.diff(full.frequencies_hz, axis=-1) >= 0)
    # the same numbers as one pinflex.modes call per pose, tracked = a permutation of sorted
    i, j = 2, 1
    res = pinflex.modes(robot, pose={"mot1": GRID["mot1"][i], "mot2": GRID["mot2"][j]}, n=4)
    np.testing.assert_allclose(full.frequencies_hz[i, j], res.frequencies_hz, rtol=1e-12)
    assert full.mechanisms[i, j] == len(res.mechanisms)
    np.testing.assert_allclose(np.sort(full.tracked_hz, axis=-1), full.frequencies_hz)
    assert full.error_estimate.shape == (3, 4, 4)
    np.testing.assert_array_equal(full.error_estimate[i, j], res.error_estimate)
    idx, pose, f1 = full.best()
    assert f1 == np.nanmax(full.frequencies_hz[..., 0]) and pose == full.pose_at(idx)
    d = full.to_dict()
    json.dumps(d)
    assert d["poses"] == 12 and d["ok"] == 12 and d["best"]["f1_hz"] == f1


def test_each_pose_states_its_error_bound_against_the_full_mesh() -> None:
    """A map of a five-bar meshed as a user meshes it (20 elements per link, the issue's
    case): every frequency of the default (reduced) map is within the bound its pose states
    of the same map on the full mesh, and the bounds are below the default tolerance 1e-4;
    the full mesh states 0."""
    robot = pinflex.load("fivebar")
    grid = {"mot1": [-0.15, 0.0, 0.15], "mot2": [-0.1, 0.12]}
    auto = maps.map(robot, grid=grid, n=6, track=False, options={"elements": 20})
    mesh = maps.map(robot, grid=grid, n=6, track=False,
                    options={"elements": 20, "reduce": False})
    assert auto.ok.all() and mesh.ok.all()
    e = auto.error_estimate
    assert e.shape == (3, 2, 6) and np.all(e > 0) and np.all(e <= 1e-4)
    assert np.all(np.abs(auto.frequencies_hz / mesh.frequencies_hz - 1) <= e)
    assert np.all(mesh.error_estimate == 0)
    assert auto.to_dict()["error_estimate_max"] == float(e.max())


def test_options_mapping_keeps_its_formulation(robot: pinflex.Robot) -> None:
    """options={"formulation": "condensed"} was overwritten by the formulation shortcut's
    default None: the map ran the exact formulation, silently. Reference: the same pose by
    pinflex.modes with the condensed formulation (the full mesh: bound 0)."""
    grid = {"mot1": [0.0, 0.1]}
    by_options = maps.map(robot, grid=grid, n=4, track=False,
                          options={"formulation": "condensed"})
    by_shortcut = maps.map(robot, grid=grid, n=4, track=False, formulation="condensed")
    assert by_options.options.formulation == "condensed"
    np.testing.assert_array_equal(by_options.frequencies_hz, by_shortcut.frequencies_hz)
    ref = pinflex.modes(robot, pose={"mot1": 0.1}, n=4, formulation="condensed")
    np.testing.assert_allclose(by_options.frequencies_hz[1], ref.frequencies_hz, rtol=1e-12)
    assert np.all(by_options.error_estimate == 0)



def test_option_shortcuts_as_in_modes(robot: pinflex.Robot) -> None:
    """pinflex.map takes the option keywords pinflex.modes takes (the spec's "options
    shared by every entry point": ``reduce=False`` and the others); before, it raised a
    TypeError on ``reduce=False``. Reference: the same map with those fields in
    ``options`` (the same bits), and pinflex.modes at one of its poses."""
    grid = {"mot1": [0.0, 0.1]}
    fields = {"elements": 6, "reduce": False, "lumped": True, "beam": "timoshenko",
              "stiffness": {"mot2": 1e6}}
    by_keywords = maps.map(robot, grid=grid, n=4, track=False, **fields)
    by_options = maps.map(robot, grid=grid, n=4, track=False, options=fields)
    assert by_keywords.options == by_options.options
    np.testing.assert_array_equal(by_keywords.frequencies_hz, by_options.frequencies_hz)
    ref = pinflex.modes(robot, pose={"mot1": 0.1}, n=4, **fields)
    np.testing.assert_array_equal(by_keywords.frequencies_hz[1], ref.frequencies_hz)
    assert np.all(by_keywords.error_estimate == 0)  # the full mesh states 0
    # a shortcut goes on top of options, as in pinflex.modes
    loose = maps.map(robot, grid=grid, n=4, track=False, options={"tolerance": 1e-6},
                     tolerance=1e-3)
    assert loose.options.tolerance == 1e-3
    with pytest.raises(pinflex.PinflexError, match="reduce"):
        maps.map(robot, grid=grid, n=4, reduce=-1)

def test_pose_by_name_or_dict_for_other_joints(robot: pinflex.Robot) -> None:
    a = maps.map(robot, grid={"mot1": [0.0, 0.1]}, n=3, pose="home")
    b = maps.map(robot, grid={"mot1": [0.0, 0.1]}, n=3, pose={"mot2": 0.15})
    ref = pinflex.modes(robot, pose={"mot1": 0.1, "mot2": 0.15}, n=3)
    np.testing.assert_allclose(b.frequencies_hz[1], ref.frequencies_hz, rtol=1e-12)
    assert not np.allclose(a.frequencies_hz[1], b.frequencies_hz[1])


def test_failed_poses_are_recorded(robot: pinflex.Robot, tmp_path: Path) -> None:
    out = tmp_path / "m.csv"
    res = maps.map(robot, platform={"x": [-0.2, 0.2], "y": [1.2, 3.0]}, frame="platform",
                   n=3, out=out)
    assert res.ok.tolist() == [[True, False], [True, False]]
    assert set(res.errors) == {(0, 1), (1, 1)}
    assert "cannot be reached" in res.errors[(0, 1)]
    assert np.isnan(res.frequencies_hz[0, 1]).all() and res.mechanisms[0, 1] == -1
    rows = list(csv.DictReader(io.StringIO(out.read_text().partition("\n")[2])))
    assert [r["status"] for r in rows] == ["ok", "failed", "ok", "failed"]
    assert "cannot be reached" in rows[1]["reason"] and rows[1]["f1_hz"] == ""


def test_unreachable_everywhere(robot: pinflex.Robot) -> None:
    with pytest.raises(PinflexError, match="frame 'platform': the robot reaches no pose"):
        maps.map(robot, platform={"y": [5.0, 6.0]}, frame="platform", n=3)


def test_stiffness_entry(robot: pinflex.Robot) -> None:
    if not hasattr(pinflex, "stiffness"):
        pytest.skip("pinflex.core.solvers.statics not available")
    res = maps.map(robot, grid={"mot1": [0.0]}, n=2, stiffness_frame="platform",
                   stiffness_entry="z")
    st = pinflex.stiffness(robot, "platform", pose={"mot1": 0.0})
    assert res.stiffness is not None
    np.testing.assert_allclose(res.stiffness[0], st.stiffness[2, 2], rtol=1e-9)


# ----------------------------------------------------------------------------- output, resume


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_resume_after_interruption(robot: pinflex.Robot, full: maps.MapResult, tmp_path: Path,
                                   monkeypatch: pytest.MonkeyPatch, suffix: str) -> None:
    out = tmp_path / f"map{suffix}"
    Counter(monkeypatch, stop_after=5)
    with pytest.raises(KeyboardInterrupt):
        maps.map(robot, grid=GRID, n=4, out=out)
    assert out.exists()
    c = Counter(monkeypatch)
    res = maps.map(robot, grid=GRID, n=4, out=out)
    assert c.flats == list(range(5, 12))  # only the missing poses
    assert res.computed == 7
    # the same bits as the map made at once: the poses computed before the interruption are
    # read back exactly (CSV and npz), and the others computed as they were
    np.testing.assert_array_equal(res.frequencies_hz, full.frequencies_hz)
    np.testing.assert_array_equal(res.tracked_hz, full.tracked_hz)
    np.testing.assert_array_equal(res.mechanisms, full.mechanisms)
    c = Counter(monkeypatch)
    again = maps.map(robot, grid=GRID, n=4, out=out)  # complete: nothing to compute
    assert c.flats == [] and again.computed == 0
    np.testing.assert_array_equal(again.tracked_hz, full.tracked_hz)


def test_resume_from_partial_csv(robot: pinflex.Robot, full: maps.MapResult, tmp_path: Path,
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    src = tmp_path / "full.csv"
    maps.map(robot, grid=GRID, n=4, out=src)
    lines = src.read_text().splitlines(keepends=True)
    part = tmp_path / "part.csv"
    # header, column names, poses 0..2, and half a row as if killed mid-write
    part.write_text("".join(lines[:5]) + lines[5][:20])
    c = Counter(monkeypatch)
    res = maps.map(robot, grid=GRID, n=4, out=part)
    assert c.flats == list(range(3, 12))
    np.testing.assert_allclose(res.frequencies_hz, full.frequencies_hz, rtol=1e-12)
    rows = list(csv.DictReader(io.StringIO(part.read_text().partition("\n")[2])))
    assert len(rows) == 12
    assert [(int(r["i_mot1"]), int(r["i_mot2"])) for r in rows] == [
        (i, j) for i in range(3) for j in range(4)]


def test_other_arguments_refused(robot: pinflex.Robot, tmp_path: Path) -> None:
    out = tmp_path / "m.csv"
    maps.map(robot, grid={"mot1": [0.0, 0.1]}, n=2, out=out)
    with pytest.raises(PinflexError, match="written by a map with other arguments"):
        maps.map(robot, grid={"mot1": [0.0, 0.1]}, n=3, out=out)
    with pytest.raises(PinflexError, match="other arguments"):
        maps.map(robot, grid={"mot1": [0.0, 0.2]}, n=2, out=out)
    with pytest.raises(PinflexError, match="other arguments"):  # another accuracy
        maps.map(robot, grid={"mot1": [0.0, 0.1]}, n=2, out=out, options={"tolerance": 1e-3})
    bad = tmp_path / "other.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(PinflexError, match="not a pinflex map file"):
        maps.map(robot, grid={"mot1": [0.0]}, n=2, out=bad)


# ----------------------------------------------------------------------------- tracking


def _crossing(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Three modes with fixed shapes; modes a and b cross at t = 5."""
    rng = np.random.default_rng(0)
    shapes = np.linalg.qr(rng.normal(size=(12, 3)))[0]
    f = np.stack([10 + t, 20 - t, 30 + 0 * t], axis=-1)  # a, b, c
    return f, shapes


def test_tracker_follows_a_crossing() -> None:
    t = np.linspace(0, 10, 21)
    f, shapes = _crossing(t)
    tr = ModeTracker((t.size,), 3)
    tracked = []
    for k in range(t.size):
        order = np.argsort(f[k])
        m = tr.update(k, shapes[:, order] * (-1) ** k)  # sign flips do not matter to MAC
        tracked.append(f[k][order][m.order])
    tracked = np.array(tracked)
    np.testing.assert_allclose(tracked, f)  # each track stays one mode
    assert np.any(np.sort(f, axis=1) != f)  # while the sorted order swapped


def test_map_tracks_a_synthetic_crossing_in_2d(robot: pinflex.Robot,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    gx, gy = np.linspace(0, 4, 5), np.linspace(0, 5, 6)
    rng = np.random.default_rng(1)
    base = np.linalg.qr(rng.normal(size=(20, 3)))[0]

    def fake(ev: Evaluator, flat: int) -> Outcome:
        i, j = np.unravel_index(flat, (5, 6))
        f = np.array([10 + gx[i] + gy[j], 19 - gx[i], 40.0])
        s = base + 0.02 * rng.normal(size=base.shape)
        order = np.argsort(f)
        return Outcome(flat, f[order], s[:, order], 0, float("nan"), "")

    monkeypatch.setattr(Evaluator, "chunk", lambda ev, flats: [fake(ev, f) for f in flats])
    res = maps.map(robot, grid={"mot1": gx, "mot2": gy}, n=3)
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    np.testing.assert_allclose(res.tracked_hz[..., 0], 10 + X + Y)
    np.testing.assert_allclose(res.tracked_hz[..., 1], 19 - X + 0 * Y)
    assert np.any(res.frequencies_hz[..., 0] != res.tracked_hz[..., 0])
    assert np.nanmin(res.mac_min) > 0.9


def test_mac_matrix() -> None:
    a = np.eye(3)
    np.testing.assert_allclose(mac_matrix(a, -2 * a), np.eye(3))
    assert mac_matrix(np.zeros((3, 1)), a).max() == 0



def test_tracker_mac_is_the_mean_mac_over_its_neighbours() -> None:
    # The tracker keeps unit shapes and takes the MAC as one product: the same numbers
    # as mac_matrix (the definition) against the neighbours' shapes in their track order,
    # averaged; a zero shape has MAC 0, and a memory saved and restored goes on the same.
    rng = np.random.default_rng(2)
    base = np.linalg.qr(rng.normal(size=(30, 4)))[0]
    shapes = [(base + 0.2 * rng.normal(size=base.shape))[:, rng.permutation(4)]
              * rng.uniform(0.1, 10.0, 4) for _ in range(6)]
    shapes[4][:, 3] = 0.0
    tr = ModeTracker((2, 3), 4)
    tracked = {}
    for k in range(6):
        m = tr.update(k, shapes[k])
        i, j = divmod(k, 3)
        refs = [tracked[n] for n, ok in ((k - 3, i > 0), (k - 1, j > 0)) if ok]
        if refs:
            M = np.mean([mac_matrix(r, shapes[k]) for r in refs], axis=0)
            assert m.mac_min == pytest.approx(M[np.arange(4), m.order].min(), abs=1e-14)
        tracked[k] = shapes[k][:, m.order]
    again = ModeTracker((2, 3), 4)
    again.restore(tr.state())
    nxt = base[:, ::-1] * 3.0
    a, b = again.update(5, nxt), tr.update(5, nxt)
    np.testing.assert_array_equal(a.order, b.order)
    assert a.mac_min == pytest.approx(b.mac_min, abs=1e-14)

# ----------------------------------------------------------------------------- parallel


def test_processes_give_the_same_numbers(full: maps.MapResult) -> None:
    # the same bits: a pose's answer does not depend on which process analysed it, nor on
    # what that process analysed before (tests/test_invariants.py)
    par = maps.map("2prrr", grid=GRID, n=4, processes=2, chunk_size=2)
    np.testing.assert_array_equal(par.frequencies_hz, full.frequencies_hz)
    np.testing.assert_array_equal(par.tracked_hz, full.tracked_hz)
    np.testing.assert_array_equal(par.mechanisms, full.mechanisms)


def test_spawned_processes_give_the_same_numbers(full: maps.MapResult,
                                                 monkeypatch: pytest.MonkeyPatch,
                                                 tmp_path: Path) -> None:
    # The start method of macOS and Windows (Linux forks by default).
    monkeypatch.setenv("PINFLEX_MP_START", "spawn")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where the job's file goes
    par = maps.map("2prrr", grid=GRID, n=4, processes=2, chunk_size=4)
    np.testing.assert_array_equal(par.frequencies_hz, full.frequencies_hz)
    assert not list(tmp_path.iterdir())  # the workers' job file is removed


def test_dask_local_cluster(robot: pinflex.Robot, full: maps.MapResult) -> None:
    pytest.importorskip("dask.distributed")
    res = maps.map(robot, grid=GRID, n=4, scheduler="local", processes=2, chunk_size=3)
    np.testing.assert_array_equal(res.frequencies_hz, full.frequencies_hz)
    np.testing.assert_array_equal(res.tracked_hz, full.tracked_hz)


def test_dask_address_that_does_not_answer(robot: pinflex.Robot) -> None:
    pytest.importorskip("dask.distributed")
    t0 = time.monotonic()
    with pytest.raises(PinflexError, match="tcp://127.0.0.1:9: no Dask scheduler answers"):
        maps.map(robot, grid={"mot1": [0.0]}, n=2, scheduler="tcp://127.0.0.1:9")
    assert time.monotonic() - t0 < 15


# ----------------------------------------------------------------------------- CLI, plot


def test_cli_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, png = tmp_path / "m.npz", tmp_path / "m.png"
    rc = map_main(["map", "2prrr", "--grid", "mot1=-0.2:0.2:3,mot2=-0.1:0.1:2", "-n", "3",
                   "--out", str(out), "--plot", str(png), "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["poses"] == 6 and d["ok"] == 6 and d["modes"] == 3
    assert [a["name"] for a in d["axes"]] == ["mot1", "mot2"]
    assert png.stat().st_size > 10_000
    with np.load(out) as z:
        assert z["frequencies_hz"].shape == (3, 2, 3) and z["done"].all()
        assert d["error_estimate_max"] == float(z["error_estimate"].max()) > 0
    # the text summary states the bound too
    assert map_main(["map", "2prrr", "--grid", "mot1=-0.2:0.2:3", "-n", "3"]) == 0
    assert "error bound against the full mesh as given: at most" in capsys.readouterr().out


@pytest.mark.parametrize("args, words", [
    (["--grid", "mot1=0.2:-0.2:5"], "reversed"),
    (["--grid", "mot1=0:0.2:0"], "count 0"),
    (["--grid", ""], "empty"),
    (["--grid", "nope=0:1:3"], "'nope' is not an actuated joint"),
    (["--platform", "x=0:0.1:2", "--frame", "nope"], "frame 'nope' is not in"),
    (["--platform", "x=0:0.1:2"], "needs --frame"),
    (["--platform", "y=5:6:2", "--frame", "platform"], "reaches no pose"),
    (["--grid", "mot1=0:0.1:2", "--frame", "platform"], "--frame goes with --platform"),
    pytest.param(["--grid", "mot1=0:0.1:2", "--scheduler", "nowhere"],
                 "give 'local' or an address", marks=pytest.mark.skipif(
                     importlib.util.find_spec("dask") is None,
                     reason="dask is not installed (pinflex[dask]), like the other dask tests")),
    (["--grid", "mot1=0:0.1:2", "--plot", "m.jpg2"], "--plot"),
])
def test_cli_bad_input(args: list[str], words: str, capsys: pytest.CaptureFixture[str]) -> None:
    rc = map_main(["map", "2prrr", *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("pinflex: error:") and words in err and err.count("\n") == 1


def test_progress_bar() -> None:
    s = io.StringIO()
    bar = Progress(3, True, s)
    for _ in range(3):
        bar.update()
    bar.close()
    # tqdm's bar: done/total [elapsed<time left, rate]
    assert "3/3" in s.getvalue() and "<00:00" in s.getvalue() and "poses/s" in s.getvalue()
    quiet = io.StringIO()
    Progress(3, False, quiet).update()
    assert quiet.getvalue() == ""


def test_plots(robot: pinflex.Robot, full: maps.MapResult, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    assert full.plot(tmp_path / "a.png").stat().st_size > 10_000
    line = maps.map(robot, grid={"mot1": np.linspace(-0.2, 0.2, 4)}, n=3)
    assert line.plot(tmp_path / "b.png", tracked=True).exists()
    holes = maps.map(robot, platform={"x": [-0.2, 0.0, 0.2], "y": [1.0, 1.5, 3.0]},
                     frame="platform", n=2)
    assert holes.plot(tmp_path / "c.png").exists()


def test_tracker_takes_the_assignment_of_the_largest_total_mac() -> None:
    # Where each track's largest MAC is strictly on its own mode the tracker keeps the order
    # without the assignment solver; its orders and MACs are those of
    # scipy.optimize.linear_sum_assignment (the reference), with swaps and shapes alike.
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(5)
    for trial in range(200):
        k = int(rng.integers(1, 6))
        base = np.linalg.qr(rng.normal(size=(15, k)))[0]
        mixed = base + rng.uniform(0.0, 1.5) * rng.normal(size=base.shape)
        if trial % 3 == 0 and k > 1:
            mixed[:, 1] = mixed[:, 0]  # two shapes alike: ties
        shapes = mixed[:, rng.permutation(k)]
        tr = ModeTracker((2,), k)
        tr.update(0, base)
        m = tr.update(1, shapes)
        M = mac_matrix(base, shapes)  # the tracker's, to round-off (rows: pose 0's tracks)
        rows, cols = linear_sum_assignment(M, maximize=True)
        assert M[np.arange(k), m.order].sum() == pytest.approx(M[rows, cols].sum(), abs=1e-12)
        assert m.mac_min == pytest.approx(M[np.arange(k), m.order].min(), abs=1e-12)
