"""Mode shapes of automatically reduced links, expanded back to the mesh they came from.

Reference: the same robot analysed on its full mesh (``reduce=False``): Craig-Bampton is a
Galerkin projection of that mesh, so the expanded shapes converge to its shapes; the
tolerance sits above what is measured here (<= 2e-3 of the largest displacement).
"""

from __future__ import annotations

import numpy as np
import pytest

import pinflex
from pinflex.viz import mode_frames


def _beams(res: pinflex.ModalResult, k: int) -> np.ndarray:
    lm = res.link_motions(k)
    return np.concatenate([m.displacements.ravel() for m in lm.values() if m.kind == "beam"])


@pytest.mark.parametrize("name", ["fivebar", "stewart"])
def test_reduced_links_are_drawn_with_their_interior_motion(name: str) -> None:
    robot = pinflex.load(name)
    auto = pinflex.modes(robot, n=10)
    full = pinflex.modes(robot, n=10, reduce=False)
    assert any(b.n_internal for b in auto.assembly.structure.beams)  # something was reduced
    f = full.frequencies_hz
    gap = np.diff(f) / f[1:]
    single = [k for k in range(1, 11)  # a shape in a double mode is any of its pair's
              if (k == 1 or gap[k - 2] > 1e-3) and (k == f.size or gap[k - 1] > 1e-3)]
    assert len(single) >= 2
    for k in single:
        a, b = _beams(auto, k), _beams(full, k)
        assert a.shape == b.shape  # the full mesh's nodes, not only the attachment nodes
        s = np.sign(a @ b)
        assert np.abs(s * a - b).max() <= 5e-3 * np.abs(b).max(), k
        # the default drawing amplitude follows from the shape: the same picture
        fa, fb = mode_frames(auto, k, robot=robot), mode_frames(full, k, robot=robot)
        assert fa.amplitude == pytest.approx(fb.amplitude, rel=1e-2), k


def test_finely_meshed_links_reduced_by_sparse_lanczos() -> None:
    """A link meshed finely (100 elements: 594 interior DOFs, above the dense threshold)
    keeps its first fixed-interface modes from a sparse shift-invert solve instead of a
    dense eigendecomposition of its whole interior (minutes at 2 000 elements), and
    residual vectors beside the modes its band needs, as a coarser mesh's links do: the
    model is as small as the bundled mesh's (59 DOFs at n=10, where modes alone kept 71).
    Reference: the same mesh unreduced (reduce=False); each frequency is within the error
    estimate the result states."""
    from pinflex.core.families import FAMILY_MAX

    robot = pinflex.load("fivebar")
    auto = pinflex.modes(robot, n=10, elements=100)
    full = pinflex.modes(robot, n=10, elements=100, reduce=False)
    fam = [b for b in auto.assembly.structure.beams if b.reduction is not None]
    assert fam and all(b.reduction.omega2.size <= FAMILY_MAX for b in fam)
    assert all(b.reduction.V is not None and b.reduction.omega2.size > 0 for b in fam)
    assert auto.dofs == pinflex.modes(robot, n=10).dofs == 59
    rel = np.abs(auto.frequencies_hz / full.frequencies_hz - 1.0)
    assert np.all(rel <= auto.error_estimate), (rel, auto.error_estimate)


def test_finely_meshed_links_keep_residual_vectors() -> None:
    """The 6-UPS meshed finely (100 elements per leg link, 7206 DOFs) gets the model its
    bundled mesh gets: no fixed-interface mode and 5 residual vectors per link, made from
    the sparse family's K_ii solves (138 DOFs; modes alone kept 150, 30 times
    less accurate: 2.2e-5 against 6.9e-7 measured). Reference: the same mesh unreduced;
    each frequency within its stated bound, give or take the reference's own round-off,
    measured as the split of the home pose's first pair (double by symmetry; its sparse
    solve splits it by 5e-8)."""
    robot = pinflex.load("stewart")
    auto = pinflex.modes(robot, n=8, elements=100)
    full = pinflex.modes(robot, n=8, elements=100, reduce=False)
    fam = [b for b in auto.assembly.structure.beams if b.reduction is not None]
    assert fam and all(b.reduction.static is not None and b.reduction.V is not None
                       and b.n_internal == 5 for b in fam)
    assert auto.dofs == pinflex.modes(robot, n=8).dofs == 138
    f = full.frequencies_hz
    noise = abs(f[1] - f[0]) / f[0]
    assert noise < 1e-6  # the pair is a pair
    rel = np.abs(auto.frequencies_hz / f - 1.0)
    assert np.all(rel <= auto.error_estimate + 2 * noise), (rel, auto.error_estimate, noise)
    assert rel.max() <= 2e-6
