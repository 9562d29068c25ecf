"""Property tests of the readers: any mutation of flex.toml, robot.yaml or a matrix file
gives a PinflexError (one line) or a valid result, never another exception (issue 9).

The inputs are the bundled robots' own files, mutated by hypothesis (bytes, lines, values);
the settings are seeded (derandomize) and bounded so the suite stays quick.
"""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pinflex.errors import InputFileError, PinflexError
from pinflex.io.matrices import read_matrix, write_superelement
from pinflex.io.package import read_closures, read_flex

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
DATA = Path(__file__).parent / "data" / "superelement"
FLEX = sorted(ROBOTS.glob("*/flex.toml"))
YAML = sorted(ROBOTS.glob("*/robot.yaml"))
SETTINGS = settings(max_examples=60, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


def assert_one_line(exc: PinflexError) -> None:
    text = str(exc)
    assert text and "\n" not in text, repr(text)


def _mutate_bytes(raw: bytes, data: st.DataObject) -> bytes:
    """Delete, duplicate or replace a slice, or insert random bytes."""
    n = len(raw)
    i = data.draw(st.integers(0, n))
    j = data.draw(st.integers(i, min(n, i + 64)))
    kind = data.draw(st.sampled_from(["delete", "duplicate", "insert", "truncate", "flip"]))
    if kind == "delete":
        return raw[:i] + raw[j:]
    if kind == "duplicate":
        return raw[:j] + raw[i:j] + raw[j:]
    if kind == "truncate":
        return raw[:i]
    if kind == "flip":
        return raw[:i] + bytes(b ^ 0xFF for b in raw[i:j]) + raw[j:]
    return raw[:i] + data.draw(st.binary(max_size=32)) + raw[i:]


def _run(reader: Any, path: Path) -> None:
    try:
        reader(path)
    except PinflexError as exc:
        assert_one_line(exc)


@pytest.mark.parametrize("src", FLEX, ids=lambda p: p.parent.name)
@given(data=st.data())
@SETTINGS
def test_flex_toml_byte_mutations(src: Path, tmp_path: Path, data: st.DataObject) -> None:
    p = tmp_path / "flex.toml"
    p.write_bytes(_mutate_bytes(src.read_bytes(), data))
    _run(read_flex, p)


@pytest.mark.parametrize("src", YAML, ids=lambda p: p.parent.name)
@given(data=st.data())
@SETTINGS
def test_robot_yaml_byte_mutations(src: Path, tmp_path: Path, data: st.DataObject) -> None:
    p = tmp_path / "robot.yaml"
    p.write_bytes(_mutate_bytes(src.read_bytes(), data))
    _run(read_closures, p)


# Any value TOML (or a Python caller passing flex as a dict) can hold.
VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**20, 10**20)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from([0, -1, 1e308, math.nan, math.inf, "x", "locked", "auto", "", "steel"])
    | st.text(max_size=8),
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
    max_leaves=6,
)


