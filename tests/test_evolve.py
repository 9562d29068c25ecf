"""``core.structure.evolve``: the object ``dataclasses.replace`` makes, without ``__init__``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import pinflex
from pinflex.core.structure import evolve
from pinflex.options import Options


def _same(a: object, b: object) -> bool:
    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not np.array_equal(x, y):
                return False
        elif x is not y and x != y:
            return False
    return True


def test_evolve_is_replace_on_a_reduced_beam() -> None:
    beam = next(b for b in pinflex.modes(pinflex.load("stewart"), n=4).assembly.structure.beams
                if b.reduction is not None)
    nodes = beam.nodes + 1.0
    new = evolve(beam, nodes=nodes, n_internal=2)
    assert _same(new, dataclasses.replace(beam, nodes=nodes, n_internal=2))
    assert new.nodes is nodes and beam.nodes is not nodes  # the original is untouched
    red = evolve(beam.reduction, C=beam.reduction.C[:1])
    assert _same(red, dataclasses.replace(beam.reduction, C=beam.reduction.C[:1]))


def test_evolve_refuses_what_replace_would_check() -> None:
    beam = pinflex.modes(pinflex.load("fivebar"), n=2).assembly.structure.beams[0]
    with pytest.raises(TypeError, match="no field 'mass'"):
        evolve(beam, mass=1.0)
    with pytest.raises(TypeError, match="__post_init__"):
        evolve(Options(), elements=3)  # Options validates in __post_init__


def test_evolve_refuses_slots_and_the_module_has_no_cached_attributes() -> None:
    """evolve copies the instance dictionary: a class with slots is refused, and no value
    type of core.structure caches a derived attribute (it would be copied stale)."""
    import functools

    from pinflex.core import structure

    @dataclasses.dataclass(frozen=True, slots=True)
    class Slotted:
        x: int

    with pytest.raises(TypeError, match="slots"):
        evolve(Slotted(1), x=2)
    for cls in vars(structure).values():
        if isinstance(cls, type) and dataclasses.is_dataclass(cls):
            assert not any(isinstance(v, functools.cached_property)
                           for v in vars(cls).values()), cls.__name__
