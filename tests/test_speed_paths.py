"""The fast paths of repeated analyses give the answers of a fresh analysis, within the
error estimate they state.

References: pinflex's own full mesh (reduce=False, validated against OpenSeesPy and
closed forms elsewhere) and a fresh :func:`pinflex.modes` at the same pose; what is
checked is an invariant (|f / f_full - 1| <= error_estimate; the answer at a pose does
not depend on the poses analysed before), not a copied value.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import pinflex
from pinflex.core.autoreduce import CAP, TOLERANCE
from pinflex.errors import ConfigError

POSES = {
    "stewart": [{"mot_1": 0.01, "mot_2": -0.015, "mot_4": 0.02}, {"mot_3": -0.02},
                {"mot_1": -0.01, "mot_5": 0.01, "mot_6": 0.015}],
    "fivebar": [{"mot1": 0.1, "mot2": -0.12}, {"mot1": -0.15, "mot2": 0.05},
                {"mot1": 0.0, "mot2": 0.14}],
}


def _within(res: pinflex.ModalResult, full: pinflex.ModalResult) -> None:
    err = np.abs(res.frequencies_hz / full.frequencies_hz - 1)
    assert np.all(err <= res.error_estimate + 1e-12), (err, res.error_estimate)
    assert np.all(res.error_estimate <= TOLERANCE)


@pytest.mark.parametrize("name", ["stewart", "fivebar"])
def test_analyzer_poses_equal_fresh_analyses(name: str) -> None:
    """An Analyzer's pose gives a fresh analysis' numbers (history-free: maps do not
    depend on their chunking), within its estimate of the full mesh."""
    robot = pinflex.load(name)
    an = pinflex.Analyzer(robot, n=10, elements=10)
    for pose in POSES[name]:
        res = an.modes(pose)
        fresh = pinflex.modes(pinflex.load(name), pose, n=10, elements=10)
        np.testing.assert_allclose(res.frequencies_hz, fresh.frequencies_hz, rtol=1e-12)
        np.testing.assert_allclose(res.error_estimate, fresh.error_estimate, rtol=1e-9)
        _within(res, pinflex.modes(robot, pose, n=10, elements=10, reduce=False))


def test_many_modes_grow_beyond_the_first_cap() -> None:
    """More modes than the first CAP fixed-interface modes per link can carry: the band
    and the bound grow the reduction, and the bound still holds."""
    robot = pinflex.load("fivebar")
    res = pinflex.modes(robot, n=40, elements=20)
    full = pinflex.modes(robot, n=40, elements=20, reduce=False)
    _within(res, full)
    kept = [b.n_internal for b in res.assembly.structure.beams if b.reduction is not None]
    assert max(kept) > CAP


def test_equal_links_share_one_craig_bampton_family() -> None:
    """The 6-UPS legs are equal in their own axes: one reduction for all of them, the
    same numbers as a reduction of each (regression check of the sharing, exact)."""
    from pinflex.core.families import craig_bampton_family

    robot = pinflex.load("stewart")
    res = pinflex.modes(robot, n=6, elements=10)
    keys = [k for k in robot.cache if isinstance(k, tuple) and k[0] == "craig-bampton family"]
    n_reduced = sum(b.reduction is not None for b in res.assembly.structure.beams)
    assert 1 <= len(keys) < n_reduced
    # keyed by what the legs' matrices are made of (link_matrices_key), not by a digest of
    # their bytes (45 us a leg)
    assert all(k[-1][0] == "made from" and k[-1][1][0] == "straight link matrices"
               for k in keys)
    b = next(b for b in res.assembly.structure.beams if b.reduction is not None)
    shared = robot.cache[keys[0]]
    K, M = shared[0], shared[1]
    cache: dict[object, object] = {}
    first = craig_bampton_family(K, M, list(range(12)), cache)
    assert craig_bampton_family(K.copy(), M.copy(), list(range(12)), cache) is first
    alone = craig_bampton_family(K, M, list(range(12)))
    for x, y in zip(first[:3], alone[:3], strict=True):
        np.testing.assert_array_equal(x, y)
    assert not first[0].flags.writeable
    assert b.local_K is not None and not b.local_K.flags.writeable


def test_first_trial_is_sized_at_the_reference_pose() -> None:
    """The first eigensolve keeps the link modes the bound predicted at the reference
    pose (fewer than the CAP assembled on the 6-UPS), the answer still within its bound
    of the full mesh, and the same whether the reference pose was analysed first."""
    robot = pinflex.load("stewart")
    pose = POSES["stewart"][0]
    res = pinflex.modes(robot, pose, n=10, elements=10)
    sizing = [v for k, v in robot.cache.items() if isinstance(k, tuple)
              and k[0] == "auto sizing"]
    assert len(sizing) == 1 and sizing[0]
    assert max(sizing[0].values()) < CAP  # a smaller eigenproblem than all CAP modes
    _within(res, pinflex.modes(robot, pose, n=10, elements=10, reduce=False))
    other = pinflex.load("stewart")
    pinflex.modes(other, n=10, elements=10)  # the reference pose first
    again = pinflex.modes(other, pose, n=10, elements=10)
    np.testing.assert_allclose(again.frequencies_hz, res.frequencies_hz, rtol=1e-12)


def test_truncations_keep_repeated_link_modes_whole() -> None:
    """A round tube's fixed-interface modes come in pairs whose basis is round-off: no
    truncation keeps half a pair (it made the five-bar's mode 1 differ by 1.2e-7 between
    two OpenBLAS kernels, OPENBLAS_CORETYPE=Haswell or not)."""
    from pinflex.analysis import reduction_sizing
    from pinflex.core.families import whole_clusters

    w = np.array([1.0, 1.0, 2.0, 3.0, 3.0 * (1 + 1e-9), 3.0, 4.0])
    assert [whole_clusters(w, k) for k in range(8)] == [0, 2, 2, 3, 6, 6, 6, 7]
    robot = pinflex.load("fivebar")
    res = pinflex.modes(robot, n=3)
    sizing = reduction_sizing(robot, 3, pinflex.Options())
    assert sizing
    for b in res.assembly.structure.beams:
        assert b.reduction is not None
        w = b.reduction.omega2
        assert whole_clusters(w, b.n_internal) == b.n_internal
        assert whole_clusters(w, sizing[b.name]) == sizing[b.name]


def test_tolerance_trades_accuracy_for_size() -> None:
    """``tolerance`` is the bound the automatic reduction keeps to: 1e-3 keeps fewer link
    modes than the default 1e-4 (a smaller eigenproblem), and every mode stays within the
    bound it states of the full mesh (reference: pinflex's full mesh, reduce=False)."""
    robot = pinflex.load("stewart")
    pose = POSES["stewart"][1]
    full = pinflex.modes(robot, pose, n=10, elements=10, reduce=False)
    tight = pinflex.modes(robot, pose, n=10, elements=10)
    loose = pinflex.modes(robot, pose, n=10, elements=10, tolerance=1e-3)
    assert loose.assembly.n < tight.assembly.n
    err = np.abs(loose.frequencies_hz / full.frequencies_hz - 1)
    assert np.all(err <= loose.error_estimate + 1e-12)
    assert np.all(loose.error_estimate <= 1e-3)
    assert float(loose.error_estimate.max()) > TOLERANCE  # it did use the room given
    again = pinflex.modes(robot, pose, n=10, elements=10)  # sizings cached per tolerance
    np.testing.assert_array_equal(again.frequencies_hz, tight.frequencies_hz)


@pytest.mark.parametrize("bad", [0, -1e-3, 0.5, float("nan"), True, "1e-3"])
def test_tolerance_out_of_range_is_refused(bad: object) -> None:
    with pytest.raises(ConfigError, match=r"tolerance = .* must be a relative "
                                                  r"frequency error from 1e-07 to 0\.1"):
        pinflex.Options(tolerance=bad)  # type: ignore[arg-type]


def test_tolerance_on_the_command_line() -> None:
    import subprocess
    import sys

    ok = subprocess.run([sys.executable, "-m", "pinflex", "modes", "fivebar", "-n", "3",
                         "--tolerance", "1e-3", "--json"], capture_output=True, text=True,
                        timeout=300)
    assert ok.returncode == 0, ok.stderr
    import json

    out = json.loads(ok.stdout)
    assert len(out["modes"]) == 3 and max(out["error_estimate"]) <= 1e-3
    bad = subprocess.run([sys.executable, "-m", "pinflex", "modes", "fivebar",
                          "--tolerance", "2"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "pinflex: error: tolerance = 2.0 must be a relative frequency error from 1e-07 to "
        "0.1 (default 0.0001)"]


def test_equal_links_are_sized_alike() -> None:
    """The 6-UPS's legs are equal links: they keep equal modes, so its repeated
    frequencies stay repeated (with n=10 the band ends inside its 6-fold 211 Hz cluster,
    and the solver's pick of vectors there once sized the legs apart: the 204.8 Hz pair
    split by 8.5e-6). Reference: the robot's symmetry."""
    from pinflex.analysis import reduction_sizing

    robot = pinflex.load("stewart")
    res = pinflex.modes(robot, n=10)
    sizing = reduction_sizing(robot, 10, pinflex.Options())
    assert sizing
    assert len({sizing[f"lower_{i}"] for i in range(1, 7)}) == 1
    assert len({sizing[f"upper_{i}"] for i in range(1, 7)}) == 1
    f = res.frequencies_hz
    np.testing.assert_allclose(f[1], f[0], rtol=1e-9)
    np.testing.assert_allclose(f[5], f[4], rtol=1e-9)


def test_equal_links_share_their_local_matrices() -> None:
    """The bundled 6-UPS's twelve leg tubes (lower and upper alike: 4 elements of
    0.108 m, one section and material) are one element mesh built once, value-keyed in
    the Robot's cache; a link of other lengths gets its own."""
    from pinflex.core.assembly.links import local_link_matrices

    robot = pinflex.load("stewart")
    pinflex.modes(robot, n=4)
    keys = [k for k in robot.cache if isinstance(k, tuple) and k[0] == "straight link matrices"]
    assert len(keys) == 1
    lower = [b for b in pinflex.modes(robot, n=4, reduce=False).assembly.structure.beams
             if b.name.startswith("lower")]
    a = local_link_matrices(lower[0], robot.cache)
    b = local_link_matrices(lower[1], robot.cache)
    assert a[0] is b[0] and not a[0].flags.writeable  # one read-only pair, shared
    stretched = dataclasses.replace(lower[0], local_K=None, local_M=None,
                                    nodes=lower[0].nodes * 1.01)
    K, _ = local_link_matrices(stretched, robot.cache)
    assert K is not a[0] and not np.array_equal(K, a[0])


#: What ``import pinflex`` must not import: each is needed by one feature only, and costs a
#: one-off analysis (a CLI call) its import time when imported eagerly (measured with
#: ``python -X importtime``, development machine: scipy.optimize 0.1-0.4 s, tqdm 0.03-0.05 s,
#: asyncio 0.02 s; the viewer, plotting, Dask and table modules more).
LAZY = ("scipy.optimize", "tqdm", "asyncio", "trimesh", "yourdfpy", "meshcat", "matplotlib",
        "xarray", "pandas", "dask", "sectionproperties", "openseespy")


def test_import_pinflex_leaves_feature_modules_unimported() -> None:
    """``import pinflex`` imports what every analysis needs, not what maps (mode tracking,
    the progress bar, Dask), the viewer or the readers of meshes need."""
    code = ("import sys, pinflex; print(' '.join(m for m in " + repr(LAZY)
            + " if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert proc.stdout.split() == []


def test_import_pinflex_restores_the_garbage_collector_as_found() -> None:
    """``import pinflex`` holds the cyclic collector off while it imports (pinflex/__init__.py)
    and leaves it as it found it: on stays on, off stays off, and the package keeps no name
    of it. With the collector on, what the imports made waits with the oldest objects (the
    middle generation is empty: no collection of the young one ran or is due at once);
    objects frozen before stay frozen. The ``pinflex`` command freezes the imported
    objects, ``main`` does not."""
    code = """
import gc, sys
on = sys.argv[1] != "off"
(gc.enable if on else gc.disable)()
frozen = []
if sys.argv[1] == "frozen":
    frozen = [[] for _ in range(10)]
    gc.freeze()
before = gc.get_freeze_count()
import pinflex
if sys.argv[1] == "on":
    assert len(gc.get_objects(generation=1)) < 1000, len(gc.get_objects(generation=1))
    assert gc.get_count()[0] < gc.get_threshold()[0], gc.get_count()
assert (gc.get_freeze_count() > 0) is (before > 0), (before, gc.get_freeze_count())
gc.unfreeze()
import pinflex.cli
assert gc.isenabled() is on, gc.isenabled()
assert not hasattr(pinflex, "_gc") and not hasattr(pinflex, "_collecting")
assert gc.get_freeze_count() == 0
assert pinflex.cli.main(["robots"]) == 0 and gc.get_freeze_count() == 0
sys.argv = ["pinflex", "robots"]
assert pinflex.cli.command() == 0 and gc.get_freeze_count() > 0
"""
    for state in ("on", "off", "frozen"):
        proc = subprocess.run([sys.executable, "-c", code, state], capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert "fivebar" in proc.stdout.split()


def test_a_pinocchio_model_is_analysed_without_the_urdf_reader() -> None:
    """A user's Pinocchio objects go through no URDF reader: yourdfpy and trimesh (0.4-0.55
    s of a new process, bench_speed) and scipy.optimize stay unimported."""
    code = """
import sys
import pinocchio as pin
import pinflex
from pinflex.robot.bundled import find_bundled
urdf = str(find_bundled("fivebar") / "robot.urdf")
model = pin.buildModelFromUrdf(urdf)
fa = model.frames[model.getFrameId("dummy")]
fb = model.frames[model.getFrameId("tool")]
loop = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, fa.parentJoint,
                                fa.placement, fb.parentJoint, fb.placement, pin.LOCAL)
robot = pinflex.from_pinocchio(model, [loop], flex=str(find_bundled("fivebar") / "flex.toml"))
res = pinflex.modes(robot, n=3)
print(' '.join(m for m in LAZY if m in sys.modules))
""".replace("LAZY", repr(LAZY))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == []


def test_a_map_logged_to_a_file_does_not_import_asyncio() -> None:
    """The progress bar written to a log (stderr not a terminal) imports tqdm's text bar
    only: tqdm.contrib (the terminal's log redirection) imports asyncio, 60 ms of a first
    map (measured with cProfile on the five-bar's 144 poses)."""
    code = """
import sys
import pinflex
m = pinflex.map("fivebar", grid={"mot1": [0.0, 0.05]}, n=2, progress=True)
assert m.ok.all()
print("asyncio" in sys.modules, "tqdm" in sys.modules)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["False", "True"]
    assert "pinflex map" in proc.stderr  # the bar was drawn, as lines
