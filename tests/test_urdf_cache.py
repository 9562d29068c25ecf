"""The URDF facts kept on disk between runs (pinflex.io.urdf_cache; issue 11, one-off runs).

The reference is the reader itself: facts from the cache must be the ones
:func:`pinflex.io.urdf.read_urdf` gives (every field, arrays bit for bit),
and every case where the cache must not answer (an edited file, a moved mesh, a damaged or
foreign cache file, a read that warned) must give the reader's answer, warning included.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROBOTS, THIRD_PARTY, require

import pinflex
from pinflex.errors import PinflexError
from pinflex.io.disk_cache import KEEP, cache_dir
from pinflex.io.urdf import read_urdf
from pinflex.io.urdf_cache import read_urdf_cached


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    d = tmp_path / "cache"
    monkeypatch.setenv("PINFLEX_CACHE_DIR", str(d))
    return d


def _same(a: object, b: object) -> bool:
    """Equal facts: every field, arrays bit for bit (dtype and shape too), order kept."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a))
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
                and a.tobytes() == b.tobytes())
    if isinstance(a, dict):
        return (isinstance(b, dict) and list(a) == list(b)
                and all(_same(a[k], b[k]) for k in a))
    if isinstance(a, (tuple, list)):
        return (type(a) is type(b) and len(a) == len(b)
                and all(_same(x, y) for x, y in zip(a, b, strict=True)))
    return type(a) is type(b) and a == b


def _fivebar(tmp_path: Path) -> Path:
    d = tmp_path / "fivebar"
    shutil.copytree(ROBOTS / "fivebar", d)
    return d