def _paths(d: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(d, dict):
        for k, v in d.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += _paths(v, (*prefix, i))
    return out


def _replace(d: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(d, dict):
        return {k: (_replace(v, rest, value) if k == head else v) for k, v in d.items()}
    return [(_replace(v, rest, value) if i == head else v) for i, v in enumerate(d)]


@pytest.mark.parametrize("src", FLEX, ids=lambda p: p.parent.name)
@given(data=st.data())
@SETTINGS
def test_flex_dict_value_mutations(src: Path, data: st.DataObject) -> None:
    """A value anywhere in the parsed flex.toml replaced by anything (what a caller passing
    ``flex=`` as a dict can do; TOML itself allows all but None)."""
    tree = tomllib.loads(src.read_text())
    path = data.draw(st.sampled_from(_paths(tree)))
    mutated = _replace(tree, path, data.draw(VALUES))
    try:
        read_flex(mutated if isinstance(mutated, dict) else {"x": mutated})
    except PinflexError as exc:
        assert_one_line(exc)


@pytest.mark.parametrize("src", YAML, ids=lambda p: p.parent.name)
@given(data=st.data())
@SETTINGS
def test_robot_yaml_value_mutations(src: Path, tmp_path: Path, data: st.DataObject) -> None:
    import yaml

    tree = yaml.safe_load(src.read_text())
    path = data.draw(st.sampled_from(_paths(tree)))
    mutated = _replace(tree, path, data.draw(VALUES))
    p = tmp_path / "robot.yaml"
    p.write_text(yaml.safe_dump(mutated))
    _run(read_closures, p)


MATRICES = sorted(p for p in DATA.iterdir() if p.suffix in (".mtx", ".rb", ".hb", ".pch"))


@pytest.mark.parametrize("src", MATRICES, ids=lambda p: p.name)
@given(data=st.data())
@SETTINGS
def test_matrix_file_mutations(src: Path, tmp_path: Path, data: st.DataObject) -> None:
    p = tmp_path / src.name
    p.write_bytes(_mutate_bytes(src.read_bytes(), data))
    try:
        a = read_matrix(p, name="KAAX" if src.suffix == ".pch" else None)
    except PinflexError as exc:
        assert_one_line(exc)
    else:
        assert a.ndim == 2


@given(data=st.data())
@SETTINGS
def test_npz_mutations(tmp_path: Path, data: st.DataObject) -> None:
    k = np.eye(12) * 1e3
    spec = write_superelement(tmp_path / "a.npz", k, np.eye(12))
    raw = (tmp_path / str(spec)).read_bytes()
    p = tmp_path / "b.npz"
    p.write_bytes(_mutate_bytes(raw, data))
    try:
        read_matrix(p, name="K")
    except PinflexError as exc:
        assert_one_line(exc)


# ---------------------------------------------------------------- the named kinds


def test_binary_flex_toml(tmp_path: Path) -> None:
    p = tmp_path / "flex.toml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe garbage")
    with pytest.raises(InputFileError, match="flex.toml.*(binary|UTF-8)"):
        read_flex(p)


def test_latin1_robot_yaml(tmp_path: Path) -> None:
    p = tmp_path / "robot.yaml"
    p.write_bytes("closed_loop: []\nname_mot: ['mot\xe9']\n".encode("latin-1"))
    with pytest.raises(InputFileError, match="robot.yaml: not UTF-8"):
        read_closures(p)


def test_deeply_nested_toml(tmp_path: Path) -> None:
    p = tmp_path / "flex.toml"
    p.write_text("x = " + "[" * 100000 + "]" * 100000 + "\n")
    with pytest.raises(InputFileError, match="flex.toml: nested too deeply"):
        read_flex(p)


def test_deeply_nested_yaml(tmp_path: Path) -> None:
    p = tmp_path / "robot.yaml"
    p.write_text("closed_loop: " + "[" * 100000 + "]" * 100000 + "\n")
    # libyaml's loader refuses it by its own depth limit, the pure-Python one by recursion
    with pytest.raises(InputFileError, match=r"robot.yaml: (nested too deeply|not valid YAML "
                                             r"\(.*exceeded maximum nesting depth)"):
        read_closures(p)


@pytest.mark.parametrize("name", ["flex.toml", "robot.yaml", "robot.urdf"])
def test_directory_where_a_file_is_expected(tmp_path: Path, name: str) -> None:
    import pinflex

    d = tmp_path / "2prrr"
    shutil.copytree(ROBOTS / "2prrr", d)
    (d / name).unlink()
    (d / name).mkdir()
    with pytest.raises(InputFileError, match=f"{name}: is a directory"):
        pinflex.load(d)


def test_damaged_npz(tmp_path: Path) -> None:
    spec = write_superelement(tmp_path / "a.npz", np.eye(12), np.eye(12))
    raw = (tmp_path / str(spec)).read_bytes()
    (tmp_path / "a.npz").write_bytes(raw[: len(raw) // 2])
    from pinflex.io.matrices import load_superelement

    with pytest.raises(InputFileError, match="a.npz: not a valid npz file"):
        load_superelement("a.npz", tmp_path)


def test_huge_matrix_market_header(tmp_path: Path) -> None:
    p = tmp_path / "k.mtx"
    p.write_text("%%MatrixMarket matrix coordinate real general\n1000000 1000000 1\n1 1 1.0\n")
    with pytest.raises(InputFileError, match="k.mtx: a 1000000x1000000 matrix"):
        read_matrix(p)
