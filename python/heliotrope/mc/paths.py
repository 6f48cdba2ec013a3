"""Key paths into a scenario: ``"spacecraft.body[0].inertia_kg_m2"`` parsed, resolved and set."""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

_PATH_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_\-]*(\[\d+\])*)*")
_TOKEN_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_\-]*)|\[(\d+)\]")


def parse_path(path: str) -> tuple[str | int, ...]:
    """``"spacecraft.body[0].inertia_kg_m2"`` -> ``("spacecraft", "body", 0, "inertia_kg_m2")``."""
    if not isinstance(path, str) or not _PATH_RE.fullmatch(path):
        raise ValueError(f"not a key path like 'hw.gyro.bias_deg_h' or 'spacecraft.body[0].mass_kg': {path!r}")
    return tuple(m.group(1) if m.group(1) is not None else int(m.group(2)) for m in _TOKEN_RE.finditer(path))


def format_keys(keys: tuple) -> str:
    """The path string of parsed ``keys`` (the inverse of ``parse_path``)."""
    out = ""
    for k in keys:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else k)
    return out


#: What ``resolve`` returns for a key absent from an existing table.
MISSING = object()


def resolve(doc: Any, keys: tuple) -> tuple[Any, str | None]:
    """The value at ``keys`` (``MISSING`` when only the last key is absent from an existing table),
    or an error message."""
    node = doc
    for depth, k in enumerate(keys):
        where = format_keys(keys[:depth]) or "the scenario"
        last = depth == len(keys) - 1
        if isinstance(k, int):
            if not isinstance(node, list):
                return None, f"{where} is not an array (cannot take [{k}])"
            if k >= len(node):
                return None, f"{where} has {len(node)} entries, no [{k}]"
            node = node[k]
        else:
            if not isinstance(node, Mapping):
                return None, f"{where} is not a table (cannot take .{k})"
            if k not in node:
                if last:
                    return MISSING, None
                have = ", ".join(sorted(map(str, node))) or "nothing"
                return None, f"no key '{k}' in {where} (it has: {have})"
            node = node[k]
    return node, None


def set_value(doc: Any, keys: tuple, value: Any) -> None:
    """Sets the value at ``keys`` (every parent must exist)."""
    node = doc
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value


__all__ = ["MISSING", "format_keys", "parse_path", "resolve", "set_value"]