def test_facts_from_the_cache_are_the_readers(cache: Path, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    pkg = _fivebar(tmp_path)
    urdf = pkg / "robot.urdf"
    first = read_urdf_cached(urdf)
    assert len(list(cache.glob("urdf-*.pkl"))) == 1
    again = read_urdf_cached(urdf)
    assert _same(again, first) and _same(again, read_urdf(urdf))
    # the analysis is the same number for number
    a = pinflex.modes(pinflex.load(pkg), n=4).frequencies_hz
    monkeypatch.setenv("PINFLEX_CACHE_DIR", "off")
    b = pinflex.modes(pinflex.load(pkg), n=4).frequencies_hz
    np.testing.assert_array_equal(a, b)


def test_a_second_command_imports_no_urdf_library(cache: Path) -> None:
    """The point of the cache: a run that finds the facts imports neither yourdfpy nor
    trimesh (0.5 s of a 1.2 s ``pinflex modes`` on the 6-UPS, README Speed)."""
    code = ("import sys, pinflex; pinflex.modes(pinflex.load(sys.argv[1]), n=2); "
            "print(sorted(m for m in ('yourdfpy', 'trimesh') if m in sys.modules))")
    env = {**os.environ, "PINFLEX_CACHE_DIR": str(cache)}
    runs = [subprocess.run([sys.executable, "-c", code, str(ROBOTS / "stewart")], env=env,
                           capture_output=True, text=True, check=True).stdout.strip()
            for _ in range(2)]
    assert runs == ["['trimesh', 'yourdfpy']", "[]"]


def test_an_edited_urdf_is_read_again(cache: Path, tmp_path: Path) -> None:
    pkg = _fivebar(tmp_path)
    urdf = pkg / "robot.urdf"
    before = read_urdf_cached(urdf)
    text = urdf.read_text()
    mass = before.links["proximal_1"].mass
    old = f'<mass value="{mass!r}"/>' if f'<mass value="{mass!r}"/>' in text else None
    assert old is not None, "the five-bar's URDF writes the mass as repr"
    urdf.write_text(text.replace(old, f'<mass value="{2 * mass!r}"/>', 1))
    after = read_urdf_cached(urdf)
    assert after.links["proximal_1"].mass == 2 * mass
    assert len(list(cache.glob("urdf-*.pkl"))) == 2


def test_errors_and_warnings_are_never_cached(cache: Path, tmp_path: Path,
                                              caplog: pytest.LogCaptureFixture) -> None:
    pkg = _fivebar(tmp_path)
    urdf = pkg / "robot.urdf"
    text = urdf.read_text()
    urdf.write_text(text.replace("<robot ", "<robt ", 1).replace("</robot>", "</robt>"))
    for _ in range(2):
        with pytest.raises(PinflexError, match="not <robot>"):
            read_urdf_cached(urdf)
    # an inertia that breaks the triangle inequality is analysed with a warning: each run
    ixx = 'ixx="3.169093370281154e-05"'
    assert ixx in text
    urdf.write_text(text.replace(ixx, 'ixx="0.01"', 1))
    for _ in range(2):
        caplog.clear()
        with caplog.at_level(logging.WARNING, "pinflex"):
            read_urdf_cached(urdf)
        assert "triangle inequality" in caplog.text
    assert not list(cache.glob("urdf-*.pkl"))


def test_damaged_and_foreign_cache_files(cache: Path, tmp_path: Path,
                                         caplog: pytest.LogCaptureFixture) -> None:
    urdf = _fivebar(tmp_path) / "robot.urdf"
    good = read_urdf_cached(urdf)
    (file,) = cache.glob("urdf-*.pkl")
    blob = file.read_bytes()
    marker = tmp_path / "ran"

    class Evil:
        def __reduce__(self) -> tuple:
            return (os.mkdir, (str(marker),))

    for bad in (blob[: len(blob) // 2], b"not a pickle", pickle.dumps({"a": 1}),
                pickle.dumps(Evil())):
        file.write_bytes(bad)
        caplog.clear()
        with caplog.at_level(logging.WARNING, "pinflex"):
            got = read_urdf_cached(urdf)
        assert _same(got, good)
        assert "URDF cache file" in caplog.text and str(file) in caplog.text
        assert _same(pickle.loads(file.read_bytes()), good)  # written again
    assert not marker.exists()  # the foreign pickle's call was refused, never made


def test_a_moved_mesh_is_resolved_again(cache: Path, tmp_path: Path) -> None:
    src = require(THIRD_PARTY / "robot_delta")
    pkg = tmp_path / "robot_delta"
    shutil.copytree(src, pkg)
    urdf = next(pkg.glob("*.urdf"))
    first = read_urdf_cached(urdf, pkg)
    meshes = [g.mesh for lk in first.links.values() for g in lk.visuals if g.mesh is not None]
    assert meshes
    meshes[0].rename(meshes[0].with_suffix(".moved"))
    again = read_urdf_cached(urdf, pkg)
    assert _same(again, read_urdf(urdf, pkg))
    gone = [g for lk in again.links.values() for g in lk.visuals
            if g.filename and g.mesh is None]
    assert gone and gone[0].missing


def test_cache_off_and_unwritable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                  caplog: pytest.LogCaptureFixture) -> None:
    urdf = _fivebar(tmp_path) / "robot.urdf"
    monkeypatch.setenv("PINFLEX_CACHE_DIR", "off")
    assert cache_dir() is None
    assert _same(read_urdf_cached(urdf), read_urdf(urdf))
    blocked = tmp_path / "file"
    blocked.write_text("a file where the cache directory would be")
    monkeypatch.setenv("PINFLEX_CACHE_DIR", str(blocked / "cache"))
    with caplog.at_level(logging.INFO, "pinflex"):
        assert _same(read_urdf_cached(urdf), read_urdf(urdf))
    assert "cannot be written" in caplog.text and "PINFLEX_CACHE_DIR" in caplog.text


def test_default_directory_is_the_users_cache(monkeypatch: pytest.MonkeyPatch,
                                              tmp_path: Path) -> None:
    monkeypatch.delenv("PINFLEX_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    if sys.platform.startswith("linux"):
        assert cache_dir() == tmp_path / "pinflex"
    # no home directory (a bare container): no cache, the URDF read as without one
    monkeypatch.delenv("XDG_CACHE_HOME")

    def no_home() -> Path:
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.setattr(Path, "home", staticmethod(no_home))
    if not sys.platform.startswith("win"):
        assert cache_dir() is None
        urdf = _fivebar(tmp_path) / "robot.urdf"
        assert _same(read_urdf_cached(urdf), read_urdf(urdf))


def test_the_cache_keeps_the_newest_files(cache: Path, tmp_path: Path) -> None:
    cache.mkdir()
    for k in range(KEEP + 3):
        f = cache / f"urdf-{k:040d}.pkl"
        f.write_bytes(b"")
        os.utime(f, ns=(k * 10**9, k * 10**9))
    read_urdf_cached(_fivebar(tmp_path) / "robot.urdf")  # a miss: written, then pruned
    left = sorted(p.name for p in cache.glob("urdf-*.pkl"))
    assert len(left) == KEEP
    assert f"urdf-{0:040d}.pkl" not in left and f"urdf-{KEEP + 2:040d}.pkl" in left
