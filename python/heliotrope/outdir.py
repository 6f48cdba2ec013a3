"""Output directories of the command line (``--out``): checked before any simulation starts, and,
with ``--force``, cleared of the files heliotrope wrote there before (and of nothing else).

A directory that is a file, cannot be created or written, or already holds files is refused with
an ``OutputDirError`` naming it; ``force`` removes the previous heliotrope outputs (the
patterns of the kind of output) and goes on, leaving any other file in place.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

#: What ``heliotrope run`` and ``heliotrope compare`` write (glob patterns relative to the directory).
MISSION_OUTPUTS = ("summary.json", "report.html", "targets.parquet", "telemetry_*.parquet", "passes_*.parquet",
                   "fig*.png", "ground_track.png", "replay.html", "orbit_*.oem", "attitude_*.aem", "*.czml")

#: What ``heliotrope mc`` writes.
CAMPAIGN_OUTPUTS = ("campaign.json", "runs/*.parquet", "runs/.*.tmp", "report/report.md", "report/stats.json",
                    "report/*.png", "report/.*.tmp")


class OutputDirError(ValueError):
    """An output directory that cannot be used as asked."""


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check(out: Path, *, force: bool, what: str = "--out", hint: str = "--force removes the previous heliotrope "
          "outputs there") -> None:
    """Refuses ``out`` when it is a file, lies under a file, is not writable, or holds files
    (unless ``force``). Changes nothing on disk."""
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"{what} {out} is a file, not a directory")
    base = _nearest_existing(out.absolute())
    if not base.is_dir():
        raise OutputDirError(f"{what} {out} cannot be created: {base} is a file")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputDirError(f"{what} {out} is not writable ({base} does not allow it)")
    if out.is_dir() and not force and any(out.iterdir()):
        raise OutputDirError(f"{what} {out} is not empty ({hint}, or choose another directory)")


def previous_outputs(out: Path, patterns: Sequence[str]) -> list[Path]:
    """The files in ``out`` matching ``patterns``: what an earlier heliotrope command wrote."""
    found = {p for pattern in patterns for p in out.glob(pattern) if p.is_file()}
    return sorted(found)


def prepare(out: Path, *, force: bool, patterns: Sequence[str], what: str = "--out",
            existing_ok: bool = False) -> list[Path]:
    """Creates ``out``, proves it writable, and with ``force`` removes the previous outputs first;
    returns the files removed. ``existing_ok``: files there are expected (a campaign resumed).
    Call ``check`` before any slow work."""
    check(out, force=force or existing_ok, what=what)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".heliotrope-probe-"):
            pass
    except OSError as e:
        raise OutputDirError(f"{what} {out} is not writable: {e.strerror or e}") from None
    removed = previous_outputs(out, patterns) if force else []
    for p in removed:
        p.unlink()
    for d in sorted({p.parent for p in removed if p.parent != out}, reverse=True):
        if d.is_dir() and not any(d.iterdir()):
            d.rmdir()
    return removed


__all__ = ["CAMPAIGN_OUTPUTS", "MISSION_OUTPUTS", "OutputDirError", "check", "prepare", "previous_outputs"]
