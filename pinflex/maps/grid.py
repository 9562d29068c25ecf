"""Grids of poses for maps: parsing ``NAME=start:stop:count,...`` and checking value arrays.

A grid is an ordered mapping {axis name: 1-D array of values}; the poses are the Cartesian
product, the last axis varying fastest (C order, as ``numpy.meshgrid(..., indexing="ij")``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pinflex.errors import ConfigError

FloatArray = NDArray[np.float64]

PLATFORM_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
"""Axes of a task-space grid: a frame's world position [m] and roll-pitch-yaw angles [rad]."""

MAX_COUNT = 1_000_000
"""Most values on one axis of a grid written as start:stop:count."""

MAX_POSES = 100_000_000
"""Most poses in one map (the Cartesian product of its axes); map a larger grid in parts."""


def parse_grid(text: str, what: str = "--grid") -> dict[str, FloatArray]:
    """Parse ``"mot1=-0.2:0.2:21,mot2=-0.2:0.2:21"`` into {name: values}.

    Each item is ``NAME=start:stop:count`` (``count`` equally spaced values from ``start`` to
    ``stop`` included) or ``NAME=value`` (one value).

    Args:
        text: the grid specification.
        what: the option name, for messages.

    Returns:
        {name: (count,) values}, in the order written.

    Raises:
        ConfigError: empty text, a malformed item, a repeated name, a count < 1 or above
            :data:`MAX_COUNT`, a reversed or zero-width range, a range too wide or too
            narrow for ``count`` distinct finite values; one line naming the item.

    """
    if not text or not text.strip():
        raise ConfigError(f"{what} is empty: give NAME=start:stop:count[,NAME=...]")
    out: dict[str, FloatArray] = {}
    for raw in text.split(","):
        item = raw.strip()
        if not item:
            raise ConfigError(f"{what} {text!r}: an empty item (two commas, or a trailing comma)")
        if "=" not in item:
            raise ConfigError(f"{what}: {item!r} is not NAME=start:stop:count")
        name, spec = (s.strip() for s in item.split("=", 1))
        if not name:
            raise ConfigError(f"{what}: {item!r} has no name before '='")
        if not name.isprintable():
            raise ConfigError(f"{what}: {name!r} is not a name (a control character)")
        if name in out:
            raise ConfigError(f"{what}: {name!r} is given twice")
        parts = [p.strip() for p in spec.split(":")]
        if len(parts) == 1:
            out[name] = np.array([_number(parts[0], name, what)])
            continue
        if len(parts) != 3:
            raise ConfigError(f"{what}: {name}={spec!r} is not start:stop:count")
        start, stop = _number(parts[0], name, what), _number(parts[1], name, what)
        try:
            count = int(parts[2])
        except ValueError:
            raise ConfigError(
                f"{what}: {name}: count {parts[2]!r} is not a whole number"
            ) from None
        out[name] = axis_values(name, start, stop, count, what)
    return out


def _number(s: str, name: str, what: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise ConfigError(f"{what}: {name}: {s!r} is not a number") from None
    if not math.isfinite(v):
        raise ConfigError(f"{what}: {name}: {s!r} is not a finite number")
    return v


def axis_values(name: str, start: float, stop: float, count: int, what: str = "grid") -> FloatArray:
    """``count`` values from ``start`` to ``stop`` included, checked.

    Raises:
        ConfigError: count < 1 or > :data:`MAX_COUNT`, stop < start (reversed), start ==
            stop with count > 1, or a range that does not split into ``count`` distinct
            finite values (wider than the largest float, or narrower than ``count`` floats).

    """
    if count < 1:
        raise ConfigError(f"{what}: {name}: count {count} must be >= 1 (the grid would be empty)")
    if count > MAX_COUNT:
        raise ConfigError(f"{what}: {name}: count {count} is more than {MAX_COUNT} values on "
                          f"one axis")
    if stop < start:
        raise ConfigError(
            f"{what}: {name}: range {start:g}:{stop:g} is reversed (stop < start): "
            f"write {stop:g}:{start:g}"
        )
    if count > 1 and stop == start:
        raise ConfigError(
            f"{what}: {name}: range {start:g}:{stop:g} is empty but count is {count}: "
            f"write {name}={start:g} for one value"
        )
    if count == 1 and stop != start:
        raise ConfigError(
            f"{what}: {name}: count 1 with start {start:g} != stop {stop:g}: "
            f"write {name}={start:g} for one value, or a count >= 2"
        )
    with np.errstate(over="ignore", invalid="ignore"):
        v = np.linspace(start, stop, count)
    if not np.all(np.isfinite(v)) or np.any(np.diff(v) <= 0):
        raise ConfigError(f"{what}: {name}: range {start:g}:{stop:g} does not split into "
                          f"{count} distinct finite values")
    return v


def check_axes(
    grid: Mapping[str, ArrayLike], valid: Iterable[str], what: str, kind: str
) -> dict[str, FloatArray]:
    """Check a grid given as arrays: known names, 1-D, finite, non-empty, increasing.

    Args:
        grid: {name: values}.
        valid: the allowed names.
        what: where the grid came from, for messages ("grid", "platform").
        kind: what the names are, for messages ("actuated joint", "platform axis").

    Returns:
        {name: (count,) float array}, in the given order.

    Raises:
        ConfigError: naming the axis and what is wrong.

    """
    names = tuple(valid)
    if not grid:
        raise ConfigError(f"{what} is empty: give at least one {kind} with its values")
    out: dict[str, FloatArray] = {}
    for name, vals in grid.items():
        if name not in names:
            raise ConfigError(
                f"{what}: {name!r} is not a{'n' if kind[0] in 'aeiou' else ''} {kind} "
                f"(valid: {', '.join(names) or 'none'})"
            )
        try:
            a = np.atleast_1d(np.asarray(vals, dtype=float))
        except (TypeError, ValueError):
            raise ConfigError(f"{what}: {name}: values are not numbers") from None
        if a.ndim != 1:
            raise ConfigError(f"{what}: {name}: values must be a 1-D array, not shape {a.shape}")
        if a.size == 0:
            raise ConfigError(f"{what}: {name}: no values (the grid would be empty)")
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"{what}: {name}: values must be finite numbers")
        d = np.diff(a)
        if np.any(d < 0):
            raise ConfigError(f"{what}: {name}: values are reversed or unsorted: "
                              f"give them increasing")
        if np.any(d == 0):
            raise ConfigError(f"{what}: {name}: a value is repeated: give distinct values")
        out[str(name)] = a
    return out
