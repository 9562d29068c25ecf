"""Files pinflex keeps between runs: the URDF facts, the sections cut from meshes.

Both save a command work that imports large libraries (yourdfpy and trimesh for a URDF,
trimesh and sectionproperties for a mesh's sections) when its inputs have not changed:
each file is named by a hash of everything its contents depend on
(:mod:`pinflex.io.urdf_cache`, :mod:`pinflex.io.section_cache`).

The directory is ``PINFLEX_CACHE_DIR`` if set (``off``: no cache), else the user cache
directory (``$XDG_CACHE_HOME/pinflex``, ``~/.cache/pinflex``; ``~/Library/Caches/pinflex``
on macOS; ``%LOCALAPPDATA%/pinflex/Cache`` on Windows). A file is written whole or not at
all (a temporary file renamed); of each kind the :data:`KEEP` most recent are kept. A
directory that cannot be written is logged (INFO) and the work is done at every run.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import sys
import tempfile
from pathlib import Path

log = logging.getLogger(__name__)

KEEP = 256
"""Most files of one kind kept in the cache directory; the oldest are removed beyond it."""

OFF = ("off", "0", "no", "false", "")
"""Values of ``PINFLEX_CACHE_DIR`` that turn the cache off."""


def cache_dir() -> Path | None:
    """The cache directory, or None (no cache).

    None when turned off (``PINFLEX_CACHE_DIR=off``), or when there is no home directory to
    put it in (logged at INFO).
    """
    env = os.environ.get("PINFLEX_CACHE_DIR")
    try:
        if env is not None:
            return None if env.strip().lower() in OFF else Path(env).expanduser()
        if sys.platform == "win32":
            base = os.environ.get("LOCALAPPDATA")
            return Path(base) / "pinflex" / "Cache" if base else None
        if sys.platform == "darwin":
            return Path.home() / "Library" / "Caches" / "pinflex"
        xdg = os.environ.get("XDG_CACHE_HOME")
        return (Path(xdg) if xdg else Path.home() / ".cache") / "pinflex"
    except RuntimeError as exc:  # pathlib: "Could not determine home directory"
        log.info("no cache directory (%s): URDFs are read and mesh sections cut at every "
                 "run; set PINFLEX_CACHE_DIR to a directory", exc)
        return None


def read(file: Path) -> bytes | None:
    """The bytes of a cache file, or None (not there, or unreadable: logged at DEBUG)."""
    try:
        return file.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        log.debug("%s: cannot read the cache file (%s)", file, exc)
        return None


def write(where: Path, kind: str, file: Path, data: bytes, otherwise: str) -> None:
    """Write ``file`` (named ``{kind}-*``) in ``where`` atomically, then prune its kind.

    Args:
        where: the cache directory (made if missing).
        kind: the files' name prefix (``urdf``, ``sections``).
        file: the file, in ``where``.
        data: its contents.
        otherwise: what happens without the cache, for the message when ``where`` cannot
            be written (e.g. "the URDF is read at every run").
    """
    tmp: str | None = None
    try:
        where.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=where, prefix=f".{kind}-", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, file)
        tmp = None
    except OSError as exc:
        log.info("cache %s cannot be written (%s): %s (set PINFLEX_CACHE_DIR to a "
                 "writable directory, or to off)", where, exc.strerror or exc, otherwise)
        return
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    _prune(where, kind)


def _prune(where: Path, kind: str) -> None:
    """Keep the :data:`KEEP` most recently written files of ``kind``."""
    try:
        files = sorted(where.glob(f"{kind}-*"), key=lambda p: p.stat().st_mtime_ns)
        for old in files[:-KEEP]:
            old.unlink(missing_ok=True)
    except OSError as exc:  # another process pruning at the same time
        log.debug("cache %s: pruning stopped (%s)", where, exc)


def installed(module: str) -> bytes:
    """What identifies the installed ``module``: its file, size and modification time.

    Found, not imported; empty where it is not installed.
    """
    spec = importlib.util.find_spec(module)
    if spec is None or not spec.origin:
        return b""
    st = Path(spec.origin).stat()
    return f"{spec.origin}\0{st.st_size}\0{st.st_mtime_ns}\0".encode()
