"""A small store of what plans derive from a prepared map and may reuse (:class:`Memo`)."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Hashable


class Memo:
    """
    What plans derive from a prepared map and may reuse: a small store, least recent out.

    The navigation escape keeps its grids here (cells of one size over a box, with their
    clearance flags, :class:`~apf_dwa_planner.core.cells.Grid`), keyed by what they
    depend on, so that the plans on one map build each grid once. A store holds at most
    :attr:`size` entries; reading or writing an entry makes it the most recent. Entries are
    never changed once stored (readers share them), and dictionary operations hold the GIL,
    so plans in two threads may share a map.

    Parameters
    ----------
    size : int
        Most entries kept.

    """

    def __init__(self, size: int = 8) -> None:
        self.size = size
        self._entries: 'OrderedDict[Hashable, Any]' = OrderedDict()

    def get(self, key: Hashable) -> Any:
        """Return the entry stored under ``key``, or ``None``."""
        try:
            value = self._entries[key]
        except KeyError:
            return None
        self._entries.move_to_end(key)
        return value

    def put(self, key: Hashable, value: Any) -> None:
        """Store ``value`` under ``key``, dropping the least recent entries beyond the size."""
        self._entries[key] = value
        self._entries.move_to_end(key)
        while len(self._entries) > self.size:
            self._entries.popitem(last=False)

    def __len__(self) -> int:
        """Return the number of entries."""
        return len(self._entries)
