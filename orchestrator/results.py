"""A results folder read back: ``results.csv`` as columns, with ``run.json`` and ``metrics.json``."""

import json
import os
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError, Problem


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


def load_series(csv_path):
    """Read a ``results.csv`` into ``{column: ndarray}`` (a :class:`ColumnSeries` for a long table).

    Raises
    ------
    InputError
        The file is missing, unreadable, not a results table (no ``time``
        column first, a value that is not a number, rows of different lengths).
    """
    import pandas as pd

    csv_path = Path(csv_path)
    if not csv_path.is_file():
        raise InputError([Problem(csv_path.parent, csv_path.name, "is missing",
                                  "give a results folder written by `python -m orchestrator run`")])
    try:
        columns, rows = _shape(csv_path)
        if rows > LAZY_ROWS:
            return ColumnSeries.from_csv(csv_path, columns, rows)
        frame = pd.read_csv(csv_path, engine="c", dtype=float, encoding="utf-8")
    except (ValueError, OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as error:
        raise InputError([Problem(csv_path, "-", f"is not a results table: {_first_line(error)}",
                                  "rerun the system to write it again")]) from None
    _check_header(csv_path, list(frame.columns))
    return {name: frame[name].to_numpy(dtype=float) for name in frame.columns}


def _check_header(csv_path, columns):
    if not columns or columns[0] != "time" or len(set(columns)) != len(columns):
        raise InputError([Problem(csv_path, "header", "does not start with 'time' or names a column twice",
                                  "give a results.csv written by `python -m orchestrator run`")])


def _shape(csv_path):
    """The header's column names and the number of data rows, without holding the file in memory."""
    import csv

    with open(csv_path, encoding="utf-8", newline="") as handle:
        reader = csv.reader(handle)
        columns = next(reader, [])
        header_lines = reader.line_num
    lines = 0
    with open(csv_path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            lines += block.count(b"\n")
            last = block
    if lines and not last.endswith(b"\n"):
        lines += 1
    return columns, max(0, lines - header_lines)


class ColumnSeries(Mapping):
    """The columns of a long results table, stored column by column in a temporary file.

    Reading it streams the CSV (:data:`CHUNK_ROWS` rows at a time) into the
    column store; a column is read back when asked for, and the last
    :attr:`CACHED` columns asked for are kept. So memory holds a few columns,
    not the run: an hour at 200 Hz is 5.8 MB per column.
    """

    CACHED = 8

    def __init__(self, columns, rows, store):
        self.columns = list(columns)
        self.rows = rows
        self._store = store
        self._index = {name: i for i, name in enumerate(self.columns)}
        self._cache = OrderedDict()

    @classmethod
    def from_csv(cls, csv_path, columns, rows):
        import tempfile

        import numpy as np
        import pandas as pd

        _check_header(csv_path, columns)
        store = tempfile.TemporaryFile(prefix="orchestrator_columns_")
        fd = store.fileno()
        first = 0
        for chunk in pd.read_csv(csv_path, engine="c", dtype=float, encoding="utf-8", chunksize=CHUNK_ROWS):
            block = chunk.to_numpy(dtype=np.float64)
            if first + len(block) > rows or block.shape[1] != len(columns):
                raise ValueError("rows of another length than the header")
            for index in range(block.shape[1]):
                os.pwrite(fd, np.ascontiguousarray(block[:, index]).tobytes(), (index * rows + first) * 8)
            first += len(block)
        return cls(columns, first, store)

    def __getitem__(self, name):
        import numpy as np

        if name in self._cache:
            self._cache.move_to_end(name)
            return self._cache[name]
        index = self._index[name]
        data = os.pread(self._store.fileno(), self.rows * 8, index * self.rows * 8)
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
                      ("series", lambda: load_series(folder / "results.csv"))):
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
