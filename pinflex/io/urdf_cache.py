"""The URDF facts kept on disk between runs, so that a command does not import yourdfpy again.

Reading a URDF (:func:`pinflex.io.urdf.read_urdf`) imports yourdfpy, which imports trimesh,
networkx and scipy.spatial: about half a second of every ``pinflex modes`` on a URDF
package, against a few milliseconds for the facts themselves. :func:`read_urdf_cached` keeps
the checked facts (:class:`~pinflex.io.urdf_info.UrdfInfo`) in a cache directory, one file
per key. The key is a hash of everything the facts depend on: the URDF file's bytes, its
path as given and its real path, the package roots meshes are looked up in
(``ROS_PACKAGE_PATH`` included), the sources of pinflex's reader and the installed yourdfpy.
A file in the cache is used only if every mesh it names is still a file.

Not kept: a file that does not read (the error is raised at every run), and a read that
logged a warning or left a mesh unresolved (so the warning is given at every run).

The directory and its files are :mod:`pinflex.io.disk_cache`'s. The files are pickles
read with an unpickler that builds only the facts' own types (pinflex.io.urdf_info,
numpy arrays, paths, built-in containers).
"""

from __future__ import annotations

import hashlib
import io
import logging
import pickle
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pinflex.io.disk_cache import cache_dir, installed, read, write
from pinflex.io.meshes import package_roots
from pinflex.io.urdf import read_urdf
from pinflex.io.urdf_info import UrdfInfo

log = logging.getLogger(__name__)

FORMAT = b"pinflex-urdf-facts-1"
"""Changes when what the cache holds changes."""

_READER = ("urdf.py", "urdf_info.py", "meshes.py")  # the sources the facts depend on
_ALLOWED = frozenset({
    *(("pinflex.io.urdf_info", c) for c in ("UrdfInfo", "LinkInfo", "JointInfo",
                                             "GeometryInfo")),
    *(("pathlib", c) for c in ("Path", "PosixPath", "WindowsPath", "PurePosixPath",
                               "PureWindowsPath")),
    ("numpy", "dtype"), ("numpy", "ndarray"),  # arrays, their scalars (numpy 1 and 2)
    *((f"numpy.{core}.{m}", c) for core in ("core", "_core")
      for m, c in (("numeric", "_frombuffer"), ("multiarray", "scalar"),
                   ("multiarray", "_reconstruct"))),
    *(("builtins", c) for c in ("tuple", "list", "dict", "set", "frozenset", "complex",
                                "float", "int", "str", "bytes", "bytearray")),
})
"""The (module, name) pairs a cache file may name: what URDF facts are made of."""


def read_urdf_cached(path: Path, package_dir: Path | None = None,
                     package_path: Sequence[str | Path] = ()) -> UrdfInfo:
    """:func:`~pinflex.io.urdf.read_urdf`, from the cache when this file was read before.

    Args:
        path: the URDF file.
        package_dir: the robot's package directory (default: the URDF's directory).
        package_path: more package directories meshes may come from.

    Returns:
        The same facts as :func:`~pinflex.io.urdf.read_urdf`.

    Raises:
        InputFileError, ModelError: as :func:`~pinflex.io.urdf.read_urdf` (never cached).
    """
    where = cache_dir()
    try:
        data = path.read_bytes() if where is not None else None
    except OSError:
        data = None  # read_urdf says what is wrong with the file
    if where is None or data is None:
        return read_urdf(path, package_dir, package_path)
    roots = package_roots(package_dir or path.parent, package_path)
    file = where / f"urdf-{_key(path, data, roots)}.pkl"
    info = _load(file)
    if info is not None:
        log.debug("%s: URDF facts from the cache (%s)", path, file)
        return info
    counter = _Warnings()
    source = logging.getLogger("pinflex.io")
    source.addHandler(counter)
    try:
        info = read_urdf(path, package_dir, package_path)
    finally:
        source.removeHandler(counter)
    if counter.count or any(g.filename and g.mesh is None for g in _geometries(info)):
        return info  # its warnings are given again at the next run
    _store(where, file, info)
    return info


class _Warnings(logging.Handler):
    """Counts the warnings logged while a URDF is read."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.count += 1


def _key(path: Path, data: bytes, roots: Sequence[Path]) -> str:
    h = hashlib.sha256(FORMAT)
    # the path as given too: the facts hold it (a relative one means another file elsewhere)
    h.update(f"{sys.version_info[:2]}\0{path}\0{path.resolve()}\0".encode())
    h.update("\0".join(str(r) for r in roots).encode() + b"\0")
    h.update(hashlib.sha256(data).digest())
    here = Path(__file__).parent
    for name in _READER:
        h.update((here / name).read_bytes())
    h.update(installed("yourdfpy"))
    return h.hexdigest()[:40]


def _geometries(info: UrdfInfo) -> list[Any]:
    return [g for lk in info.links.values() for g in (*lk.visuals, *lk.collisions)]


class _FactsUnpickler(pickle.Unpickler):
    """Builds only the types URDF facts are made of."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in _ALLOWED:
            raise pickle.UnpicklingError(f"{module}.{name} is not part of URDF facts")
        return super().find_class(module, name)


_UNREADABLE = (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError,
               IndexError, TypeError, ValueError)
"""What reading a cut, damaged or foreign cache file raises (a miss, read again)."""


def _load(file: Path) -> UrdfInfo | None:
    blob = read(file)
    if blob is None:
        return None
    try:
        info = _FactsUnpickler(io.BytesIO(blob)).load()
    except _UNREADABLE as exc:
        log.warning("%s: damaged URDF cache file (%s): the URDF is read again", file, exc)
        return None
    if not isinstance(info, UrdfInfo):
        log.warning("%s: not a URDF cache file: the URDF is read again", file)
        return None
    if not all(g.mesh.is_file() for g in _geometries(info) if g.mesh is not None):
        return None  # a mesh moved: read again (and say so if it is gone)
    return info


def _store(where: Path, file: Path, info: UrdfInfo) -> None:
    write(where, "urdf", file, pickle.dumps(info, protocol=pickle.HIGHEST_PROTOCOL),
          "the URDF is read at every run")
