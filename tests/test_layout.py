"""The layout's rules, checked: the numerical core imports numpy and scipy only; caches
are keyed by value (the same call gives the same numbers whatever ran before)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import pinflex
from pinflex.core.cache import BoundedCache

ROOT = Path(__file__).resolve().parents[1]


def test_core_imports_no_adapter() -> None:
    """Importing every module of pinflex.core pulls in neither Pinocchio, meshcat nor matplotlib."""
    # pinflex/__init__.py (the curated API) imports the adapters: stand in for it with a
    # bare package, so that what is imported is what the core itself imports.
    code = (
        "import json, pkgutil, importlib, sys, types\n"
        f"p = types.ModuleType('pinflex'); p.__path__ = [{str(ROOT / 'pinflex')!r}]\n"
        "sys.modules['pinflex'] = p\n"
        "import pinflex.core as c\n"
        "mods = [m.name for m in pkgutil.walk_packages(c.__path__, 'pinflex.core.')]\n"
        "for m in mods: importlib.import_module(m)\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in "
        "('pinocchio', 'meshcat', 'matplotlib'))\n"
        "print(json.dumps({'mods': mods, 'bad': bad}))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True, cwd=ROOT)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert len(got["mods"]) >= 15  # the core's modules were all found and imported
    assert got["bad"] == []


def test_bounded_cache_evicts_least_recent() -> None:
    c = BoundedCache(2)
    c["a"], c["b"] = 1, 2
    assert c["a"] == 1  # a is now the most recent
    c["c"] = 3
    assert list(c) == ["a", "c"]
    assert c.get("a") == 1 and c.get("b", -1) == -1  # get marks it recent too
    c["d"] = 4
    assert list(c) == ["a", "d"]


def test_same_call_same_numbers_whatever_ran_before() -> None:
    """Pose B after pose A and other options equals pose B on a fresh robot (1e-12)."""
    fresh = pinflex.load("fivebar")
    poses = fresh.flex.poses
    names = list(poses)
    b = names[-1]
    ref = pinflex.modes(fresh, b, n=6, reduce=2).frequencies_hz
    r = pinflex.load("fivebar")
    r.cache.maxsize = 3  # force evictions in between
    pinflex.modes(r, names[0], n=6)
    pinflex.modes(r, names[0], n=6, reduce=3, elements=7)
    pinflex.modes(r, b, n=6, beam="timoshenko")
    pinflex.modes(r, b, n=6, reduce=0)
    got = pinflex.modes(r, b, n=6, reduce=2).frequencies_hz
    np.testing.assert_allclose(got, ref, rtol=1e-12)
    # and the full mesh, after a reduced run, is the full mesh of a fresh robot
    full_fresh = pinflex.modes(pinflex.load("fivebar"), b, n=6).frequencies_hz
    np.testing.assert_allclose(pinflex.modes(r, b, n=6).frequencies_hz, full_fresh, rtol=1e-12)


def test_every_subpackage_travels_in_the_wheel() -> None:
    """pyproject.toml lists the packages explicitly (robots/ is mapped to pinflex.robots):
    a subpackage missing there would be missing from ``pip install .`` (CI) though the
    editable install of a developer finds it."""
    from pathlib import Path

    import tomllib

    root = Path(__file__).resolve().parents[1]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {".".join(p.parent.relative_to(root).parts)
             for p in (root / "pinflex").rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)
