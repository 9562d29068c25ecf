"""Workspace maps: frequencies and stiffness over grids of poses."""

from pinflex.maps.mapping import MapResult, map  # noqa: A004 - the name users expect

__all__ = ["MapResult", "map"]
