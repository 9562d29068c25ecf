"""Workspace maps: frequencies and stiffness over grids of poses."""

from pinflex.maps.mapping import map  # noqa: A004 - the name users expect
from pinflex.maps.reader import read_map
from pinflex.maps.result import MapResult

__all__ = ["MapResult", "map", "read_map"]
