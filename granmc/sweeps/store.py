"""Durable, resumable sweep files: CSV (always) and Parquet (pyarrow, optional).

CSV layout
----------
::

    # granmc-sweep sha256=<digest> definition=<JSON of the sweep definition>
    point,<swept inputs>,<outputs>,seed,samples,seconds,method,warnings,error
    0,0.1,...
    3,0.4,...

Rows are in completion order, not grid order (``point`` is the grid index);
:func:`read_rows` sorts them.  Floats are written with ``repr``: they read
back bit for bit.  An empty field is "not applicable" (e.g. the standard error
of a deterministic closure).

Durability
----------
* the file is created atomically (header written to a temporary file,
  fsync, ``os.replace``, fsync of the directory);
* each row is one ``os.write`` of the complete line on an ``O_APPEND``
  descriptor, then ``os.fsync``: a finished row survives ``kill -9`` and
  power loss;
* a write that fails part-way (full disk) is cut back to the last complete
  row (``ftruncate``) before the error propagates;
* on open, a trailing line without its newline (a write interrupted by
  ``kill -9``) is truncated; every remaining row must be complete and its
  point index unique, else the file is refused as corrupt.

A file whose definition digest differs from the sweep's is refused
(:class:`SweepMismatchError`), so two studies are never mixed.

Parquet
-------
A ``.parquet`` output is journalled in ``FILE.partial.csv`` (the CSV above)
and written once, atomically, when every point is done (sorted by point, the
definition in the schema metadata); the journal is then removed.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os

from ..errors import InputError

__all__ = ["SweepMismatchError", "CsvStore", "ParquetStore", "open_store", "read_rows",
           "read_header", "format_value"]

MAGIC = "# granmc-sweep"


class SweepMismatchError(InputError):
    """The output file holds another sweep (or is no sweep file)."""


def format_value(v) -> str:
    """One CSV field: floats by ``repr`` (exact round trip), None/NaN-free."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if hasattr(v, "item"):                   # numpy scalar
        return format_value(v.item())
    return str(v).replace("\n", " ").replace("\r", " ")


def _header_line(digest: str, definition: dict) -> str:
    return f"{MAGIC} sha256={digest} definition={json.dumps(definition, sort_keys=True, allow_nan=False)}\n"


def _csv_line(fields) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(fields)
    return buf.getvalue().encode("utf-8")


def _fsync_dir(path: str) -> None:
    try:
        fd = os.open(os.path.dirname(os.path.abspath(path)) or ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _parse_header(line: str, path: str, hint: str = "; choose another --out") -> tuple[str, dict]:
    """``hint``: what to do, for the file a sweep would write (read alone: none)."""
    if not line.startswith(MAGIC + " sha256="):
        raise SweepMismatchError(f"{path} exists and is not a granmc sweep file{hint}")
    rest = line[len(MAGIC + " sha256="):]
    digest, _, d = rest.partition(" definition=")
    try:
        return digest.strip(), json.loads(d)
    except json.JSONDecodeError:
        raise SweepMismatchError(f"{path}: unreadable sweep header{hint}") from None


def read_header(path: str) -> tuple[str, dict, list[str]]:
    """(digest, definition, columns) of a sweep CSV or Parquet file."""
    if str(path).endswith(".parquet"):
        import pyarrow.parquet as pq
        md = pq.read_schema(path).metadata or {}
        if b"granmc_sweep" not in md:
            raise SweepMismatchError(f"{path} is not a granmc sweep file")
        h = json.loads(md[b"granmc_sweep"])
        return h["digest"], h["definition"], list(h["columns"])
    with open(path, encoding="utf-8", newline="") as f:
        digest, d = _parse_header(f.readline(), path, hint="")
        cols = next(csv.reader([f.readline()]), [])
    return digest, d, cols


def _complete_rows(lines, ncols: int, path: str) -> list:
    """``[(point, fields)]`` of the complete data lines ``lines`` (the header's two
    lines and the piece after the last newline left out); a line that is not a
    row (another field count, a point that is not an integer, a point twice) is
    corruption, refused: the one check of resuming a sweep and of reading it."""
    out, seen = [], set()
    for n, fields in enumerate(csv.reader(lines), start=3):
        if len(fields) != ncols:
            raise SweepMismatchError(f"{path}: line {n} is corrupt ({len(fields)} fields, "
                                     f"expected {ncols})")
        try:
            p = int(fields[0])
        except ValueError:
            raise SweepMismatchError(f"{path}: line {n} is corrupt (point {fields[0]!r})") from None
        if p in seen:
            raise SweepMismatchError(f"{path}: point {p} appears twice (line {n})")
        seen.add(p)
        out.append((p, fields))
    return out


def read_rows(path: str) -> tuple[dict, list[dict]]:
    """(definition, rows sorted by point) of a sweep file; values are strings
    for CSV (as written) and typed for Parquet."""
    if str(path).endswith(".parquet"):
        import pyarrow.parquet as pq
        _, d, _ = read_header(path)
        return d, pq.read_table(path).to_pylist()
    _, d, cols = read_header(path)
    with open(path, encoding="utf-8", newline="") as f:
        lines = f.read().split("\n")[2:]
    # the last piece, after the last newline, is a row being written (or cut by a kill)
    rows = [dict(zip(cols, fields)) for _, fields in _complete_rows(lines[:-1], len(cols), path)]
    rows.sort(key=lambda r: int(r["point"]))
    return d, rows


class CsvStore:
    """Append-only durable CSV of one sweep.

    Parameters
    ----------
    path : str
    digest : str
        The sweep's definition digest.
    definition : dict
        The sweep definition (stored in the header line).
    columns : list of str
        Column names; the first must be ``"point"``.
    """

    def __init__(self, path: str, digest: str, definition: dict, columns: list[str]):
        if columns[0] != "point":
            raise ValueError("the first column must be 'point'")
        self.path, self.digest, self.definition = str(path), digest, definition
        self.columns = list(columns)
        self._fd = None
        self._size = 0
        self.done: set[int] = set()

    _write = staticmethod(os.write)          # replaceable in tests (full-disk simulation)

    # -- opening -----------------------------------------------------------
    def open(self) -> set[int]:
        """Create the file or validate and repair it; return the done point indices."""
        if not os.path.exists(self.path) or os.path.getsize(self.path) == 0:
            self._create()
        else:
            self._recover()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        self._size = os.fstat(self._fd).st_size
        return set(self.done)

    def _create(self) -> None:
        head = _header_line(self.digest, self.definition).encode() + _csv_line(self.columns)
        tmp = f"{self.path}.tmp{os.getpid()}"
        with open(tmp, "wb") as f:
            f.write(head)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)
        _fsync_dir(self.path)
        self.done = set()

    def _recover(self) -> None:
        with open(self.path, "rb") as f:
            data = f.read()
        end = data.rfind(b"\n") + 1
        first = data.split(b"\n", 1)[0].decode("utf-8", "replace")
        digest, _ = _parse_header(first + "\n", self.path)
        if digest != self.digest:
            raise SweepMismatchError(
                f"{self.path} holds a different sweep (definition sha256 {digest[:12]}..., this "
                f"one {self.digest[:12]}...); use another --out, or delete the file to start over")
        if end < len(data):                 # a row cut by kill -9: drop it
            os.truncate(self.path, end)
            data = data[:end]
        lines = data.decode("utf-8").split("\n")
        if len(lines) < 3:                  # header only partly there: rewrite it
            self._create()
            return
        cols = next(csv.reader([lines[1]]))
        if cols != self.columns:
            raise SweepMismatchError(f"{self.path}: columns differ from this sweep's; use another --out")
        self.done = {p for p, _ in _complete_rows(lines[2:-1], len(self.columns), self.path)}

    # -- writing -----------------------------------------------------------
    def append(self, row: dict) -> None:
        """Write one complete row durably (one write, fsync); on failure cut the
        file back to its last complete row and re-raise."""
        p = int(row["point"])
        if p in self.done:
            raise ValueError(f"point {p} is already in {self.path}")
        line = _csv_line([format_value(row.get(c)) for c in self.columns])
        try:
            view = memoryview(line)
            while view:
                n = self._write(self._fd, view)
                view = view[n:]
            os.fsync(self._fd)
        except BaseException:
            try:
                os.ftruncate(self._fd, self._size)
                os.fsync(self._fd)
            except OSError:
                pass                      # _recover drops a partial line on the next open
            raise
        self._size += len(line)
        self.done.add(p)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def finish(self, total: int) -> None:
        self.close()


