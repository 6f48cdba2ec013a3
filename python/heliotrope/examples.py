"""The example files shipped inside the package (the repository's ``examples/`` tree: scenarios,
the Monte Carlo scenario, spacecraft), so that an installed ``heliotrope`` works without a
checkout: ``heliotrope examples DIR`` writes them out."""

from __future__ import annotations

import shutil
from importlib import resources
from importlib.abc import Traversable
from pathlib import Path

_ROOT = "_examples"


def _root() -> Traversable:
    return resources.files("heliotrope").joinpath(_ROOT)


def _walk(node: Traversable, prefix: str = ""):
    for child in sorted(node.iterdir(), key=lambda c: c.name):
        rel = f"{prefix}{child.name}"
        if child.is_dir():
            yield from _walk(child, rel + "/")
        elif not child.name.startswith("."):
            yield rel, child


def names() -> list[str]:
    """Every example file, as a path relative to the examples root (``scenarios/sample_mission.toml``)."""
    return [rel for rel, _ in _walk(_root())]


def _node(name: str) -> Traversable:
    if name not in names():
        raise FileNotFoundError(f"no example {name!r} (examples: {', '.join(names())})")
    return _root().joinpath(*name.split("/"))


def path(name: str) -> Path:
    """The installed file of the example ``name`` (a path as listed by ``names``), to read in place."""
    return Path(str(_node(name)))


def read_text(name: str) -> str:
    """The text of the example ``name``."""
    return _node(name).read_text(encoding="utf-8")


def write(out_dir: str | Path, *, overwrite: bool = False) -> list[Path]:
    """Copies every example under ``out_dir`` (keeping the tree: ``out_dir/scenarios/...``) and
    returns the paths written. Existing files are an error unless ``overwrite``."""
    out = Path(out_dir)
    files = list(_walk(_root()))
    clash = [rel for rel, _ in files if (out / rel).exists()]
    if clash and not overwrite:
        raise FileExistsError(f"{out} already holds {', '.join(clash)}")
    written = []
    for rel, src in files:
        dest = out / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        with src.open("rb") as fin, open(dest, "wb") as fout:
            shutil.copyfileobj(fin, fout)
        written.append(dest)
    return written


__all__ = ["names", "path", "read_text", "write"]
