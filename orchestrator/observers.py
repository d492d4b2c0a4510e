"""Observers: what happens to the values recorded at every base step.

An observer gets the column names once (:meth:`start`), then one row per base
step (:meth:`observe`: the time and every slave's output buffer), and
:meth:`finish` at the end of the run, however it ended. Rows are collected in a
fixed-size block and handed on when the block is full, so memory stays bounded
whatever the run's length: a one-hour run at 200 Hz holds one block, not
720 000 rows.

* :class:`CsvObserver` writes ``results.csv`` (``time`` first, then
  ``instance.connector``) as the run goes; an interrupted run keeps every
  completed row. Floats are written with ``repr`` (shortest round-trip form),
  so a seeded run gives byte-identical files.
* :class:`MemoryObserver` keeps the columns in memory as numpy arrays, for
  tests, reports and campaign workers that only need metrics.
"""

import numpy as np

#: Rows per block (1000 rows = 5 s simulated at 200 Hz).
BLOCK_ROWS = 1000


class BlockObserver:
    """Base class: collects rows into a numpy block and calls :meth:`write_block`."""

    def __init__(self, block_rows=BLOCK_ROWS):
        self.block_rows = block_rows
        self.columns = []
        self._block = None
        self._row = 0
        self._slices = []
        self.rows_written = 0

    def start(self, columns, buffers):
        """Called once: column names (``time`` first) and the slaves' output buffers."""
        self.columns = list(columns)
        self._block = np.empty((self.block_rows, len(self.columns)))
        self._views = []
        position = 1
        for buffer in buffers:
            n = len(buffer)
            self._views.append((position, position + n, np.frombuffer(buffer, dtype=np.float64, count=n)))
            position += n

    def observe(self, time):
        """Record one row at ``time`` from the buffers given to :meth:`start`."""
        row = self._block[self._row]
        row[0] = time
        for start, stop, view in self._views:
            row[start:stop] = view
        self._row += 1
        if self._row == self.block_rows:
            self.flush()

    def flush(self):
        """Hand the rows collected so far to :meth:`write_block`."""
        if self._row:
            self.write_block(self._block[:self._row])
            self.rows_written += self._row
            self._row = 0

    def finish(self):
        """End of run: flush what is left."""
        self.flush()

    def write_block(self, rows):  # pragma: no cover - abstract
        raise NotImplementedError


class CsvObserver(BlockObserver):
    """Writes ``results.csv`` block by block (flushed to disk after each block)."""

    def __init__(self, path, block_rows=BLOCK_ROWS):
        super().__init__(block_rows)
        self.path = path
        self._file = None

    def start(self, columns, buffers):
        super().start(columns, buffers)
        self._file = open(self.path, "w", encoding="ascii", newline="\n")
        self._file.write(",".join(self.columns) + "\n")
        self._file.flush()

    def write_block(self, rows):
        to_text = float.__repr__
        self._file.write("".join(",".join(map(to_text, row)) + "\n" for row in rows.tolist()))
        self._file.flush()

    def finish(self):
        super().finish()
        if self._file is not None:
            self._file.close()
            self._file = None


class MemoryObserver(BlockObserver):
    """Keeps every recorded row in memory; :meth:`series` returns the columns."""

    def __init__(self, block_rows=BLOCK_ROWS):
        super().__init__(block_rows)
        self._blocks = []

    def write_block(self, rows):
        self._blocks.append(rows.copy())

    def series(self):
        """``{column: ndarray}`` of everything recorded so far."""
        self.flush()
        if not self._blocks:
            return {name: np.empty(0) for name in self.columns}
        data = np.concatenate(self._blocks)
        return {name: data[:, i] for i, name in enumerate(self.columns)}
