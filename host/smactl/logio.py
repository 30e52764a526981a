"""Telemetry logs: a CSV writer safe to kill, an optional Parquet writer, and a reader.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

CSV columns: seq, tick, dropped, then the signals in the device's bit order, one row per
telemetry record. Rows are flushed every FLUSH_ROWS, so a killed writer loses at most that
many; close() (called on SIGINT, SIGTERM and SIGHUP by the CLI) writes the rest.
"""

from __future__ import annotations

import importlib.util
import os
import threading

from smactl import protocol as p
from smactl.transport import MissingPackageError

FLUSH_ROWS = 250
HEADER = ("seq", "tick", "dropped")


def _columns(t: p.Telemetry) -> list[str]:
    order = {n: i for i, n in enumerate(p.SIGNALS)}
    return sorted(t.raw, key=lambda n: order.get(n, len(order)))


def _cell(v) -> str:
    return repr(v) if isinstance(v, float) else str(v)


class CsvLogWriter:
    """Append records as CSV rows; usable as a telemetry callback from the reader thread."""

    def __init__(self, path: str | os.PathLike):
        self.path = path
        self._file = open(path, "w", buffering=1 << 16)  # noqa: SIM115 - closed in close()
        self._columns: list[str] | None = None
        self._lock = threading.Lock()
        self.rows = 0
        self.last_tick = -1

    def __call__(self, t: p.Telemetry) -> None:
        with self._lock:
            if self._file is None:
                return
            self.last_tick = t.tick
            if self._columns is None:
                self._columns = _columns(t)
                self._file.write(",".join((*HEADER, *self._columns)) + "\n")
            cells = [str(t.seq), str(t.tick), str(t.dropped)]
            cells += [_cell(t.values[n]) for n in self._columns]
            self._file.write(",".join(cells) + "\n")
            self.rows += 1
            if self.rows % FLUSH_ROWS == 0:
                self._file.flush()

    def close(self) -> None:
        with self._lock:
            if self._file is not None:
                self._file.flush()
                os.fsync(self._file.fileno())
                self._file.close()
                self._file = None


class ParquetLogWriter:
    """Collect records and write one Parquet file at close (needs pyarrow)."""

    def __init__(self, path: str | os.PathLike):
        log_format(path, "parquet")  # fail now, not at close, when pyarrow is missing
        self.path = path
        self._rows: list[p.Telemetry] = []
        self._lock = threading.Lock()
        self._closed = False

    @property
    def rows(self) -> int:
        return len(self._rows)

    @property
    def last_tick(self) -> int:
        return self._rows[-1].tick if self._rows else -1

    def __call__(self, t: p.Telemetry) -> None:
        with self._lock:
            if not self._closed:
                self._rows.append(t)

    def close(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        with self._lock:
            if self._closed:
                return
            self._closed = True
            cols = _columns(self._rows[0]) if self._rows else []
            table = {h: [getattr(t, h) for t in self._rows] for h in HEADER}
            table.update({n: [t.values[n] for t in self._rows] for n in cols})
            pq.write_table(pa.table(table), self.path)


def log_format(path: str | os.PathLike, fmt: str | None = None) -> str:
    """'csv' unless fmt is 'parquet' or the path ends in .parquet; MissingPackageError for
    Parquet without pyarrow, so the CLI can refuse before it opens a device."""
    if fmt is None:
        fmt = "parquet" if str(path).endswith(".parquet") else "csv"
    if fmt == "parquet" and importlib.util.find_spec("pyarrow") is None:
        raise MissingPackageError("Parquet logs need pyarrow (pip install pyarrow); "
                                  "or log to CSV with --format csv")
    return fmt


def open_writer(path: str | os.PathLike, fmt: str | None = None):
    """A ParquetLogWriter or CsvLogWriter, as log_format decides."""
    if log_format(path, fmt) == "parquet":
        return ParquetLogWriter(path)
    return CsvLogWriter(path)


def read_log(path: str | os.PathLike) -> dict:
    """Columns of a CSV or Parquet log as numpy arrays (ints for the counters)."""
    import numpy as np

    if str(path).endswith(".parquet"):
        import pyarrow.parquet as pq

        return {k: np.asarray(v) for k, v in pq.read_table(path).to_pydict().items()}
    with open(path) as f:
        names = f.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    out = {}
    for i, n in enumerate(names):
        col = data[:, i] if data.size else np.empty(0)
        out[n] = col.astype(np.int64) if n in HEADER else col
    return out
