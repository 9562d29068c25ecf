"""Saved maps read back (read_map), maps as xarray / pandas tables, the progress bar, and
bad map input (files, grid strings, failures inside a pose).

Round trips compare a map with what its file gives back, entry for entry (NaN equal to
NaN): the reference is the MapResult the same call returned, not a stored number.
"""

from __future__ import annotations

import ast
import csv
import dataclasses
import io
import json
import logging
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.linalg import ArpackNoConvergence

import pinflex
import pinflex.analysis as analysis_module
import pinflex.maps.job as job_module
import pinflex.maps.progress as progress_module
import pinflex.maps.run as run_module
from pinflex.cli.map import main as map_main
from pinflex.errors import ConfigError, MissingExtraError, PinflexError
from pinflex.maps.grid import MAX_COUNT, check_axes, parse_grid
from pinflex.maps.progress import Progress
from pinflex.maps.reader import NOT_COMPUTED
from pinflex.maps.result import MapResult
from pinflex.robot.pose import Pose

DATA = Path(__file__).parent / "data" / "maps"
MAPS = Path(pinflex.__file__).parent / "maps"
GRID = {"mot1": np.linspace(-0.2, 0.2, 3), "mot2": np.linspace(-0.2, 0.2, 4)}
HOLES = {"x": [-0.2, 0.2], "y": [1.2, 3.0]}  # y = 3.0 is out of reach: failed poses


@pytest.fixture(scope="module")
def robot() -> pinflex.Robot:
    return pinflex.load("2prrr")


@pytest.fixture(scope="module")
def stiff(robot: pinflex.Robot) -> MapResult:
    """A 3 x 4 actuator map with a stiffness entry."""
    return pinflex.map(robot, grid=GRID, n=4, stiffness_frame="platform", stiffness_entry="z")


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


# ----------------------------------------------------------------------------- read_map


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@pytest.mark.parametrize("case", ["stiffness", "failures", "uneven 1-D untracked"])
def test_read_map_gives_back_the_computed_map(robot: pinflex.Robot, tmp_path: Path,
                                              suffix: str, case: str) -> None:
    out = tmp_path / f"m{suffix}"
    if case == "stiffness":
        kw: dict = {"grid": GRID, "n": 4, "stiffness_frame": "platform",
                    "stiffness_entry": "z",
                    "options": {"elements": 3, "stiffness": {"mot1": 2e5, "mot2": "locked"}}}
    elif case == "failures":
        kw = {"platform": HOLES, "frame": "platform", "n": 3}
    else:
        kw = {"grid": {"mot1": [-0.2, -0.05, 0.0, 0.17]}, "n": 2, "track": False,
              "pose": {"mot2": 0.1}}
    res = pinflex.map(robot, out=out, **kw)
    back = pinflex.read_map(out)
    assert back == res
    assert back.out == str(out) and back.computed == 0 and back.seconds == 0
    assert back.options == res.options and back.pose == res.pose and back.units == res.units
    if case == "failures":
        assert back.errors == res.errors and not back.ok.all()
    if case == "stiffness":
        assert back.options is not None and back.options.elements == 3
        assert back.options.joint_stiffness == {"mot1": 2e5, "mot2": "locked"}
        np.testing.assert_array_equal(back.stiffness, res.stiffness)


def test_equality_is_entry_for_entry(stiff: MapResult) -> None:
    same = dataclasses.replace(stiff, frequencies_hz=stiff.frequencies_hz.copy(), computed=0,
                               seconds=9.0, out="elsewhere.csv")
    assert same == stiff
    f = stiff.frequencies_hz.copy()
    f[1, 2, 3] *= 1 + 1e-15
    assert dataclasses.replace(stiff, frequencies_hz=f) != stiff
    assert dataclasses.replace(stiff, stiffness=None) != stiff
    assert stiff != "a map"


