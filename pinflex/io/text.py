"""Reading a user's text file (flex.toml, robot.yaml) with one-line errors.

A directory where a file is expected, bytes that are not UTF-8 text, a file so deeply
nested that the parser recurses too far: each is an :class:`~pinflex.errors.InputFileError`
naming the file, never a UnicodeDecodeError or RecursionError.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import yaml

from pinflex.errors import InputFileError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Largest side file read [bytes]; flex.toml and robot.yaml are a few kB.
MAX_BYTES = 16 * 1024 * 1024


def read_text(path: Path, what: str) -> str:
    """The UTF-8 text of a file.

    Args:
        path: the file.
        what: what the file is, for messages (e.g. "flex file").

    Raises:
        InputFileError: missing, a directory, unreadable, too large, binary or not UTF-8.
    """
    if path.is_dir():
        raise InputFileError(f"{path}: is a directory; expected the {what}")
    if not path.is_file():
        raise InputFileError(f"{path}: {what} not found")
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise InputFileError(f"{path}: {size} bytes is too large for a {what} "
                                 f"(limit {MAX_BYTES})")
        raw = path.read_bytes()
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if b"\x00" in raw:
        raise InputFileError(f"{path}: binary data (a NUL byte at offset {raw.index(0)}); "
                             f"expected the {what} as UTF-8 text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                             f"{exc.start}); expected the {what} as UTF-8 text") from None
    return text.removeprefix("\ufeff")


def _first_line(exc: BaseException) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return " ".join(lines)[:200] if lines else type(exc).__name__


def parse_toml(path: Path, what: str = "flex file") -> dict[str, Any]:
    """Parse a TOML file, every failure an InputFileError naming it."""
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(f"{path}: not valid TOML ({_first_line(exc)})") from None
    except RecursionError:
        raise InputFileError(f"{path}: nested too deeply to be a {what}") from None


_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""PyYAML's safe loader, in C (libyaml) where PyYAML was built with it: 2.6 ms to 0.25 ms
on the 6-UPS's robot.yaml, the same documents; its errors name the line and column too
(without the pure-Python loader's quoted snippet)."""


def parse_yaml(path: Path, what: str = "closures file") -> Any:
    """Parse a YAML file (safe loader), every failure an InputFileError naming it."""
    text = read_text(path, what)
    try:
        return yaml.load(text, Loader=_SAFE_LOADER)  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        raise InputFileError(f"{path}: not valid YAML ({_first_line(exc)})") from None
    except RecursionError:
        raise InputFileError(f"{path}: nested too deeply to be a {what}") from None
