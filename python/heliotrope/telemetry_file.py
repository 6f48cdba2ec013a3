"""Telemetry streamed to Parquet as a run records it, and read back in chunks, so that neither a
run's memory nor that of the outputs written after it grows with its duration.

The native loop hands the telemetry over in chunks (``chunk_rows`` samples, one simulated hour at the
default 1 Hz); :class:`ParquetStream` writes each as one Parquet row group with pyarrow. The file is
the one ``DataFrame.to_parquet(index=False)`` writes for the whole run (schema, dtypes and pandas'
schema metadata, see :func:`arrow_table`), but pandas is not imported to write it: a run that only
writes its outputs (``heliotrope run``) never loads pandas.

:func:`open_telemetry` gives the outputs written after the run (replay, OEM/AEM/CZML) one way to
read telemetry, whether a table in memory or a Parquet file: :meth:`Telemetry.chunks` yields the
chosen channels chunk by chunk (a file's row groups), :meth:`Telemetry.at` picks single rows.
:func:`read` loads chosen channels of a file as a DataFrame.
"""

from __future__ import annotations

import concurrent.futures
import functools
import json
import os
import pathlib
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, Mapping, Sequence

if TYPE_CHECKING:  # numpy is imported where used: a run starts before it is loaded (cli.py's warm-up)
    import numpy as np

#: Channels recorded as 0/1 that the telemetry table holds as booleans, and the integer one.
BOOL_CHANNELS = ("payload_op", "slewing", "est_3sigma_ok", "target_visible_est")
INT_CHANNELS = ("target_id",)