def test_read_an_interrupted_map(robot: pinflex.Robot, tmp_path: Path,
                                 monkeypatch: pytest.MonkeyPatch,
                                 caplog: pytest.LogCaptureFixture) -> None:
    out = tmp_path / "m.csv"
    real = job_module.Evaluator.chunk
    calls: list[int] = []

    def stop(ev: job_module.Evaluator, flats: list[int]) -> list[job_module.Outcome]:
        out = []
        for flat in flats:  # a chunk of poses, interrupted after the 5th of the map
            if len(calls) == 5:
                raise KeyboardInterrupt
            calls.append(flat)
            out += real(ev, [flat])
        return out

    monkeypatch.setattr(job_module.Evaluator, "chunk", stop)
    monkeypatch.setattr(run_module, "INPROCESS_CHUNK", 1)  # each pose written when done
    with pytest.raises(KeyboardInterrupt):
        pinflex.map(robot, grid=GRID, n=3, out=out)
    with caplog.at_level(logging.WARNING, "pinflex"):
        part = pinflex.read_map(out)
    assert "7 of 12 poses are not in the file" in caplog.text
    assert part.ok.ravel().tolist() == [True] * 5 + [False] * 7
    assert set(part.errors.values()) == {NOT_COMPUTED}
    monkeypatch.setattr(job_module.Evaluator, "chunk", real)
    full = pinflex.map(robot, grid=GRID, n=3, out=out)  # the rerun finishes it
    assert full.computed == 7 and pinflex.read_map(out) == full


def test_read_files_of_pinflex_010(caplog: pytest.LogCaptureFixture) -> None:
    # tests/data/maps/v010_platform.*: one platform map written as CSV and as npz by
    # pinflex 0.1.0 (header without values, units, pose or options)
    with caplog.at_level(logging.WARNING, "pinflex"):
        a = pinflex.read_map(DATA / "v010_platform.csv")
        b = pinflex.read_map(DATA / "v010_platform.npz")
    assert "written by pinflex 0.1.0: the analysis options are not recorded" in caplog.text
    assert a == b  # the two formats of one map agree entry for entry
    assert a.kind == "platform" and a.axes == ("x", "y") and a.units == ("m", "m")
    assert a.options is None and a.stiffness_entry == "y"
    np.testing.assert_array_equal(a.values[0], [-0.2, 0.0, 0.2])
    assert a.ok.tolist() == [[True, False]] * 3
    assert "cannot be reached" in a.errors[(1, 1)]
    # the number on the file's first row (what 0.1.0 wrote), read back exactly
    assert a.frequencies_hz[0, 0, 0] == 4.969010772501243


def test_files_of_010_still_resume(robot: pinflex.Robot, tmp_path: Path) -> None:
    """A header without the keys added after 0.1.0 (same hash) is resumed, not refused."""
    out = tmp_path / "m.csv"
    res = pinflex.map(robot, grid=GRID, n=3, out=out)
    first, _, rest = out.read_text().partition("\n")
    head = json.loads(first.split(" ", 2)[2])
    for key in ("values", "units", "pose", "options"):
        del head[key]
    out.write_text("# pinflex-map-1 " + json.dumps(head) + "\n" + rest)
    again = pinflex.map(robot, grid=GRID, n=3, out=out)
    assert again.computed == 0 and again == res
    old = pinflex.read_map(out)
    assert old.units == ("", "") and old.options is None
    np.testing.assert_array_equal(old.frequencies_hz, res.frequencies_hz)


def _without_estimates(out: Path, rows: int) -> None:
    """Rewrite a CSV map as written before maps kept the error estimates, first ``rows`` kept."""
    first, _, rest = out.read_text().partition("\n")
    table = list(csv.reader(io.StringIO(rest)))
    keep = [i for i, c in enumerate(table[0]) if not c.startswith("error")]
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([[r[i] for i in keep]
                                                    for r in table[: rows + 1]])
    out.write_text(first + "\n" + buf.getvalue())


