"""A griffe extension for the API reference: classes inspected at run time (the compiled
``heliotrope._native`` module is only known that way) list Python's own dunder attributes
(``__doc__``, ``__module__``, ``__dataclass_fields__``...); this drops them."""

from __future__ import annotations

import griffe


class HideDunders(griffe.Extension):
    def on_class_members(self, *, cls: griffe.Class, **kwargs) -> None:
        for name in [n for n in cls.members if n.startswith("__") and n.endswith("__") and n != "__init__"]:
            del cls.members[name]
