"""The robots bundled with pinflex.

They are the top-level ``robots/`` directory of the source tree, installed as the
package data ``pinflex.robots``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def robots_dir() -> Path:
    """Directory holding the bundled robot packages."""
    try:
        return Path(str(resources.files("pinflex.robots")))
    except ModuleNotFoundError:  # running from a source tree that is not installed
        return Path(__file__).resolve().parents[2] / "robots"


def bundled_robots() -> list[str]:
    """Names of the bundled robots (directories with a robot.urdf)."""
    d = robots_dir()
    return sorted(p.name for p in d.iterdir() if (p / "robot.urdf").is_file())


def find_bundled(name: str) -> Path | None:
    """Path of the bundled robot ``name``, or None."""
    if "/" in name or "\\" in name:
        return None
    p = robots_dir() / name
    return p if (p / "robot.urdf").is_file() else None
