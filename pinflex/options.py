"""The analysis options: one frozen, hashable object that travels through the pipeline.

Every entry point (:func:`pinflex.modes`, :func:`pinflex.stiffness`,
:func:`pinflex.assemble_at`, :class:`pinflex.Analyzer`, :func:`pinflex.map`, the command
line) takes ``options=``; the keyword shortcuts users already call
(``modes(robot, beam="continuous")``) build one with :meth:`Options.merged`. The values are
validated once, here, with the same rules as flex.toml.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from pinflex.core.assembly import FORMULATIONS
from pinflex.core.autoreduce import ROUNDOFF, TOLERANCE
from pinflex.errors import ConfigError
from pinflex.io.package import BEAMS, LOCKED, MAX_STIFFNESS

AUTO = "auto"

JointStiffness = float | str  # [N/m or N m/rad], or "locked"


def check_count(value: object, what: str, minimum: int) -> int:
    """A whole number >= ``minimum`` (bool refused), or a ConfigError naming ``what``.

    Args:
        value: the value given (flex.toml, a keyword, a command-line option).
        what: how the user wrote the key, e.g. ``"--elements"`` or ``"links.arm.elements"``.
        minimum: the smallest valid value.
    """
    ok = isinstance(value, int) and not isinstance(value, bool)
    if isinstance(value, float) and value.is_integer():
        ok, value = True, int(value)
    if not ok or int(value) < minimum:  # type: ignore[call-overload]
        raise ConfigError(f"{what} = {value!r} must be a whole number >= {minimum}")
    return int(value)  # type: ignore[call-overload]


def check_reduce(value: object, what: str = "reduce") -> int | bool | str:
    """``"auto"``, ``False`` (the full mesh) or a whole number K >= 0 (None: ``"auto"``).

    Raises:
        ConfigError: anything else, naming the value and the valid choices.
    """
    if value is None or value == AUTO:
        return AUTO
    if value is False:
        return False
    ok = isinstance(value, int) and not isinstance(value, bool)
    if isinstance(value, float) and value.is_integer():
        ok, value = True, int(value)
    if not ok or int(value) < 0:  # type: ignore[call-overload]
        raise ConfigError(f"{what} = {value!r} is not valid; valid: \"auto\" (default), false "
                          f"(the full mesh) or a whole number >= 0 of fixed-interface modes "
                          f"per link (0: Guyan)")
    return int(value)  # type: ignore[call-overload]


MAX_TOLERANCE = 0.1
"""Largest ``tolerance``: a 10 % bound is already more than a model's own uncertainty."""


def check_tolerance(value: object, what: str = "tolerance") -> float:
    """A relative frequency error bound in [10 x ROUNDOFF, MAX_TOLERANCE] (None: the default).

    Raises:
        ConfigError: anything else, naming the value and the valid range.
    """
    if value is None:
        return TOLERANCE
    lo = 10.0 * ROUNDOFF  # below it the bound is the eigensolver's round-off
    v = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else math.nan
    if not (math.isfinite(v) and lo <= v <= MAX_TOLERANCE):
        raise ConfigError(f"{what} = {value!r} must be a relative frequency error from "
                          f"{lo:g} to {MAX_TOLERANCE:g} (default {TOLERANCE:g})")
    return v


def check_stiffness(joint: str, value: object, what: str = "stiffness") -> JointStiffness:
    """A joint stiffness: a finite number >= 0 [N/m or N m/rad] or ``"locked"``.

    0 means no stiffness (the joint is free), never locked.
    """
    if value == LOCKED:
        return LOCKED
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{what} of joint {joint!r} = {value!r} must be a number >= 0 "
                          f"[N/m or N m/rad] or \"locked\"")
    v = float(value)
    if not math.isfinite(v) or not 0 <= v <= MAX_STIFFNESS:
        raise ConfigError(f"{what} of joint {joint!r} = {value!r} must be a number from 0 "
                          f"(free) to {MAX_STIFFNESS:g} [N/m or N m/rad] or \"locked\"")
    return v


