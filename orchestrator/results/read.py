"""A results folder read back: its results file (CSV, Parquet or MAT) as columns, with ``run.json`` and
``metrics.json``."""

import csv
import json
import os
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..observer import matv4
from ..errors import InputError, Problem
from ..observer.result_formats import RESULT_FILES


@dataclass
class RunData:
    """One run's results.

    Attributes
    ----------
    label : str
        How reports name the run.
    series : dict of ndarray
        ``time`` and one column per ``instance.variable``, SI units.
    info : dict
        The run's ``run.json``.
    metrics : dict
        The run's ``metrics.json`` (empty when there is none).
    """

    label: str
    series: dict
    info: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)


#: Above this many rows a results table is read into a column store on disk, not into memory (see
#: :class:`ColumnSeries`); below it, into a dict of arrays.
LAZY_ROWS = 100_000
#: Figures show at most about this many rows of a run (every k-th row of a longer one; see :func:`for_figures`).
FIGURE_ROWS = 20_000
#: Rows parsed at a time when streaming a long table.
CHUNK_ROWS = 5_000


def load_series(path):
    """Read a run's results into ``{column: ndarray}`` (a :class:`ColumnSeries` for a long table).

    Parameters
    ----------
    path : str or Path
        A results folder, or its results file: ``results.csv``,
        ``results.parquet`` or ``results.mat`` (:func:`results_file`). A
        ``results.csv`` that is not there is looked for in the other formats
        beside it, so code that names ``results.csv`` reads any format.

    Every format gives the same arrays, bit for bit. Neither pandas nor, for a
    CSV or MAT file, pyarrow is imported (they cost the ``run`` command half
    a second): CSV is parsed by numpy's C reader, whose float parsing is
    correctly rounded, so every ``repr``-written value reads back as the
    same double.

    Raises
    ------
    InputError
        No results file, or one that cannot be read or is not a results table
        (no ``time`` column first, a column named twice, a value that is not
        a number, rows of different lengths).
    """
    path = results_file(path)
    readers = {".csv": _read_csv, ".parquet": _read_parquet, ".mat": _read_mat}
    try:
        return readers.get(path.suffix, _read_csv)(path)
    except InputError:
        raise
    except (ValueError, OSError, UnicodeDecodeError, csv.Error) as error:
        raise InputError([Problem(path, "-", f"is not a results table: {_first_line(error)}",
                                  "rerun the system to write it again")]) from None


def results_file(path):
    """The results file of a folder (or ``path`` itself if it is a file); :class:`InputError` if there is none.

    A folder written by ``run`` holds one of ``results.csv``,
    ``results.parquet`` and ``results.mat`` (``--overwrite`` removes all
    three); if several are there, the first in that order is read.
    """
    path = Path(path)
    if path.is_file():
        return path
    named = path.name in RESULT_FILES.values() and not path.is_dir()
    folder = path.parent if named else path
    for name in RESULT_FILES.values():
        if (folder / name).is_file():
            return folder / name
    missing = path.name if named else RESULT_FILES["csv"]
    others = " or ".join(name for name in RESULT_FILES.values() if name != missing)
    raise InputError([Problem(folder, missing, f"is missing (and there is no {others})",
                              "give a results folder written by `python -m orchestrator run`")])


def _check_header(path, columns):
    if not columns or columns[0] != "time" or len(set(columns)) != len(columns):
        raise InputError([Problem(path, "header", "does not start with 'time' or names a column twice",
                                  f"give a {path.name} written by `python -m orchestrator run`")])