def typed(columns: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``columns`` (numpy arrays by channel) with the flags as bool and the ids as int64."""
    import numpy as np

    out = {}
    for c, v in columns.items():
        v = np.asarray(v)
        out[c] = v.astype(bool) if c in BOOL_CHANNELS else v.astype(np.int64) if c in INT_CHANNELS else v
    return out


def frame(columns: Mapping[str, np.ndarray]):
    """The telemetry table of ``columns`` (numpy arrays by channel) as a pandas DataFrame:
    flags as bool, ids as int."""
    import pandas as pd

    return pd.DataFrame(typed(columns))


@functools.cache
def _creator() -> tuple[str, str]:
    import importlib.metadata

    import pyarrow as pa

    return pa.__version__, importlib.metadata.version("pandas")


def _pandas_metadata(table) -> bytes:
    """The ``pandas`` schema metadata that ``pyarrow.Table.from_pandas(df, preserve_index=False)``
    attaches for a DataFrame of plain numpy bool, int64 and float64 columns, so that pandas reads
    the file back exactly as it wrote it."""
    import numpy as np

    pa_version, pd_version = _creator()
    columns = []
    for field in table.schema:
        dtype = np.dtype(field.type.to_pandas_dtype()).name
        columns.append({"name": field.name, "field_name": field.name, "pandas_type": dtype, "numpy_type": dtype,
                        "metadata": None})
    return json.dumps({"index_columns": [], "column_indexes": [], "columns": columns, "attributes": {},
                       "creator": {"library": "pyarrow", "version": pa_version},
                       "pandas_version": pd_version}).encode()


# pyarrow's own numpy conversions (pa.array, Array.to_numpy) first import pandas when it is installed
# (pyarrow's pandas shim), which would cost a run that never needs pandas more than all its outputs:
# the two functions below move plain bool/int64/float64 columns through arrow's buffers instead.


def _to_arrow(name: str, values: np.ndarray):
    """A numpy column as a pyarrow array, sharing the buffer of int64/float64 data; NaN is null,
    as ``Table.from_pandas`` writes it."""
    import numpy as np
    import pyarrow as pa

    v = np.asarray(values)
    if v.dtype == bool:
        return pa.Array.from_buffers(pa.bool_(), v.size, [None, pa.py_buffer(np.packbits(v, bitorder="little"))])
    if v.dtype.kind not in "if":
        raise TypeError(f"column {name!r}: expected bool, integer or float values, found {v.dtype}")
    v = np.ascontiguousarray(v, dtype=np.int64 if v.dtype.kind == "i" else np.float64)
    missing = np.isnan(v) if v.dtype.kind == "f" else np.zeros(v.size, dtype=bool)
    validity = pa.py_buffer(np.packbits(~missing, bitorder="little")) if missing.any() else None
    return pa.Array.from_buffers(pa.from_numpy_dtype(v.dtype), v.size, [validity, pa.py_buffer(v)],
                                 null_count=int(missing.sum()))


def _to_float(column) -> np.ndarray:
    """A pyarrow column (bool or numeric; an array or a chunked array) as float64, nulls NaN.
    (Through the buffers: ``cast`` would import pyarrow.compute, half a second.)"""
    import numpy as np
    import pyarrow as pa

    parts = []
    for a in column.chunks if isinstance(column, pa.ChunkedArray) else [column]:
        validity, data = a.buffers()[:2]
        n, off = len(a), a.offset
        if a.type == pa.bool_():
            v = np.unpackbits(np.frombuffer(data, dtype=np.uint8), bitorder="little")[off:off + n].astype(float)
        elif pa.types.is_integer(a.type) or pa.types.is_floating(a.type):
            dtype = np.dtype(a.type.to_pandas_dtype())
            v = np.frombuffer(data, dtype=dtype, count=n, offset=dtype.itemsize * off).astype(float)
        else:
            raise TypeError(f"expected a bool or numeric column, found {a.type}")
        if a.null_count:
            valid = np.unpackbits(np.frombuffer(validity, dtype=np.uint8), bitorder="little")[off:off + n]
            v[valid == 0] = np.nan
        parts.append(v)
    return np.concatenate(parts) if len(parts) != 1 else parts[0]


def arrow_table(columns: Mapping[str, np.ndarray]):
    """The pyarrow table of ``columns`` (numpy arrays of bool, int64 or float64 by name) as
    ``DataFrame.to_parquet(index=False)`` writes it: the same schema and ``pandas`` metadata."""
    import pyarrow as pa

    table = pa.Table.from_arrays([_to_arrow(c, v) for c, v in columns.items()], names=list(columns))
    return table.replace_schema_metadata({b"pandas": _pandas_metadata(table)})


def write_table(path: str | pathlib.Path, table: Any) -> None:
    """Writes ``table`` (a DataFrame, or numpy columns by name) to the Parquet file ``path``."""
    if hasattr(table, "to_parquet"):
        table.to_parquet(path, index=False)
    else:
        import pyarrow.parquet as pq

        pq.write_table(arrow_table(table), path)


def num_rows(table: Any) -> int:
    """Rows of ``table``: a DataFrame, numpy columns by name, or a :class:`Telemetry`."""
    if isinstance(table, Telemetry):
        return table.num_rows
    if hasattr(table, "shape"):
        return int(table.shape[0])
    return len(next(iter(table.values()))) if len(table) else 0


def _import_parquet() -> None:
    import pyarrow.parquet  # noqa: F401


class ParquetStream:
    """A telemetry sink for ``run_case(telemetry_sink=...)``: each chunk becomes a row group of
    ``path``, and the channels for which ``keep(name)`` is true are kept for :meth:`kept`;
    :meth:`close` finishes the file (also on error, leaving what was written readable).

    Each chunk is encoded and written on a writer thread while the run records the next one (the
    native loop runs without the GIL): one chunk in flight at most, each call first waits for the
    previous one, so the row groups are written in order and memory holds two chunks at most.
    :meth:`flush` waits for the last one; a writer's error is raised by the next call,
    :meth:`flush` or :meth:`close`."""

    def __init__(self, path: str | pathlib.Path, keep: Callable[[str], bool] | None = None):
        self.path = pathlib.Path(path)
        self.rows = 0
        self._writer = None
        self._keep = keep
        self._parts: dict[str, list[np.ndarray]] = {}
        self._thread = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="parquet-stream")
        # pyarrow imported while the run records its first chunk (0.1 s, all of a 1 h run's chunk time).
        self._in_flight: concurrent.futures.Future | None = self._thread.submit(_import_parquet)
        self._closed = False

    def __call__(self, chunk: Mapping[str, np.ndarray]) -> None:
        self.flush()
        self._in_flight = self._thread.submit(self._write, chunk)
        for c in chunk:
            if self._keep is not None and self._keep(c):
                self._parts.setdefault(c, []).append(chunk[c])

    def _write(self, chunk: Mapping[str, np.ndarray]) -> None:
        import pyarrow.parquet as pq

        table = arrow_table(typed(chunk))
        if self._writer is None:
            self._writer = pq.ParquetWriter(self.path, table.schema)
        self._writer.write_table(table)
        self.rows += table.num_rows

    def flush(self) -> None:
        """Waits until every chunk handed over is written; raises the writer's error, if any."""
        in_flight, self._in_flight = self._in_flight, None
        if in_flight is not None:
            in_flight.result()

    def kept(self) -> dict[str, np.ndarray] | None:
        """The kept channels of every chunk so far (the chunks are released), typed as the
        telemetry table holds them, or None when nothing was kept."""
        import numpy as np

        if not self._parts:
            return None
        return typed({c: np.concatenate(self._parts.pop(c)) for c in list(self._parts)})

    def close(self, channels: Iterable[str] = ()) -> None:
        """Waits for the last chunk (:meth:`flush`: its error, if any, is raised once the file is
        closed) and closes the file; with no chunk written, writes the empty table of ``channels``.
        Later calls do nothing."""
        import numpy as np

        if self._closed:
            return
        self._closed = True
        try:
            self.flush()
        finally:
            self._thread.shutdown()
            if self._writer is None:
                write_table(self.path, typed({c: np.zeros(0) for c in channels}))
            else:
                self._writer.close()
                self._writer = None


def read(path: str | pathlib.Path, channels: Iterable[str] | None = None):
    """The telemetry table of ``path`` as a DataFrame, only ``channels`` (those present) if given."""
    import pyarrow.parquet as pq

    if channels is not None:
        present = set(pq.read_schema(path).names)
        channels = [c for c in channels if c in present]
    return pq.read_table(path, columns=channels).to_pandas()


def read_columns(path: str | pathlib.Path) -> dict[str, np.ndarray]:
    """A small Parquet table of numbers (targets, passes) as float64 arrays by column."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    return {c: _to_float(table.column(c)) for c in table.column_names}


def _float(values: Any) -> np.ndarray:
    """A column as float64 (flags 0/1, missing values NaN)."""
    import numpy as np

    if hasattr(values, "to_numpy"):        # a pandas Series
        return np.asarray(values.to_numpy(dtype=float, na_value=np.nan), dtype=float)
    return np.asarray(values, dtype=float)


class Telemetry:
    """Telemetry read chunk by chunk: ``columns`` (channel names), ``num_rows``, the chosen channels
    of each chunk as float64 arrays (:meth:`chunks`) and of single rows (:meth:`at`)."""

    columns: tuple[str, ...]
    num_rows: int

    def chunks(self, channels: Sequence[str]) -> Iterator[dict[str, np.ndarray]]:
        raise NotImplementedError

    def at(self, rows: Sequence[int], channels: Sequence[str]) -> dict[str, np.ndarray]:
        raise NotImplementedError


class MemoryTelemetry(Telemetry):
    """A table already in memory (a DataFrame, or arrays by channel): one chunk."""

    def __init__(self, table: Any):
        self._table = table
        self.columns = tuple(table.keys())
        self.num_rows = num_rows(table)

    def chunks(self, channels: Sequence[str]) -> Iterator[dict[str, np.ndarray]]:
        if self.num_rows:
            yield {c: _float(self._table[c]) for c in channels}

    def at(self, rows: Sequence[int], channels: Sequence[str]) -> dict[str, np.ndarray]:
        import numpy as np

        return {c: _float(self._table[c])[np.asarray(rows, dtype=int)] for c in channels}


class ParquetTelemetry(Telemetry):
    """A telemetry Parquet file, read one row group at a time (only the channels asked for)."""

    def __init__(self, path: str | pathlib.Path):
        import numpy as np
        import pyarrow.parquet as pq

        self.path = pathlib.Path(path)
        self._file = pq.ParquetFile(self.path)
        self.columns = tuple(self._file.schema_arrow.names)
        self.num_rows = self._file.metadata.num_rows
        sizes = [self._file.metadata.row_group(i).num_rows for i in range(self._file.num_row_groups)]
        self._starts = np.concatenate([[0], np.cumsum(sizes)]).astype(int)

    def _group(self, i: int, channels: Sequence[str]) -> dict[str, np.ndarray]:
        group = self._file.read_row_group(i, columns=list(channels))
        return {c: _to_float(group.column(c)) for c in channels}

    def chunks(self, channels: Sequence[str]) -> Iterator[dict[str, np.ndarray]]:
        for i in range(self._file.num_row_groups):
            if self._starts[i + 1] > self._starts[i]:
                yield self._group(i, channels)

    def at(self, rows: Sequence[int], channels: Sequence[str]) -> dict[str, np.ndarray]:
        import numpy as np

        rows = np.asarray(rows, dtype=int)
        out = {c: np.empty(rows.size) for c in channels}
        groups = np.searchsorted(self._starts, rows, side="right") - 1
        for g in np.unique(groups):
            values = self._group(int(g), channels)
            sel = groups == g
            for c in channels:
                out[c][sel] = values[c][rows[sel] - self._starts[g]]
        return out


def open_telemetry(source: Any) -> Telemetry:
    """``source`` as :class:`Telemetry`: a Parquet file's path, a DataFrame, arrays by channel,
    or a :class:`Telemetry` (returned as it is)."""
    if isinstance(source, Telemetry):
        return source
    if isinstance(source, (str, os.PathLike)):
        return ParquetTelemetry(source)
    return MemoryTelemetry(source)


__all__ = ["BOOL_CHANNELS", "INT_CHANNELS", "MemoryTelemetry", "ParquetStream", "ParquetTelemetry", "Telemetry",
           "arrow_table", "frame", "num_rows", "open_telemetry", "read", "read_columns", "typed", "write_table"]