class ParquetStore(CsvStore):
    """Parquet output journalled in ``FILE.partial.csv`` (see the module docstring)."""

    def __init__(self, path, digest, definition, columns, types: dict):
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise InputError('a .parquet --out needs pyarrow: pip install ".[parquet]"') from None
        super().__init__(str(path) + ".partial.csv", digest, definition, columns)
        self.final, self.types = str(path), dict(types)

    def open(self) -> set[int]:
        if os.path.exists(self.final):
            digest, d, _ = read_header(self.final)
            if digest != self.digest:
                raise SweepMismatchError(
                    f"{self.final} holds a different sweep (definition sha256 {digest[:12]}..., "
                    f"this one {self.digest[:12]}...); use another --out")
            import pyarrow.parquet as pq
            self.done = set(pq.read_table(self.final, columns=["point"]).column("point").to_pylist())
            return set(self.done)
        return super().open()

    def finish(self, total: int) -> None:
        self.close()
        if os.path.exists(self.final) or len(self.done) < total:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq
        _, rows = read_rows(self.path)
        conv = {int: lambda s: int(s) if s != "" else None,
                float: lambda s: float(s) if s != "" else None,
                str: lambda s: s}
        data = {c: [conv[self.types.get(c, str)](r[c]) for r in rows] for c in self.columns}
        arrow = {int: pa.int64(), float: pa.float64(), str: pa.string()}
        schema = pa.schema([(c, arrow[self.types.get(c, str)]) for c in self.columns],
                           metadata={"granmc_sweep": json.dumps(
                               {"digest": self.digest, "definition": self.definition,
                                "columns": self.columns})})
        tmp = f"{self.final}.tmp{os.getpid()}"
        pq.write_table(pa.table(data, schema=schema), tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.final)
        _fsync_dir(self.final)
        os.remove(self.path)


#: the sweep file formats, by suffix
SUFFIXES = (".csv", ".parquet")


def open_store(path: str, digest: str, definition: dict, columns: list[str], types: dict) -> CsvStore:
    """The store for ``path`` (Parquet when it ends in ``.parquet``), not yet opened.
    Another suffix than .csv or .parquet is refused: the file would not be what
    its name says."""
    suffix = os.path.splitext(str(path))[1].lower()
    if suffix not in SUFFIXES:
        raise InputError(f"--out {path!r}: the sweep file must end in .csv or .parquet, got "
                         f"{suffix or 'no suffix'!r}")
    if str(path).endswith(".parquet"):
        return ParquetStore(path, digest, definition, columns, types)
    return CsvStore(path, digest, definition, columns)