def _shape(csv_path):
    """The header's column names, the number of data rows and of header lines, without holding the file."""
    with open(csv_path, encoding="utf-8", newline="") as handle:
        reader = csv.reader(handle)
        columns = next(reader, [])
        header_lines = reader.line_num
    lines = 0
    last = b""
    with open(csv_path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            lines += block.count(b"\n")
            last = block
    if lines and not last.endswith(b"\n"):
        lines += 1
    return columns, max(0, lines - header_lines), header_lines


def _parse_rows(lines, width):
    """Rows of comma-separated numbers (a file or a list of lines) as a 2-D array of ``width`` columns."""
    import warnings

    import numpy as np

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "input contained no data": an empty table is fine
        rows = np.loadtxt(lines, delimiter=",", dtype=np.float64, ndmin=2, comments=None, encoding="utf-8")
    if rows.size == 0:
        return np.empty((0, width))
    if rows.shape[1] != width:
        raise ValueError(f"rows of {rows.shape[1]} values under a header of {width} columns")
    return rows


def _columns_of(columns, rows):
    """``{name: contiguous column}`` of a 2-D array of rows."""
    import numpy as np

    by_column = np.ascontiguousarray(rows.T)
    return {name: by_column[index] for index, name in enumerate(columns)}


def _read_csv(path):
    columns, rows, header_lines = _shape(path)
    if not columns:
        raise ValueError("it is empty")
    _check_header(path, columns)
    if rows > LAZY_ROWS:
        return ColumnSeries.from_blocks(columns, rows, _csv_blocks(path, header_lines, len(columns)))
    with open(path, encoding="utf-8", newline="") as handle:
        for _ in range(header_lines):
            next(handle)
        return _columns_of(columns, _parse_rows(handle, len(columns)))


def _csv_blocks(path, header_lines, width):
    """The data rows of a CSV file, :data:`CHUNK_ROWS` at a time."""
    import itertools

    with open(path, encoding="utf-8", newline="") as handle:
        for _ in range(header_lines):
            next(handle)
        while True:
            lines = list(itertools.islice(handle, CHUNK_ROWS))
            if not lines:
                return
            yield _parse_rows(lines, width)


def _read_parquet(path):
    import numpy as np
    import pyarrow.parquet as pq

    data = pq.ParquetFile(path)
    columns = list(data.schema_arrow.names)
    _check_header(path, columns)
    rows = data.metadata.num_rows

    def block(table):
        return np.column_stack([_float_values(table.column(index)) for index in range(table.num_columns)])

    if rows > LAZY_ROWS:
        return ColumnSeries.from_blocks(columns, rows, (block(data.read_row_group(index))
                                                        for index in range(data.num_row_groups)))
    table = data.read()
    return {name: _float_values(table.column(index)) for index, name in enumerate(columns)}


def _float_values(column):
    """A Parquet column (a chunked array) as doubles, from its buffers.

    (``to_numpy()`` would import pandas, half a second of the ``run`` command.)
    """
    import numpy as np
    import pyarrow as pa

    parts = []
    for chunk in column.chunks:
        if chunk.null_count:
            raise ValueError("a column holds empty values")
        if chunk.type != pa.float64():
            try:
                chunk = chunk.cast(pa.float64())
            except pa.ArrowException:
                raise ValueError(f"a column of type {chunk.type} does not hold numbers") from None
        parts.append(np.frombuffer(chunk.buffers()[1], dtype=np.float64, count=len(chunk), offset=chunk.offset * 8))
    return np.concatenate(parts) if parts else np.empty(0)


def _read_mat(path):
    import numpy as np

    layout = matv4.read_layout(path)
    sources = matv4.column_sources(layout)
    columns = [source[0] for source in sources]
    _check_header(path, columns)
    rows = layout["data_2"][1]

    def block(first, count):
        values = matv4.read_rows(path, layout, first, count)
        picked = [values[:, row] if matrix == 2 else np.full(len(values), layout["data_1"][row, 0])
                  for _, matrix, row, _ in sources]
        return np.column_stack([-v if sign < 0 else v for v, (_, _, _, sign) in zip(picked, sources)])

    if rows > LAZY_ROWS:
        return ColumnSeries.from_blocks(columns, rows, (block(first, CHUNK_ROWS)
                                                        for first in range(0, rows, CHUNK_ROWS)))
    return _columns_of(columns, block(0, rows) if rows else np.empty((0, len(columns))))


class ColumnSeries(Mapping):
    """The columns of a long results table, stored column by column in a temporary file.

    Reading it streams the table (:data:`CHUNK_ROWS` rows or a row group at a
    time) into the column store; a column is read back when asked for, and
    the last :attr:`CACHED` columns asked for are kept. So memory holds a few
    columns, not the run: an hour at 200 Hz is 5.8 MB per column.
    """

    CACHED = 8

    def __init__(self, columns, rows, store, stride=None):
        self.columns = list(columns)
        self.rows = rows
        self._stride = rows if stride is None else stride  # rows of room per column in the store
        self._store = store
        self._index = {name: i for i, name in enumerate(self.columns)}
        self._cache = OrderedDict()

    @classmethod
    def from_blocks(cls, columns, rows, blocks):
        """A column store of the 2-D arrays ``blocks`` (rows of ``len(columns)`` values, at most ``rows`` rows)."""
        import tempfile

        import numpy as np

        store = tempfile.TemporaryFile(prefix="orchestrator_columns_")
        fd = store.fileno()
        first = 0
        for block in blocks:
            if not len(block):
                continue
            if first + len(block) > rows or block.shape[1] != len(columns):
                raise ValueError("rows of another length than the header")
            for index in range(block.shape[1]):
                os.pwrite(fd, np.ascontiguousarray(block[:, index], dtype=np.float64).tobytes(),
                          (index * rows + first) * 8)
            first += len(block)
        return cls(columns, first, store, stride=rows)

    def __getitem__(self, name):
        import numpy as np

        if name in self._cache:
            self._cache.move_to_end(name)
            return self._cache[name]
        index = self._index[name]
        data = os.pread(self._store.fileno(), self.rows * 8, index * self._stride * 8)
        values = np.frombuffer(bytearray(data), dtype=np.float64)
        self._cache[name] = values
        while len(self._cache) > self.CACHED:
            self._cache.popitem(last=False)
        return values

    def __iter__(self):
        return iter(self.columns)

    def __len__(self):
        return len(self.columns)

    def __contains__(self, name):
        return name in self._index


def for_figures(series, max_rows=FIGURE_ROWS):
    """``series`` as figures show it: unchanged up to ``max_rows`` rows, else every k-th row (and the last).

    Metrics are computed from every row; a figure of 720 000 points per line
    would only make the report large and slow to draw.
    """
    import numpy as np

    rows = len(series["time"]) if "time" in series else 0
    if rows <= max_rows:
        return series
    step = -(-rows // max_rows)
    keep = np.unique(np.append(np.arange(0, rows, step), rows - 1))
    return {name: np.asarray(series[name])[keep] for name in series}


def _first_line(error):
    text = str(error).strip().splitlines()
    return text[0] if text else type(error).__name__


def read_json_object(path):
    """A JSON file holding an object (``{}`` when the file is missing); :class:`InputError` when it is broken."""
    path = Path(path)
    if not path.exists():
        return {}
    try:
        value = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError, RecursionError) as error:
        raise InputError([Problem(path, "-", f"cannot be read as JSON: {_first_line(error)}",
                                  "rerun the system to write it again")]) from None
    if not isinstance(value, dict):
        raise InputError([Problem(path, "-", "is not a JSON object", "rerun the system to write it again")])
    return value


def read_run(folder, label=None):
    """Load a results folder written by ``python -m orchestrator run``, every problem as :class:`InputError`."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError([Problem(folder, "-", "is not a folder", "give a results folder written by `run`")])
    problems = []
    parts = {}
    for key, read in (("info", lambda: read_json_object(folder / "run.json")),
                      ("metrics", lambda: read_json_object(folder / "metrics.json")),
                      ("series", lambda: load_series(folder))):
        try:
            parts[key] = read()
        except InputError as error:
            problems.extend(error.problems)
    if problems:
        raise InputError(problems)
    info = parts["info"]
    name = info.get("system")
    return RunData(label or (name if isinstance(name, str) else folder.name), parts["series"], info,
                   parts["metrics"])


def load_run(folder, label=None):
    """Load a results folder written by ``python -m orchestrator run`` (see :func:`read_run`)."""
    return read_run(folder, label)
