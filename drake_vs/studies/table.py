"""The results table a sweep streams its records to, keyed by run.

``ResultsTable("out/sweep.parquet")`` (or ``.csv``) keeps two files:

* ``sweep.journal.jsonl`` -- one JSON record per line, appended and flushed as each run
  finishes: what an interrupted sweep leaves behind, and what a sweep started again reads to
  skip the runs already done;
* ``sweep.parquet`` (pyarrow) or ``sweep.csv`` -- the table itself, rewritten whole (atomically)
  every ``checkpoint_s`` seconds and at the end.  Without pyarrow a ``.parquet`` table falls
  back to ``.csv`` beside it.

Columns: the union of the records' fields, the common ones first (see
:data:`~drake_vs.studies.runs.RECORD_FIELDS`); a field a record lacks is empty.
"""

from __future__ import annotations

import csv
import json
import os
import time
from pathlib import Path

from drake_vs.studies.runs import RECORD_FIELDS


def have_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def columns_of(records: list[dict]) -> list[str]:
    """The common fields first, then every other field in order of first appearance."""
    seen = dict.fromkeys(RECORD_FIELDS)
    for record in records:
        seen.update(dict.fromkeys(record))
    return list(seen)


class ResultsTable:
    """See the module docstring.  ``path`` ends in ``.parquet`` or ``.csv``."""

    def __init__(self, path, checkpoint_s: float = 30.0):
        path = Path(path)
        if path.suffix not in (".parquet", ".csv"):
            raise ValueError(f"results table {path}: expected a .parquet or .csv file name")
        if path.suffix == ".parquet" and not have_pyarrow():
            path = path.with_suffix(".csv")
        self.path = path
        self.journal = path.with_name(path.stem + ".journal.jsonl")
        self.checkpoint_s = checkpoint_s
        self._records: dict[str, dict] = {}
        self._last_write = time.monotonic()
        self._load()

    @property
    def format(self) -> str:
        return self.path.suffix[1:]

    def _load(self) -> None:
        if not self.journal.is_file():
            return
        with open(self.journal) as f:
            for line in f:
                line = line.strip()
                if not line:
                    continue
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:  # a line cut by an interruption: that run runs again
                    continue
                self._records[record["key"]] = record

    def _ends_with_newline(self) -> bool:
        with open(self.journal, "rb") as f:
            f.seek(-1, os.SEEK_END)
            return f.read(1) == b"\n"

    def done(self) -> dict[str, dict]:
        """Records already in the table, by key."""
        return dict(self._records)

    def add(self, records: list[dict]) -> None:
        """Append records to the journal (flushed) and rewrite the table if a checkpoint is due."""
        self.journal.parent.mkdir(parents=True, exist_ok=True)
        cut = self.journal.is_file() and self.journal.stat().st_size > 0 and not self._ends_with_newline()
        with open(self.journal, "a") as f:
            if cut:  # an interrupted write left half a line: end it (it is skipped on reading)
                f.write("\n")
            for record in records:
                f.write(json.dumps(record) + "\n")
                self._records[record["key"]] = record
            f.flush()
            os.fsync(f.fileno())
        if time.monotonic() - self._last_write > self.checkpoint_s:
            self.write()

    def write(self, order: list[str] | None = None) -> Path:
        """Rewrite the table from every record (in ``order`` of keys where given)."""
        records = list(self._records.values()) if order is None else [self._records[k] for k in order
                                                                        if k in self._records]
        columns = columns_of(records)
        rows = [{c: r.get(c) for c in columns} for r in records]
        tmp = self.path.with_name(self.path.name + ".tmp")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            pq.write_table(pa.Table.from_pylist(rows), tmp)
        else:
            with open(tmp, "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=columns)
                writer.writeheader()
                writer.writerows(rows)
        os.replace(tmp, self.path)
        self._last_write = time.monotonic()
        return self.path


def read_table(path) -> list[dict]:
    """The rows of a results table written by :class:`ResultsTable` (Parquet or CSV)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
