"""Pinocchio's URDF parser without its own lines on the user's terminal.

The C++ parser (urdfdom) prints to the process' file descriptor 2 before raising. pinflex
checks the URDF first (:func:`pinflex.io.urdf.read_urdf`), so what remains is rare; its
output is captured around the call and, if the parser fails, its first line goes into the
one-line error; otherwise it is logged at debug level.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pinocchio as pin

from pinflex.errors import InputFileError

log = logging.getLogger(__name__)


@contextlib.contextmanager
def captured_fd2() -> Iterator[list[str]]:
    """Redirect file descriptor 2 to a temporary file; yields a list filled with its text."""
    out: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.append(tmp.read().decode("utf-8", "replace"))


def build_model(urdf_path: Path) -> pin.Model:
    """``pin.buildModelFromXML`` of a checked URDF file, its C++ output kept off stderr.

    Raises:
        InputFileError: Pinocchio refuses the file (with the parser's first line).
    """
    xml = urdf_path.read_text(encoding="utf-8", errors="replace")
    err: RuntimeError | ValueError | None = None
    with captured_fd2() as text:
        try:
            model = pin.buildModelFromXML(xml)
        except (RuntimeError, ValueError) as exc:
            err = exc
    said = " ".join(ln.strip() for ln in text[0].splitlines() if ln.strip())
    if err is not None:
        first = str(err).strip().splitlines()[0] if str(err).strip() else said[:200]
        raise InputFileError(f"{urdf_path}: Pinocchio cannot read it ({first})") from err
    if said:
        log.debug("%s: Pinocchio's URDF parser said: %s", urdf_path, said[:500])
    return model
