"""Telemetry streamed to Parquet as a run records it, so that a run's memory does not grow with its
duration.

The native loop hands the telemetry over in chunks (``chunk_rows`` samples, one simulated hour at the
default 1 Hz); :class:`ParquetStream` writes each as one Parquet row group with pyarrow, the same
table ``DataFrame.to_parquet`` writes for the whole run (schema, pandas metadata, dtypes). Rust writes
no Parquet itself: pyarrow is already the project's pinned Parquet writer, and a chunk costs one call
into Python per simulated hour. :func:`read` loads chosen channels back for the outputs written after
the run; a stream can also keep chosen channels in memory as it goes (what ``heliotrope run
--no-figures`` needs for the replay and OEM/AEM/CZML), which costs a copy of those channels only.
"""

from __future__ import annotations

import pathlib
from typing import Callable, Iterable, Mapping

import numpy as np
import pandas as pd

#: Channels recorded as 0/1 that the telemetry table holds as booleans, and the integer one.
BOOL_CHANNELS = ("payload_op", "slewing", "est_3sigma_ok", "target_visible_est")
INT_CHANNELS = ("target_id",)


def frame(columns: Mapping[str, np.ndarray]) -> pd.DataFrame:
    """The telemetry table of ``columns`` (numpy arrays by channel): flags as bool, ids as int."""
    df = pd.DataFrame(columns)
    for col in BOOL_CHANNELS:
        if col in df:
            df[col] = df[col].astype(bool)
    for col in INT_CHANNELS:
        if col in df:
            df[col] = df[col].astype(int)
    return df


class ParquetStream:
    """A telemetry sink for ``run_case(telemetry_sink=...)``: each chunk becomes a row group of
    ``path``, and the channels for which ``keep(name)`` is true are kept for :meth:`kept`;
    :meth:`close` finishes the file (also on error, leaving what was written readable)."""

    def __init__(self, path: str | pathlib.Path, keep: Callable[[str], bool] | None = None):
        self.path = pathlib.Path(path)
        self.rows = 0
        self._writer = None
        self._keep = keep
        self._parts: dict[str, list[np.ndarray]] = {}

    def __call__(self, chunk: Mapping[str, np.ndarray]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(frame(chunk), preserve_index=False)
        if self._writer is None:
            self._writer = pq.ParquetWriter(self.path, table.schema)
        self._writer.write_table(table)
        self.rows += table.num_rows
        for c in chunk:
            if self._keep is not None and self._keep(c):
                self._parts.setdefault(c, []).append(chunk[c])

    def kept(self) -> pd.DataFrame | None:
        """The kept channels of every chunk so far as a telemetry table (the chunks are released),
        or None when nothing was kept."""
        if not self._parts:
            return None
        return frame({c: np.concatenate(self._parts.pop(c)) for c in list(self._parts)})

    def close(self, channels: Iterable[str] = ()) -> None:
        """Closes the file; with no chunk received, writes the empty table of ``channels``."""
        if self._writer is None:
            frame({c: np.zeros(0) for c in channels}).to_parquet(self.path, index=False)
        else:
            self._writer.close()
            self._writer = None


def read(path: str | pathlib.Path, channels: Iterable[str] | None = None) -> pd.DataFrame:
    """The telemetry table of ``path``, only ``channels`` (those present) if given."""
    import pyarrow.parquet as pq

    if channels is not None:
        present = set(pq.read_schema(path).names)
        channels = [c for c in channels if c in present]
    return pq.read_table(path, columns=channels).to_pandas()


__all__ = ["BOOL_CHANNELS", "INT_CHANNELS", "ParquetStream", "frame", "read"]
