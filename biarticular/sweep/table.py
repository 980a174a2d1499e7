"""The table of a sweep's runs, ``DIR/runs.csv``: atomic appends, resume, refusal.

Columns: ``run`` (the run's index), one per axis field (its value: a number,
a string, or JSON text for a list or a table), one per metric (a number,
empty for none, JSON text for a list), ``status`` (``ok``, ``diverged``,
``infeasible``, ``error``), ``message`` (one line) and ``wall_s`` (the run's
wall time, s). ``pandas.read_csv`` opens it; floats are written with
``repr`` (17 significant digits), so they read back exactly.

Writing. The sweeping process is the only writer. A finished run is one
line appended with one ``write`` and flushed to disk (``os.fsync``) with
Ctrl-C held back (``_files.deferred_interrupt``): a crash can leave at most
an unfinished last line, which ``RunTable.open`` cuts off (that run is
simply not done). When the sweep is whole the file is rewritten sorted by
run, atomically (``_files.staged``), and ``runs.parquet`` is written beside
it when pyarrow is installed.

Resume and refusal. ``DIR/sweep.json`` holds the sweep's fingerprint
(``Sweep.fingerprint``: mode, metrics, base scenario, axes). Opening a
directory written by another sweep is refused (``FileExistsError``) unless
``force``, which starts the table afresh.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

from .._files import check_directory, deferred_interrupt, make_directory, staged, write_text
from ..errors import ModelError

TABLE = "runs.csv"
PARQUET = "runs.parquet"
FINGERPRINT = "sweep.json"


def columns(sweep) -> list[str]:
    """The table's header for ``sweep``."""
    return ["run", *(a.field for a in sweep.axes), *sweep.metrics, "status", "message", "wall_s"]


