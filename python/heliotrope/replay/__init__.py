"""``replay.html``: a self-contained 3D replay of a mission run in the browser.

One file that opens offline: three.js (vendored, see ``vendor/README.md``), the
page's own script (``page.js``), the Natural Earth land polygons and the
run's decimated telemetry are inlined, and a Content-Security-Policy forbids
every request. It shows the Earth turning with the telemetry's Earth rotation
angle, the orbit and ground track, the targets with the active one and its
line of sight, the Sun and the eclipse, the bus and arrays at their telemetered
angles, the payload axis and the star-tracker keep-out cones; a timeline with
play/pause, speed and scrubbing; camera presets; strip charts of pointing
error, body rate, power coefficient and DoD. ``replay.html#t=SECONDS`` opens at
that time (also ``&case=NAME``, ``&view=follow|earth|sun``, ``&split=1``).

:func:`write_replay` writes it from telemetry in memory or from the run's Parquet files (the
``run`` and ``compare`` commands), read chunk by chunk; :func:`replay_directory` from an output
directory's ``summary.json`` and Parquet files (``heliotrope replay DIR``).
"""

from __future__ import annotations

import base64
import html
import json
import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from heliotrope import interchange, telemetry_file
from heliotrope.replay.craft import craft_geometry
from heliotrope.replay.data import pack_case
from heliotrope.report import _case_label

__all__ = ["replay_directory", "write_replay"]

_HERE = resources.files(__name__)


def _asset(*parts: str) -> str:
    return _HERE.joinpath(*parts).read_text(encoding="utf-8")


def _targets(targets: Mapping[str, Any] | None) -> dict[str, list[float]]:
    """The target table (a DataFrame or arrays by column) ordered so that ``target_id`` indexes it."""
    if targets is None or telemetry_file.num_rows(targets) == 0:
        return {"lat_deg": [], "lon_deg": [], "alt_km": []}
    order = np.argsort(np.asarray(targets["target_id"]), kind="stable")
    if not np.array_equal(np.asarray(targets["target_id"])[order], np.arange(order.size)):
        raise ValueError("targets: target_id must number the rows 0..N-1")
    return {c: np.asarray(targets[c], dtype=float)[order].round(5).tolist() for c in ("lat_deg", "lon_deg", "alt_km")}


def write_replay(out_dir: str | Path, telemetry: Mapping[str, Any], targets: Mapping[str, Any] | None,
                 scenario: Mapping[str, Any], *, title: str | None = None, max_samples: int = 20000) -> Path:
    """Writes ``out_dir/replay.html`` for the cases in ``telemetry`` (by case name: a DataFrame,
    arrays by channel or the path of the case's Parquet telemetry) and returns its path.

    ``max_samples`` caps the 3D state samples per case (a 24 h compare at the
    default is about 8 MB). Raises ``ValueError`` naming what is missing.
    """
    if not telemetry:
        raise ValueError("write_replay() needs at least one telemetry case")
    epoch0 = interchange.epoch_utc(scenario)
    sources = {name: telemetry_file.open_telemetry(t) for name, t in telemetry.items()}
    first = interchange.check_channels(next(iter(sources.values())), ("t_s", "earth_rotation_angle_rad"),
                                       next(iter(sources)), "the replay")
    pole = interchange.mid_run_pole_correction(first, epoch0)
    cases = {name: pack_case(tel, name, epoch0, max_samples=max_samples) for name, tel in sources.items()}
    title = title or f"heliotrope replay · {', '.join(_case_label(n) for n in telemetry)}"
    doc = {
        "meta": {"epoch_utc": epoch0[:23], "pole_correction": pole.ravel().tolist(),
                 "case_labels": {n: _case_label(n) for n in telemetry}},
        "craft": craft_geometry(scenario), "targets": _targets(targets), "cases": cases,
    }
    parts = {"TITLE": html.escape(title), "DATA": json.dumps(doc, separators=(",", ":")).replace("</", "<\\/"),
             "LAND": base64.b64encode(_HERE.joinpath("vendor", "land_50m.bin.gz").read_bytes()).decode("ascii"),
             "THREE": _asset("vendor", "three.min.js"), "PAGE": _asset("page.js")}
    page = re.sub(r"@(TITLE|DATA|LAND|THREE|PAGE)@", lambda m: parts[m.group(1)], _asset("page.html"))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "replay.html"
    path.write_text(page, encoding="utf-8")
    return path


def replay_directory(out_dir: str | Path, *, interchange_files: bool = True) -> list[Path]:
    """``replay.html`` (and, by default, the OEM/AEM/CZML files) for an existing output directory.

    Reads ``summary.json`` (its ``scenario`` and case names), ``telemetry_<case>.parquet``
    and ``targets.parquet``; returns the written paths. Raises ``ValueError`` saying
    what is missing or unreadable.
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"{out}: no such directory")
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except OSError as e:
        raise ValueError(f"{out / 'summary.json'}: cannot read ({e.strerror or e}); is this a run's output directory?") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{out / 'summary.json'}: invalid JSON ({e})") from None
    scenario, names = summary.get("scenario"), list(summary.get("cases") or {})
    if not isinstance(scenario, dict) or not names:
        raise ValueError(f"{out / 'summary.json'}: needs 'scenario' and 'cases'")
    telemetry = {}
    for name in names:
        path = out / f"telemetry_{name}.parquet"
        try:
            telemetry[name] = telemetry_file.ParquetTelemetry(path)
        except (OSError, ValueError) as e:
            raise ValueError(f"{path}: cannot read ({e})") from None
    targets = telemetry_file.read_columns(out / "targets.parquet") if (out / "targets.parquet").exists() else None
    paths = [write_replay(out, telemetry, targets, scenario)]
    if interchange_files:
        paths += interchange.write_case_files(out, telemetry, scenario, targets)
    return paths