@dataclass(frozen=True)
class Options:
    """How to analyse: per-call overrides of flex.toml.

    Attributes:
        formulation: ``"exact"`` (passive joint coordinates kept) or ``"condensed"``
            (eliminated by strain-energy minimisation, the seed paper's eqs. 11-16, 19).
        beam: element kind for every flexible link (one of :data:`BEAMS`), or None for
            flex.toml's.
        elements: two-node elements per flexible link (>= 1), or None for flex.toml's.
        lumped: lumped instead of consistent beam mass.
        stiffness: extra joint stiffness, ``((joint, value), ...)`` sorted by joint; a value
            is [N/m or N m/rad] or ``"locked"``. Built from a mapping by :meth:`merged`.
        reduce: ``"auto"`` (default): every meshed flexible link reduced onto its
            attachment nodes (Craig-Bampton) with the fixed-interface modes the requested
            band needs, and an error bound per mode (:mod:`pinflex.core.autoreduce`);
            ``False``: the full mesh as given; a whole number K >= 0: Craig-Bampton with
            K fixed-interface modes per link (0: Guyan; ``False`` is not 0). None (not
            given) is the default. With the ``condensed`` formulation ``"auto"`` analyses
            the full mesh and a K is refused (:attr:`reduction`).
        tolerance: with ``reduce="auto"``, the bound on every requested mode's relative
            frequency error against the full mesh that the reduction keeps to (default
            1e-4; a larger one keeps fewer link modes: faster). Ignored otherwise.
    """

    formulation: str = "exact"
    beam: str | None = None
    elements: int | None = None
    lumped: bool = False
    stiffness: tuple[tuple[str, JointStiffness], ...] = field(default=())
    reduce: int | bool | str | None = AUTO
    tolerance: float = TOLERANCE

    def __post_init__(self) -> None:
        if self.formulation not in FORMULATIONS:
            raise ConfigError(f"formulation {self.formulation!r} is unknown; valid: "
                              f"{', '.join(FORMULATIONS)}")
        if self.beam is not None and self.beam not in BEAMS:
            raise ConfigError(f"beam {self.beam!r} is unknown; valid: {', '.join(BEAMS)}")
        if self.elements is not None:
            object.__setattr__(self, "elements", check_count(self.elements, "elements", 1))
        object.__setattr__(self, "reduce", check_reduce(self.reduce))
        object.__setattr__(self, "tolerance", check_tolerance(self.tolerance))
        if self.formulation == "condensed" and self.reduce != AUTO and self.reduce is not False:
            raise ConfigError(
                f"reduce = {self.reduce!r} with formulation 'condensed': a reduced link "
                f"changes the condensation equations (its fixed-interface modes change its "
                f"boundary forces) and its error bound does not hold for them; valid: "
                f"false or \"auto\" (both the full mesh), or formulation 'exact'")
        if not isinstance(self.lumped, bool):
            raise ConfigError(f"lumped = {self.lumped!r} must be true or false")
        st = self.stiffness
        items = st.items() if isinstance(st, Mapping) else st
        try:
            pairs = tuple(sorted((str(j), check_stiffness(str(j), v)) for j, v in items))
        except (TypeError, ValueError) as e:
            raise ConfigError(f"stiffness = {st!r} must map joint names to stiffness "
                              f"values") from e
        object.__setattr__(self, "stiffness", pairs)

    def _key(self) -> tuple[object, ...]:
        # reduce=False and reduce=0 are equal in Python (False == 0): not here.
        return (self.formulation, self.beam, self.elements, self.lumped, self.stiffness,
                type(self.reduce).__name__, self.reduce, self.tolerance)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Options) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def reduction(self) -> int | bool | str:
        """The reduction made: ``reduce``, but the full mesh for ``"auto"`` when condensed.

        The condensation equations ``H_i^T f_i = 0`` take each link's elastic force at a
        joint node; a Craig-Bampton link's reduced stiffness leaves out what its
        fixed-interface modes add to that force: the 2-PRRR's 6th condensed mode came
        out 186.8 Hz (stated bound 2e-6) where its mesh gives 165.8 Hz. With Guyan (K = 0)
        the equations are exact, but the reduction's error bound does not hold for them
        (the same mode: 28 % off, bound 24 %).
        """
        if self.formulation == "condensed" and self.reduce == AUTO:
            return False
        return self.reduce  # type: ignore[return-value]

    @property
    def reduce_key(self) -> tuple[str, int]:
        """:attr:`reduction` as a cache key that tells ``False`` (full mesh) from ``0``."""
        r = self.reduction
        if r is False:
            return ("full", 0)
        if r == AUTO:
            return ("auto", 0)
        return ("modes", int(r))

    @property
    def joint_stiffness(self) -> dict[str, JointStiffness]:
        """The extra joint stiffness as a dict {joint: [N/m or N m/rad] or "locked"}."""
        return dict(self.stiffness)

    def merged(self, **shortcuts: Any) -> Options:
        """These options with the keyword shortcuts that are not None applied on top.

        Args:
            **shortcuts: any field of :class:`Options`; ``stiffness`` may be a mapping.

        Raises:
            ConfigError: an unknown keyword (naming the valid ones) or an invalid value.
        """
        names = {f.name for f in fields(self)}
        unknown = sorted(set(shortcuts) - names)
        if unknown:
            raise ConfigError(f"unknown option {unknown[0]!r}; valid: {', '.join(sorted(names))}")
        given = {k: v for k, v in shortcuts.items() if v is not None}
        if "stiffness" in given:
            given["stiffness"] = {**self.joint_stiffness, **dict(given["stiffness"])}
        return replace(self, **given) if given else self


def make_options(options: Options | Mapping[str, Any] | None = None, **shortcuts: Any
                 ) -> Options:
    """``options`` (or the defaults) with the keyword shortcuts that are not None on top.

    Every entry point takes its ``options`` through here, as an :class:`Options` or as a
    mapping of its fields (``{"tolerance": 1e-3, "elements": 10}``, what a script reads
    from a file), the latter checked as :meth:`Options.merged` checks its keywords.

    Raises:
        ConfigError: ``options`` of another type, an unknown field (naming the valid
            ones) or an invalid value.
    """
    if options is None or isinstance(options, Options):
        base = options or Options()
    elif isinstance(options, Mapping):
        base = Options().merged(**{str(k): v for k, v in options.items()})
    else:
        valid = ", ".join(f.name for f in fields(Options))
        raise ConfigError(f"options = {options!r} must be a pinflex.Options or a mapping of "
                          f"its fields ({valid})")
    return base.merged(**shortcuts)