def cell(value) -> str:
    """One value as CSV text: repr for floats, JSON for lists and tables, '' for None."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return str(value)


def parse_cell(text: str):
    """The value of a cell: a number, a list / table (JSON), None for '', else the text."""
    if text == "":
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        pass
    if text[:1] in "[{":
        try:
            return json.loads(text)
        except ValueError:
            return text
    return text


class RunTable:
    """``DIR/runs.csv`` of one sweep (module docstring); ``RunTable.open(sweep, out)``."""

    def __init__(self, sweep, directory: Path, done: dict[int, list[str]]) -> None:
        self.sweep = sweep
        self.directory = directory
        self.path = directory / TABLE
        self.header = columns(sweep)
        #: run index -> its row's cells, the runs already in the table.
        self.done = done

    @classmethod
    def open(cls, sweep, out, *, force: bool = False) -> RunTable:
        """The table of ``sweep`` in directory ``out``: new, or resumed.

        Raises:
            FileExistsError: ``out`` holds the table of a different sweep (a
                changed file), and ``force`` is False.
            ModelError: ``runs.csv`` is not a table of this sweep (another
                header, a row of an unknown run).
            OSError: ``out`` cannot be written (the message names it).
        """
        directory = Path(out)
        check_directory(directory)
        make_directory(directory)
        stamp = directory / FINGERPRINT
        table = directory / TABLE
        fingerprint = sweep.fingerprint()
        if stamp.exists() and not force:
            old = stamp.read_text(encoding="utf-8")
            if old != fingerprint:
                raise FileExistsError(
                    f"{directory}: holds the runs of a different sweep (the sweep file changed: "
                    f"{_difference(old, fingerprint)}); give --force (force=True) to start "
                    "its table afresh, or another --out"
                )
        elif table.exists() and not stamp.exists() and not force:
            raise FileExistsError(
                f"{table}: a table without {FINGERPRINT} (not written by this sweep); give "
                "--force (force=True) to replace it"
            )
        if force or not stamp.exists():
            for name in (TABLE, PARQUET):
                if (directory / name).exists():
                    (directory / name).unlink()
            write_text(stamp, fingerprint)
        self = cls(sweep, directory, {})
        self.done = self._read() if table.exists() else {}
        if not table.exists():
            write_text(table, _line(self.header))
        return self

    def _read(self) -> dict[int, list[str]]:
        """The finished rows; an unfinished last line (a crash while appending) is cut off."""
        raw = self.path.read_bytes()
        if raw and not raw.endswith(b"\n"):
            keep = raw.rfind(b"\n") + 1
            with open(self.path, "rb+") as f:
                f.truncate(keep)
                os.fsync(f.fileno())
            raw = raw[:keep]
        rows = list(csv.reader(io.StringIO(raw.decode("utf-8"))))
        if not rows:
            write_text(self.path, _line(self.header))
            return {}
        if rows[0] != self.header:
            raise ModelError(
                f"{self.path}: its columns {rows[0]} are not this sweep's {self.header}; give "
                "--force to start afresh"
            )
        n = len(self.sweep)
        done = {}
        for number, row in enumerate(rows[1:], start=2):
            if len(row) != len(self.header) or not row[0].isdigit() or int(row[0]) >= n:
                raise ModelError(f"{self.path}: line {number} is not a row of this sweep: {row}")
            done[int(row[0])] = row
        return done

    def append(self, run, row: dict) -> list[str]:
        """Append the row of a finished run (``worker.run_one``'s dict), atomically.

        Returns:
            the row's cells.
        """
        metrics = row["metrics"]
        cells = [
            str(row["run"]),
            *(cell(v) for v in run.values),
            *(cell(metrics.get(m)) for m in self.sweep.metrics),
            row["status"],
            row["message"],
            cell(float(row["wall_s"])),
        ]
        data = _line(cells).encode("utf-8")
        with deferred_interrupt():
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
            try:
                written = os.write(fd, data)
                while written < len(data):  # a short write (a signal, a full pipe)
                    written += os.write(fd, data[written:])
                os.fsync(fd)
            finally:
                os.close(fd)
        self.done[row["run"]] = cells
        return cells

    def finish(self) -> list[Path]:
        """Rewrite the whole table sorted by run (atomically), plus Parquet if pyarrow
        is installed; returns the files written."""
        rows = [self.done[i] for i in sorted(self.done)]
        text = _line(self.header) + "".join(_line(r) for r in rows)
        written = [write_text(self.path, text)]
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            return written
        written.append(self._write_parquet(rows))
        return written

    def _write_parquet(self, rows: list[list[str]]) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq

        data = {}
        for j, name in enumerate(self.header):
            values = [parse_cell(r[j]) for r in rows]
            if name in ("status", "message") or not all(
                v is None or isinstance(v, (int, float)) for v in values
            ):
                data[name] = [r[j] for r in rows]  # text (JSON for lists)
            elif all(isinstance(v, int) for v in values):
                data[name] = values  # run, step counts
            else:
                data[name] = [math.nan if v is None else float(v) for v in values]
        target = self.directory / PARQUET
        with staged(target) as (tmp,):
            pq.write_table(pa.table(data), tmp)
        return target

    def rows(self) -> list[dict]:
        """The finished rows as dicts of values (``parse_cell``), sorted by run."""
        out = []
        for i in sorted(self.done):
            row = dict(zip(self.header, self.done[i], strict=True))
            out.append({k: (v if k in ("status", "message") else parse_cell(v))
                        for k, v in row.items()})  # fmt: skip
        return out


def read_table(path) -> list[dict]:
    """The rows of a ``runs.csv`` as dicts of values (``parse_cell``), in file order."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return [{k: (v if k in ("status", "message") else parse_cell(v)) for k, v in r.items()}
            for r in rows]  # fmt: skip


def _line(cells: list[str]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(cells)
    return buffer.getvalue()


def _difference(old: str, new: str) -> str:
    """The first top-level entry that differs between two fingerprints (for the message)."""
    try:
        a, b = json.loads(old), json.loads(new)
    except ValueError:
        return "unreadable old fingerprint"
    for key in ("mode", "metrics", "axes", "base"):
        if a.get(key) != b.get(key):
            if key == "base" and isinstance(a.get(key), dict):
                changed = sorted(k for k in set(a[key]) | set(b[key])
                                 if a[key].get(k) != b[key].get(k))  # fmt: skip
                return f"base fields {', '.join(changed)} differ"
            return f"its {key} differ"
    return "it differs"
