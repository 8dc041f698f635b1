"""The one process-wide cache of built solver objects (optimizers, expected-power functions,
models built from options), owned by the solver layer.

Nothing is hung on the user's ``LiftingLineModel``: entries are keyed by the
model's options (and whatever else determines the object), so two models with the same
options share built NLPs, and a model never carries state it did not create. Bounded LRU.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Callable, Hashable


class SolverCache:
    def __init__(self, max_entries: int = 64):
        self.max_entries = max_entries
        self._items: OrderedDict[Hashable, Any] = OrderedDict()

    def get(self, kind: str, key: Hashable, build: Callable[[], Any]):
        """The cached object for ``(kind, key)``, built by ``build()`` when missing."""
        k = (kind, key)
        if k in self._items:
            self._items.move_to_end(k)
            return self._items[k]
        obj = build()
        self._items[k] = obj
        while len(self._items) > self.max_entries:
            self._items.popitem(last=False)
        return obj

    def entries(self, kind: str) -> list:
        """The cached objects of one kind (oldest first)."""
        return [obj for (k, _), obj in self._items.items() if k == kind]

    def clear(self):
        self._items.clear()

    def __len__(self) -> int:
        return len(self._items)


def model_key(model) -> tuple:
    """Hashable key of a model's options."""
    return tuple(sorted(model.options().items()))


#: The shared instance.
CACHE = SolverCache()