def test_maps_without_error_estimates_still_read_and_resume(
        robot: pinflex.Robot, tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    out = tmp_path / "m.csv"
    res = pinflex.map(robot, grid=GRID, n=3, out=out)
    assert np.all(np.isfinite(res.error_estimate))
    _without_estimates(out, rows=12)
    old = pinflex.read_map(out)
    assert old.error_estimate is None and "error_estimate" not in old.to_xarray()
    assert "error1" not in old.to_pandas() and "error_estimate_max" not in old.to_dict()
    np.testing.assert_array_equal(old.frequencies_hz, res.frequencies_hz)
    _without_estimates(out, rows=4)  # an old map that was interrupted: resumed in its form
    with caplog.at_level(logging.WARNING, "pinflex"):
        again = pinflex.map(robot, grid=GRID, n=3, out=out)
    assert "written without the error estimates" in caplog.text
    assert again.computed == 8 and again.error_estimate is None
    assert pinflex.read_map(out) == again
    np.testing.assert_array_equal(again.frequencies_hz, res.frequencies_hz)
    # an npz without them reads back with None too
    npz = tmp_path / "m.npz"
    pinflex.map(robot, grid=GRID, n=3, out=npz)
    with np.load(npz) as z:
        arrays = {k: z[k] for k in z.files if k != "error_estimate"}
    np.savez(npz, **arrays)
    assert pinflex.read_map(npz).error_estimate is None


def test_values_of_an_old_csv_come_from_its_rows(robot: pinflex.Robot, tmp_path: Path) -> None:
    out = tmp_path / "m.csv"
    res = pinflex.map(robot, grid={"mot1": [-0.2, 0.05, 0.1]}, n=2, out=out)
    first, _, rest = out.read_text().partition("\n")
    head = json.loads(first.split(" ", 2)[2])
    del head["values"]
    out.write_text("# pinflex-map-1 " + json.dumps(head) + "\n" + rest)
    np.testing.assert_array_equal(pinflex.read_map(out).values[0], res.values[0])


@pytest.mark.parametrize("name, content, words", [
    ("none.csv", None, "no such map file"),
    ("m.txt", b"", "ends in .csv or .npz"),
    ("other.csv", b"a,b\n1,2\n", "not a pinflex map file"),
    ("binary.csv", bytes(range(256)) * 4, "not a pinflex map file"),
    ("text.npz", b"hello", "not a pinflex map file"),
    ("cut.npz", b"PK\x03\x04garbage", "not a pinflex map file"),
    ("list.csv", b'# pinflex-map-1 ["hash"]\n', "not a pinflex map file"),
    ("nohead.csv", b'# pinflex-map-1 {"hash": "x"}\n', "header is damaged"),
])
def test_read_map_bad_files(tmp_path: Path, name: str, content: bytes | None,
                            words: str) -> None:
    p = tmp_path / name
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(PinflexError, match=words) as exc:
        pinflex.read_map(p)
    assert "\n" not in str(exc.value) and name in str(exc.value)


def test_read_map_directory_and_plain_npy(tmp_path: Path) -> None:
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(PinflexError, match="d.csv: is a directory"):
        pinflex.read_map(tmp_path / "d.csv")
    with open(tmp_path / "a.npz", "wb") as fh:
        np.save(fh, np.zeros(3))
    with pytest.raises(PinflexError, match="not a pinflex map file"):
        pinflex.read_map(tmp_path / "a.npz")


def test_damaged_rows(robot: pinflex.Robot, tmp_path: Path) -> None:
    out = tmp_path / "m.csv"
    pinflex.map(robot, grid={"mot1": [0.0, 0.1]}, n=2, out=out)
    lines = out.read_text().splitlines(keepends=True)
    cells = lines[3].split(",")
    cells[2] = "abc"  # f1_hz
    out.write_text("".join(lines[:3]) + ",".join(cells))
    with pytest.raises(PinflexError, match="damaged") as exc:
        pinflex.read_map(out)
    assert "\n" not in str(exc.value)
    out.write_text("".join(lines[:3]) + "7" + lines[3][1:])  # grid index out of range
    with pytest.raises(PinflexError, match="row 4 is damaged"):
        pinflex.read_map(out)


@pytest.fixture(scope="module")
def saved(robot: pinflex.Robot, tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    d = tmp_path_factory.mktemp("saved")
    out = {}
    for suffix in (".csv", ".npz"):
        p = d / f"m{suffix}"
        pinflex.map(robot, platform=HOLES, frame="platform", n=2, out=p)
        out[suffix] = p.read_bytes()
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(suffix=st.sampled_from([".csv", ".npz"]), data=st.data())
def test_mutated_map_files(saved: dict[str, bytes], tmp_path: Path, suffix: str,
                           data: st.DataObject) -> None:
    """Any cut or changed bytes: a PinflexError (one line) or a MapResult, nothing else."""
    raw = bytearray(saved[suffix])
    cut = data.draw(st.integers(0, len(raw)))
    raw = raw[:cut] if data.draw(st.booleans()) else raw
    for _ in range(data.draw(st.integers(0, 4))):
        if raw:
            raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    p = tmp_path / f"fuzz{suffix}"
    p.write_bytes(bytes(raw))
    try:
        res = pinflex.read_map(p)
    except PinflexError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(res, MapResult)


JSON = st.recursive(st.none() | st.booleans() | st.integers(-10**13, 10**13)
                    | st.floats() | st.text(max_size=5),
                    lambda inner: st.lists(inner, max_size=3)
                    | st.dictionaries(st.text(max_size=4), inner, max_size=3), max_leaves=6)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(suffix=st.sampled_from([".csv", ".npz"]),
       key=st.sampled_from(["robot", "kind", "frame", "n", "axes", "stiffness_frame",
                            "stiffness_entry", "values", "units", "pose", "options"]),
       value=JSON, drop=st.booleans())
def test_mutated_map_headers(saved: dict[str, bytes], tmp_path: Path, suffix: str, key: str,
                             value: object, drop: bool) -> None:
    """Any header value of any type, or a key left out: a PinflexError or a MapResult."""
    p = tmp_path / f"h{suffix}"
    p.write_bytes(saved[suffix])
    if suffix == ".csv":
        first, _, rest = p.read_text().partition("\n")
        head = json.loads(first.split(" ", 2)[2])
    else:
        with np.load(p) as z:
            arrays = {k: z[k] for k in z.files}
        head = json.loads(str(arrays["header"]))
    if drop:
        head.pop(key, None)
    else:
        head[key] = value
    if suffix == ".csv":
        p.write_text("# pinflex-map-1 " + json.dumps(head) + "\n" + rest)
    else:
        np.savez(p, **{**arrays, "header": np.array(json.dumps(head))})
    try:
        res = pinflex.read_map(p)
    except PinflexError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(res, MapResult)


# ----------------------------------------------------------------------------- tables


def test_to_xarray(stiff: MapResult, tmp_path: Path) -> None:
    ds = stiff.to_xarray()
    assert dict(ds.sizes) == {"mot1": 3, "mot2": 4, "mode": 4}
    np.testing.assert_array_equal(ds["mot2"].values, GRID["mot2"])
    np.testing.assert_array_equal(ds["mode"].values, [1, 2, 3, 4])
    assert ds["mot1"].attrs["units"] == "m" and ds["frequencies_hz"].attrs["units"] == "Hz"
    assert ds["stiffness"].attrs["units"] == "N/m"
    np.testing.assert_array_equal(ds["frequencies_hz"].values, stiff.frequencies_hz)
    np.testing.assert_array_equal(ds["tracked_hz"].values, stiff.tracked_hz)
    np.testing.assert_array_equal(ds["error_estimate"].values, stiff.error_estimate)
    assert ds["error_estimate"].dims == ("mot1", "mot2", "mode")
    np.testing.assert_array_equal(ds["stiffness"].values, stiff.stiffness)
    np.testing.assert_array_equal(ds["mechanisms"].values, stiff.mechanisms)
    # a pose by its joint values, a mode by its number
    f = ds["frequencies_hz"].sel(mot1=0.2, mot2=GRID["mot2"][1], mode=2)
    assert float(f) == stiff.frequencies_hz[2, 1, 1]
    assert ds.attrs["robot"] == "2prrr" and ds.attrs["kind"] == "actuators"
    assert ds.attrs["stiffness_entry"] == "z" and ds.attrs["stiffness_frame"] == "platform"
    assert json.loads(str(ds.attrs["options"]))["formulation"] == "exact"
    # the attributes are netCDF-safe: the dataset writes and reads back (scipy's netCDF3)
    path = tmp_path / "m.nc"
    ds.to_netcdf(path, engine="scipy")
    with xr.open_dataset(path, engine="scipy") as back:
        np.testing.assert_array_equal(back["frequencies_hz"].values, stiff.frequencies_hz)
        assert back.attrs["robot"] == "2prrr"


def test_to_xarray_with_failures(robot: pinflex.Robot) -> None:
    res = pinflex.map(robot, platform=HOLES, frame="platform", n=2)
    ds = res.to_xarray()
    assert set(ds.dims) == {"x", "y", "mode"} and "stiffness" not in ds
    assert ds["ok"].values.tolist() == res.ok.tolist()
    assert "cannot be reached" in str(ds["reason"].sel(x=0.2, y=3.0).values)
    assert str(ds["reason"].sel(x=0.2, y=1.2).values) == ""
    assert np.isnan(ds["frequencies_hz"].sel(x=0.2, y=3.0)).all()
    assert ds["y"].attrs["units"] == "m" and ds.attrs["frame"] == "platform"


def test_to_pandas_wide_is_the_csv(robot: pinflex.Robot, tmp_path: Path) -> None:
    out = tmp_path / "m.csv"
    res = pinflex.map(robot, grid=GRID, n=3, out=out, stiffness_frame="platform",
                      stiffness_entry="z")
    df = res.to_pandas()
    rows = list(csv.DictReader(io.StringIO(out.read_text().partition("\n")[2])))
    assert len(df) == 12 and df.index.names == ["mot1", "mot2"]
    for (key, r), (_, row) in zip(df.iterrows(), enumerate(rows), strict=True):
        assert key == (float(row["mot1"]), float(row["mot2"]))
        for col in ("f1_hz", "f3_hz", "tracked2_hz", "error1", "error3", "stiffness"):
            assert r[col] == float(row[col])
        assert r["mechanisms"] == int(row["mechanisms"]) and r["ok"]
    assert df.attrs["robot"] == "2prrr"


def test_to_pandas_long(stiff: MapResult) -> None:
    df = stiff.to_pandas("long")
    assert len(df) == 12 * 4 and df.index.names == ["mot1", "mot2", "mode"]
    assert list(df.columns) == ["frequencies_hz", "tracked_hz", "error_estimate"]
    assert df.loc[(0.2, GRID["mot2"][1], 2), "error_estimate"] == stiff.error_estimate[2, 1, 1]
    assert df.loc[(0.2, GRID["mot2"][1], 2), "frequencies_hz"] == stiff.frequencies_hz[2, 1, 1]
    one = pinflex.map("2prrr", grid={"mot1": [0.0, 0.1]}, n=2).to_pandas()
    assert isinstance(one.index, pd.Index) and one.index.name == "mot1"
    with pytest.raises(ConfigError, match="layout 'tall' is unknown; valid: wide, long"):
        stiff.to_pandas("tall")


@pytest.mark.parametrize("module, call", [("xarray", "to_xarray"), ("pandas", "to_pandas")])
def test_tables_need_their_extra(stiff: MapResult, monkeypatch: pytest.MonkeyPatch,
                                 module: str, call: str) -> None:
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    with pytest.raises(MissingExtraError, match=r'pip install "pinflex\[map\]"'):
        getattr(stiff, call)()


# ----------------------------------------------------------------------------- progress


def test_progress_in_a_log_is_whole_lines() -> None:
    s = io.StringIO()  # not a terminal: a log file, CI
    with Progress(3, True, s) as bar:
        for _ in range(3):
            bar.update()
    text = s.getvalue()
    assert "\r" not in text and text.endswith("\n")
    lines = text.splitlines()
    assert "0/3" in lines[0] and "3/3" in lines[-1] and "poses/s" in lines[-1]
    assert all(line.isascii() for line in lines)


def test_progress_in_a_terminal_redraws_and_logs_above_it(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    handler = logging.StreamHandler(sys.stderr)
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        with Progress(4, True) as bar:
            bar.update(2)
            logging.getLogger("pinflex.maps").warning("a warning during the map")
            bar.update(2)
        assert root.handlers[-1] is handler  # the logging handlers are put back
    finally:
        root.removeHandler(handler)
    text = tty.getvalue()
    assert "\r" in text and "4/4" in text
    assert "\ra warning during the map\n" in text  # on a line of its own, not in the bar


def test_progress_uses_the_notebook_widget(monkeypatch: pytest.MonkeyPatch) -> None:
    made: list[dict] = []

    class Widget:
        def __init__(self, **kw: object) -> None:
            made.append(kw)

        def update(self, k: int) -> None:
            made.append({"update": k})

        def close(self) -> None:
            made.append({"closed": True})

    monkeypatch.setattr(progress_module, "auto_tqdm", Widget)  # what tqdm.auto picks in Jupyter
    with Progress(2, True) as bar:
        bar.update(2)
    assert made[0]["total"] == 2 and made[1:] == [{"update": 2}, {"closed": True}]


def test_map_progress_on_stderr(robot: pinflex.Robot, capsys: pytest.CaptureFixture[str]
                                ) -> None:
    pinflex.map(robot, grid=GRID, n=2, progress=True)
    err = capsys.readouterr().err
    assert "pinflex map" in err and "12/12" in err and "\r" not in err
    Progress(0, True, io.StringIO()).close()  # nothing to do: nothing drawn


# ----------------------------------------------------------------------------- failures


@pytest.mark.parametrize("where", ["solve_poses", "_structure", "solve_structures"])
def test_a_bug_in_a_pose_stops_the_map(robot: pinflex.Robot, monkeypatch: pytest.MonkeyPatch,
                                       where: str) -> None:
    # a map chunk's loops are closed together, its structures made one by one, then its
    # poses solved together
    def bug(*args: object) -> None:
        raise TypeError("a programming error")

    monkeypatch.setattr(analysis_module, where, bug)
    with pytest.raises(TypeError, match="a programming error"):
        pinflex.map(robot, grid={"mot1": [0.0, 0.1]}, n=2)


def test_a_bug_in_a_worker_process_stops_the_map(monkeypatch: pytest.MonkeyPatch) -> None:
    def bug(*args: object) -> None:
        raise KeyError("a programming error")

    monkeypatch.setattr(analysis_module, "_structure", bug)  # forked workers inherit it
    monkeypatch.setenv("PINFLEX_MP_START", "fork")
    with pytest.raises(KeyError, match="a programming error"):
        pinflex.map("2prrr", grid={"mot1": [0.0, 0.1]}, n=2, processes=2, chunk_size=1)


@pytest.mark.parametrize("exc, words", [
    (np.linalg.LinAlgError("Singular matrix"), "LinAlgError: Singular matrix"),
    (ArpackNoConvergence("ARPACK error -1: No convergence", [], []), "ArpackNoConvergence"),
    (PinflexError("a singular model"), "a singular model"),
])
def test_numerical_failures_are_failed_poses(robot: pinflex.Robot,
                                             monkeypatch: pytest.MonkeyPatch,
                                             exc: Exception, words: str) -> None:
    real = analysis_module._structure

    def fail_at_second(robot: pinflex.Robot, pose: Pose, *args: object) -> object:
        if pose.actuated["mot1"] > 0.05:
            raise exc
        return real(robot, pose, *args)

    monkeypatch.setattr(analysis_module, "_structure", fail_at_second)
    res = pinflex.map(robot, grid={"mot1": [0.0, 0.1]}, n=2)
    assert res.ok.tolist() == [True, False] and words in res.errors[(1,)]


def test_a_failure_in_the_solve_together_solves_each_pose_alone(
        robot: pinflex.Robot, monkeypatch: pytest.MonkeyPatch,
        caplog: pytest.LogCaptureFixture) -> None:
    # The poses of a chunk are solved together; when one fails there (a singular model),
    # each is solved alone: the others keep their answers, the failed one its reason.
    grid = {"mot1": [0.0, 0.1, 0.2]}
    ref = pinflex.map(robot, grid=grid, n=2)

    def together(*args: object) -> None:
        raise np.linalg.LinAlgError("Singular matrix")

    real = analysis_module.solve_structure
    at = iter(range(3))

    def alone(*args: Any, **kw: Any) -> object:
        if next(at) == 1:
            raise np.linalg.LinAlgError("Singular matrix")
        return real(*args, **kw)

    monkeypatch.setattr(analysis_module, "solve_structures", together)
    monkeypatch.setattr(analysis_module, "solve_structure", alone)
    with caplog.at_level(logging.DEBUG, "pinflex.analysis"):
        res = pinflex.map(robot, grid=grid, n=2)
    assert "each solved alone" in caplog.text
    assert res.ok.tolist() == [True, False, True]
    assert res.errors[(1,)] == "LinAlgError: Singular matrix"
    np.testing.assert_array_equal(res.frequencies_hz[[0, 2]], ref.frequencies_hz[[0, 2]])


def test_stiffness_failures(robot: pinflex.Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    def singular(*args: object) -> None:
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(job_module, "stiffness_of", singular)
    res = pinflex.map(robot, grid={"mot1": [0.0]}, n=2, stiffness_frame="platform")
    assert res.ok.all() and res.errors[(0,)] == "stiffness: LinAlgError: Singular matrix"

    def bug(*args: object) -> None:
        raise AttributeError("a programming error")

    monkeypatch.setattr(job_module, "stiffness_of", bug)
    with pytest.raises(AttributeError):
        pinflex.map(robot, grid={"mot1": [0.0]}, n=2, stiffness_frame="platform")


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("setup, words", [
    ("dir.csv", "is a directory"),
    ("dir", "is a directory"),
    ("binary.csv", "not a pinflex map file"),
    ("text.npz", "not a pinflex map file"),
    ("file/m.csv", "cannot write the map"),
])
def test_cli_out_onto_what_is_not_a_map(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        setup: str, words: str) -> None:
    target = tmp_path / setup
    if setup.startswith("dir"):
        target.mkdir()
    elif setup == "file/m.csv":
        (tmp_path / "file").write_text("a file, not a directory")
    else:
        target.write_bytes(bytes(range(256)))
    rc = map_main(["map", "2prrr", "--grid", "mot1=0:0.1:2", "-n", "2", "--out", str(target)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("pinflex: error:") and err.count("\n") == 1
    assert words in err and str(target) in err


def test_cli_plot_onto_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "p.png").mkdir()
    rc = map_main(["map", "2prrr", "--grid", "mot1=0:0.1:2", "--plot", str(tmp_path / "p.png")])
    err = capsys.readouterr().err
    assert rc == 2 and "p.png: is a directory" in err and err.count("\n") == 1


@pytest.mark.parametrize("args, words", [
    (["--pose", "mot2=nan"], "'nan' (for 'mot2') is not a finite number"),
    (["--pose", "=0.1"], "an item without a joint name"),
    (["--scheduler", "foo://x:1"], "protocols: tcp"),
])
def test_cli_bad_map_options(args: list[str], words: str,
                             capsys: pytest.CaptureFixture[str]) -> None:
    rc = map_main(["map", "2prrr", "--grid", "mot1=0:0.1:2", *args])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and err.count("\n") == 1


def test_too_many_poses(robot: pinflex.Robot) -> None:
    axis = np.arange(20_000) * 1e-6
    with pytest.raises(ConfigError, match="4e\\+08 poses .20000 x 20000.: more than 1e\\+08"):
        pinflex.map(robot, grid={"mot1": axis, "mot2": axis}, n=2)


def _check_valid_grid(g: dict) -> None:
    assert g and all(isinstance(k, str) and k for k in g)
    checked = check_axes(g, list(g), "grid", "axis")  # 1-D, finite, strictly increasing
    assert all(v.size <= MAX_COUNT for v in checked.values())


NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.integers(-10**400, 10**400).map(str),
                   st.sampled_from(["", " ", "1e309", "-0", "0x10", "1_0", "nan", "inf", "a",
                                    "5e-324", "1e308", "-1e308", "+3", " 2 "]))
ITEM = st.tuples(st.sampled_from(["mot1", "x", "", " ", "a=b", "é"]), NUMBER, NUMBER,
                 st.one_of(NUMBER, st.integers(-5, 10**12).map(str))).map(
    lambda t: f"{t[0]}={t[1]}:{t[2]}:{t[3]}")


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(), st.lists(ITEM, min_size=1, max_size=3).map(",".join),
                 st.lists(st.tuples(st.sampled_from(["a", "b"]), NUMBER), max_size=3).map(
                     lambda items: ",".join(f"{k}={v}" for k, v in items))))
def test_any_grid_string_is_a_grid_or_one_line_error(text: str) -> None:
    try:
        g = parse_grid(text)
    except PinflexError as exc:
        assert "\n" not in str(exc)
    else:
        _check_valid_grid(g)


@pytest.mark.parametrize("text, words", [
    ("a=-1e308:1e308:3", "does not split into 3 distinct finite values"),
    ("a=0:5e-324:3", "does not split into 3 distinct finite values"),
    ("a=0:1:2000000", "more than 1000000 values"),
])
def test_grid_ranges_that_cannot_be_split(text: str, words: str) -> None:
    with pytest.raises(ConfigError, match=words):
        parse_grid(text)


# ----------------------------------------------------------------------------- layout


def _imports(path: Path) -> tuple[set[str], list[tuple[str, int]]]:
    """(modules imported at module level, (module, line) imported inside functions)."""
    tree = ast.parse(path.read_text())

    def names(node: ast.Import | ast.ImportFrom) -> list[str]:
        return ([a.name for a in node.names] if isinstance(node, ast.Import)
                else [node.module or ""])

    inner = [(n, node.lineno)
             for fn in ast.walk(tree) if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
             for node in ast.walk(fn) if isinstance(node, (ast.Import, ast.ImportFrom))
             for n in names(node)]
    top = {n for node in ast.walk(tree) if isinstance(node, (ast.Import, ast.ImportFrom))
           for n in names(node)} - {n for n, _ in inner}
    return top, inner


OPTIONAL = ("matplotlib", "xarray", "pandas", "dask")  # extras: imported when asked for
DEFERRED = {("mapping.py", "pinflex.maps.progress"), ("progress.py", "tqdm.contrib.logging"),
            ("run.py", "asyncio"), ("tracking.py", "scipy.optimize")}
"""Imported when a map uses them, so that ``import pinflex`` does not pay for them (mode
tracking, the progress bar and its terminal log redirection, Dask's shutdown;
tests/test_speed_paths.py); every other function-level import would be a cycle dodged."""


def test_maps_layout() -> None:
    files = sorted(MAPS.glob("*.py")) + [MAPS.parent / "cli" / "map.py"]
    for f in files:
        top, inner = _imports(f)
        dodges = [(m, line) for m, line in inner
                  if not m.startswith(OPTIONAL) and (f.name, m) not in DEFERRED]
        assert not dodges, f"{f.name}: function-level imports of {dodges}"
        assert len(f.read_text().splitlines()) < 400, f"{f.name} is over 400 lines"
    plot_top, _ = _imports(MAPS / "plot.py")
    assert not any(m.startswith("pinflex.maps") for m in plot_top)  # plot needs no map module
    assert "TYPE_CHECKING" not in (MAPS / "plot.py").read_text()


def test_read_map_is_exported() -> None:
    assert pinflex.read_map is pinflex.maps.read_map and "read_map" in pinflex.__all__
    assert pinflex.MapResult is MapResult


def test_copy_of_fixture_is_untouched(tmp_path: Path) -> None:
    """read_map only reads: a cut file is not repaired by reading it."""
    src = (DATA / "v010_platform.csv").read_bytes()
    p = tmp_path / "cut.csv"
    p.write_bytes(src[:-10])
    res = pinflex.read_map(p)
    assert p.read_bytes() == src[:-10]
    assert res.errors[(2, 1)] == NOT_COMPUTED
    shutil.copy(DATA / "v010_platform.npz", tmp_path / "c.npz")
    assert pinflex.read_map(tmp_path / "c.npz").n == 3
