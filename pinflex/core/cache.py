"""A bounded cache keyed by value, owned by the object whose results it keeps.

No module-global cache anywhere in pinflex: a :class:`~pinflex.robot.robot.Robot` (or an
:class:`~pinflex.analysis.Analyzer`) owns one of these and stores in it what does not
change with the pose, keyed by values (a link name, the option fields that matter),
never by ``id()``. When full, the least recently used entry goes.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

CACHE_SIZE = 512
"""Entries kept (a link's local beam per option set, the topology, frame ids, ...)."""


class BoundedCache(OrderedDict[Any, Any]):
    """A least-recently-used dict with at most ``maxsize`` entries.

    Args:
        maxsize: the bound (>= 1).
    """

    def __init__(self, maxsize: int = CACHE_SIZE) -> None:
        super().__init__()
        self.maxsize = max(1, int(maxsize))

    def __getitem__(self, key: Any) -> Any:
        value = super().__getitem__(key)
        self.move_to_end(key)
        return value

    def get(self, key: Any, default: Any = None) -> Any:
        """The value for ``key`` (now the most recent), or ``default``.

        One lookup and the move, not a test and then both: a key is compared by value each
        time (the 6-UPS's assembly plan key: 12 against 8 us).
        """
        try:
            return self[key]
        except KeyError:
            return default

    def __setitem__(self, key: Any, value: Any) -> None:
        super().__setitem__(key, value)
        self.move_to_end(key)
        while len(self) > self.maxsize:
            self.popitem(last=False)
