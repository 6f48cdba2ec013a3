"""The results store of a campaign: ``OUT/campaign.json`` (the campaign's settings and scenario)
and the Parquet dataset ``OUT/runs/`` (one row per run, written atomically as runs finish), read
back by ``read_results`` and ``replay_case``."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import os
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from heliotrope.mc.dispersions import apply_sample, is_number, parse_dispersions, run_seed, sample_run
from heliotrope.mc.errors import CampaignMismatch
from heliotrope.mc.tasks import DEFAULT_RUNNER

BASE_COLUMNS = ("run_id", "seed", "status", "error", "attempts")


def encode(obj: Any) -> Any:
    """Scenario values as JSON (datetimes tagged) for ``campaign.json``."""
    if isinstance(obj, Mapping):
        return {str(k): encode(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [encode(v) for v in obj]
    if isinstance(obj, _dt.datetime):
        return {"$datetime": obj.isoformat()}
    if isinstance(obj, _dt.date):
        return {"$date": obj.isoformat()}
    if isinstance(obj, _dt.time):
        return {"$time": obj.isoformat()}
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def decode(obj: Any) -> Any:
    """The inverse of ``encode``."""
    if isinstance(obj, dict):
        if len(obj) == 1:
            (k, v), = obj.items()
            if k == "$datetime":
                return _dt.datetime.fromisoformat(v)
            if k == "$date":
                return _dt.date.fromisoformat(v)
            if k == "$time":
                return _dt.time.fromisoformat(v)
        return {k: decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [decode(v) for v in obj]
    return obj


def scenario_hash(scenario: Mapping[str, Any]) -> str:
    """SHA-256 of the scenario's canonical JSON (what ``resume`` compares)."""
    text = json.dumps(encode(scenario), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Writes ``path`` through a temporary file and a rename: readers see the old or the new file."""
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class Store:
    """``OUT/campaign.json`` and the Parquet dataset ``OUT/runs/``."""

    def __init__(self, out: Path, dispersion_columns: list[str]) -> None:
        self.out = Path(out)
        self.runs_dir = self.out / "runs"
        self.dispersion_columns = dispersion_columns

    def files(self) -> list[Path]:
        if not self.runs_dir.is_dir():
            return []
        return sorted(p for p in self.runs_dir.glob("*.parquet") if not p.name.startswith((".", "_")))

    def check(self, meta: dict[str, Any], resume: bool) -> None:
        """Refuses results of another campaign, or any results without ``resume``; writes nothing."""
        meta_path = self.out / "campaign.json"
        if self.files():
            if not resume:
                raise CampaignMismatch(f"{self.runs_dir} already holds results: pass resume=True to continue "
                                       "that campaign (--resume on the command line), or choose another "
                                       "output directory")
            if meta_path.exists():
                old = json.loads(meta_path.read_text())
                diffs = [k for k in ("campaign_seed", "scenario_sha256", "hours", "runner") if old.get(k) != meta[k]]
                if diffs:
                    raise CampaignMismatch(
                        f"{self.out} holds a different campaign (differs in: {', '.join(diffs)}); "
                        "resume needs the same scenario, seed, hours and runner")

    def prepare(self, meta: dict[str, Any]) -> None:
        """Creates ``runs/``, removes a killed campaign's temporaries, writes ``campaign.json``."""
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        for stale in self.runs_dir.glob(".*.tmp"):
            stale.unlink(missing_ok=True)
        atomic_write_bytes(self.out / "campaign.json", json.dumps(meta, indent=1, allow_nan=True).encode())

    def write(self, rows: list[dict[str, Any]], metric_keys: list[str]) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = rows_table(rows, self.dispersion_columns, metric_keys)
        ids = table.column("run_id").to_numpy()
        name = f"runs-{int(ids.min()):07d}-{int(ids.max()):07d}-{uuid.uuid4().hex[:8]}.parquet"
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        path = self.runs_dir / name
        atomic_write_bytes(path, sink.getvalue().to_pybytes())
        return path

    def read(self):
        return read_results(self.out)


def rows_table(rows: list[dict[str, Any]], dispersion_columns: list[str], metric_keys: list[str]):
    """The rows as an Arrow table (what a Parquet file of the dataset holds)."""
    import pandas as pd
    import pyarrow as pa

    extra_disp = sorted({k for r in rows for k in r.get("_disp", {})} - set(dispersion_columns))
    extra_metrics = sorted({k for r in rows for k in (r.get("_metrics") or {})}
                           - set(metric_keys) - set(BASE_COLUMNS))
    data: dict[str, Any] = {
        "run_id": pd.array([r["run_id"] for r in rows], dtype="int64"),
        "seed": pd.array([r["seed"] for r in rows], dtype="int64"),
        "status": [r["status"] for r in rows],
        "error": [r["error"] for r in rows],
        "attempts": pd.array([r["attempts"] for r in rows], dtype="int64"),
    }
    for c in [*dispersion_columns, *extra_disp]:
        data[c] = [r["_disp"].get(c) for r in rows]
    for k in [*metric_keys, *extra_metrics]:
        vals = [(r.get("_metrics") or {}).get(k) for r in rows]
        if all(v is None or is_number(v) or isinstance(v, bool) for v in vals):
            data[k] = np.array([np.nan if v is None else float(v) for v in vals], dtype=float)
        else:
            data[k] = [None if v is None else (v if isinstance(v, str) else json.dumps(v, default=str)) for v in vals]
    table = pa.Table.from_pandas(pd.DataFrame(data), preserve_index=False)
    for col in ("status", "error"):
        i = table.schema.get_field_index(col)
        if table.schema.field(i).type != pa.string():
            table = table.set_column(i, col, pa.array(data[col], type=pa.string()))
    return table


def read_results(out: str | Path):
    """The results of the campaign in ``out`` (``out/runs/*.parquet``), one row per run, by run id."""
    import pandas as pd
    import pyarrow.parquet as pq

    runs_dir = Path(out) / "runs"
    files = sorted(p for p in runs_dir.glob("*.parquet") if not p.name.startswith((".", "_"))) \
        if runs_dir.is_dir() else []
    if not files:
        return pd.DataFrame({c: pd.Series(dtype="int64" if c in ("run_id", "seed", "attempts") else object)
                             for c in BASE_COLUMNS})
    frames = [pq.read_table(f).to_pandas() for f in files]
    df = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    return df.sort_values("run_id", kind="stable").reset_index(drop=True)


def campaign_meta(out: str | Path) -> dict[str, Any]:
    """``out/campaign.json``; ``FileNotFoundError`` when ``out`` is not a campaign directory."""
    path = Path(out) / "campaign.json"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: not a campaign directory")
    return json.loads(path.read_text())


@dataclasses.dataclass(frozen=True)
class ReplayCase:
    """One run of a campaign, ready to run again: ``run_summary(case.scenario, hours=case.hours, seed=case.seed)``."""

    run_id: int
    seed: int
    hours: float | None
    scenario: dict[str, Any]
    runner: str


def replay_case(out: str | Path, run_id: int) -> ReplayCase:
    """The dispersed scenario, seed and hours of run ``run_id`` of the campaign in ``out``
    (re-derived from ``campaign.json``: the campaign seed, the scenario and its dispersions).

    ``FileNotFoundError`` when ``out`` is not a campaign directory; ``ValueError`` when the
    campaign has no run ``run_id``."""
    meta = campaign_meta(out)
    runs = meta.get("runs")
    if isinstance(run_id, bool) or not isinstance(run_id, (int, np.integer)) or run_id < 0 or (
            isinstance(runs, int) and run_id >= runs):
        have = f"runs 0 to {runs - 1}" if isinstance(runs, int) and runs > 0 else "no runs"
        raise ValueError(f"the campaign in {out} has no run {run_id!r} ({have})")
    scenario = decode(meta["scenario"])
    disp = parse_dispersions(scenario)
    seed = run_seed(meta["campaign_seed"], int(run_id))
    return ReplayCase(int(run_id), seed, meta.get("hours"), apply_sample(scenario, sample_run(disp, seed)),
                      meta.get("runner", DEFAULT_RUNNER))


__all__ = ["BASE_COLUMNS", "ReplayCase", "Store", "atomic_write_bytes", "campaign_meta", "decode", "encode",
           "read_results", "replay_case", "rows_table", "scenario_hash"]
