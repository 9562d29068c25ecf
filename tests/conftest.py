"""Shared fixtures and helpers of the pinflex test suite.

Helpers (plain functions, importable as ``from conftest import ...`` since pytest puts
this directory on sys.path):

* :func:`straight_beam` builds a one-beam :class:`~pinflex.core.structure.Structure` from the core
  API (no Pinocchio), clamped or pinned by joints and closures.
* :func:`direction_energy` splits a mode's kinetic energy by displacement direction, to
  pick axial, torsion and bending modes of a 3-D analysis by their shape.
* :func:`require` gives a test its reference tool (OpenSeesPy, Chromium, ../shared): absent,
  the test is skipped, but with ``CI=true`` it FAILS (a lost validation is not green).
"""

from __future__ import annotations

import importlib
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp

from pinflex.core import joints as J  # noqa: N812
from pinflex.core.inertia import Inertia
from pinflex.core.structure import GROUND, Attachment, Beam, Joint, RigidBody, Structure

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "robots"
SHARED = Path(__file__).resolve().parents[2] / "shared"
THIRD_PARTY = SHARED / "third_party" / "example-parallel-robots" / "robots"
CI = os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def require(what: str | Path, *, program: bool = False, module_level: bool = False) -> Any:
    """A test's reference tool, or skip (fail with ``CI=true``) when it is missing.

    Args:
        what: a module name (``"openseespy.opensees"``: the module is returned), a path
            (``THIRD_PARTY``: returned when it exists), or with ``program=True`` the names of
            an executable separated by ``|`` (``"chromium|chromium-browser"``: its path).
        program: look ``what`` up on PATH.
        module_level: called at a test module's top level.
    """
    if isinstance(what, Path):
        found: Any = what if what.exists() else None
    elif program:
        found = next((p for n in what.split("|") if (p := shutil.which(n))), None)
    else:
        try:
            found = importlib.import_module(what)
        except ImportError:
            found = None
    if found is None:
        msg = f"reference tool missing: {what}"
        if CI:
            pytest.fail(f"{msg} (CI=true: a test whose reference is missing fails)",
                        pytrace=False)
        pytest.skip(msg, allow_module_level=module_level)
    return found


@pytest.fixture(scope="session", autouse=True)
def _urdf_cache(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The suite keeps URDF facts and mesh sections in its own cache directory (its child
    processes too), never in the user's; every test that loads a URDF twice reads it from
    there (tests that count cuts or solves use one of their own)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PINFLEX_CACHE_DIR", str(tmp_path_factory.mktemp("urdf-cache")))
        yield


@pytest.fixture(scope="session")
def robots_dir() -> Path:
    return ROBOTS


@pytest.fixture(scope="session")
def third_party_dir() -> Path:
    return require(THIRD_PARTY)


def fixed_joint(name: str, parent: str, child: str, point) -> Joint:
    p = np.asarray(point, dtype=float)
    return Joint(name, Attachment(parent, p), Attachment(child, p.copy()), J.fixed(),
                 np.zeros(0), "fixed")


def point_mass(name: str, point, mass: float) -> RigidBody:
    p = np.asarray(point, dtype=float)
    return RigidBody(name, p, (Inertia(name, mass, p.copy(), np.zeros((3, 3))),))


def beam_nodes(length: float, n: int, direction=(1.0, 0.0, 0.0), start=(0.0, 0.0, 0.0)):
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    s = np.linspace(0.0, length, n + 1)
    return np.asarray(start, dtype=float)[None, :] + s[:, None] * d[None, :]


def straight_beam(section, material, length: float, n: int, support: str = "cantilever",
                  theory: str = "euler", tip_mass: float | None = None,
                  mass_model: str = "consistent") -> Structure:
    """A beam along +x, ``n`` elements.

    support: "cantilever" (clamped at x = 0), "clamped-clamped" (a '6d' closure to the
        ground at x = L), or "free-free" (hung on the ground by a free joint).
    tip_mass: a point mass [kg] welded at x = L (no rotary inertia).
    """
    nodes = beam_nodes(length, n)
    b = Beam("beam", nodes, section, material, theory, np.array([0.0, 0.0, 1.0]),
             mass_model=mass_model)
    o = np.zeros(3)
    end = nodes[-1].copy()
    if support == "free-free":
        joints = [Joint("float", Attachment(GROUND, o), Attachment("beam", o), J.free(),
                        np.zeros(6), "free")]
    else:
        joints = [fixed_joint("clamp", GROUND, "beam", o)]
    closures = ()
    if support == "clamped-clamped":
        from pinflex.core.structure import Closure

        closures = (Closure("end", Attachment("beam", end), Attachment(GROUND, end), "6d"),)
    rigid = ()
    if tip_mass is not None:
        rigid = (point_mass("tip", end, tip_mass),)
        joints.append(fixed_joint("weld", "beam", "tip", end))
    return Structure((b,), rigid, tuple(joints), closures)


def direction_energy(assembly, shapes) -> np.ndarray:
    """(n_modes, 6) fraction of each mode's kinetic energy in ux, uy, uz, rx, ry, rz of the
    beam nodes and rigid bodies (diagonal blocks of the raw mass matrix, direction by
    direction; cross terms between directions are ignored)."""
    x = assembly.T @ shapes
    M = sp.csr_matrix(assembly.M_raw)
    n_raw = M.shape[0]
    lay = assembly.layout
    is_disp = np.zeros(n_raw, dtype=bool)
    direction = np.full(n_raw, -1)
    for name, off in lay.beam_offset.items():
        for i in range(lay.beam_nodes[name]):
            idx = off + 6 * i + np.arange(6)
            is_disp[idx] = True
            direction[idx] = np.arange(6)
    for off in lay.rigid_offset.values():
        idx = off + np.arange(6)
        is_disp[idx] = True
        direction[idx] = np.arange(6)
    out = np.zeros((x.shape[1], 6))
    for d in range(6):
        idx = np.flatnonzero(direction == d)
        Md = M[idx][:, idx]
        xd = x[idx]
        out[:, d] = np.einsum("im,im->m", xd, Md @ xd)
    tot = out.sum(axis=1, keepdims=True)
    return out / np.where(tot > 0, tot, 1.0)
