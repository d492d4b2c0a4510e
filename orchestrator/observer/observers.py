"""Observers: what happens to the values recorded at every base step.

An observer gets the column names once (:meth:`start`, with each column's
FMI type: ``Real``, ``Integer`` or ``Boolean``), then one row per base
step (:meth:`observe`: the time and every slave's output buffer), and
:meth:`finish` at the end of the run, however it ended. Rows are collected in a
fixed-size block and handed on when the block is full, so memory stays bounded
whatever the run's length: a one-hour run at 200 Hz holds one block, not
720 000 rows.

* :class:`CsvObserver` writes ``results.csv`` (``time`` first, then
  ``instance.connector``) as the run goes; an interrupted run keeps every
  completed row. Floats are written with ``repr`` (shortest round-trip form),
  so a seeded run gives byte-identical files; an Integer column as a whole
  number (``3``) and a Boolean column as ``0``/``1``, as FMPy writes them. The header is UTF-8 with CSV
  quoting where a name needs it (a comma, a quote, a line break). When a
  block cannot be written (a full disk), the file is cut back to the end of
  the last complete block and :class:`RecordingError` stops the run.
* :class:`MemoryObserver` keeps the columns in memory as numpy arrays, for
  tests, reports and campaign workers that only need metrics.

Speed (see docs/PERFORMANCE.md): a row is recorded by memory copies
(``memoryview`` slice assignments from the output buffers into the block, no
Python floats created). Turning a block into text is the expensive part
(``repr`` of a 17-digit float takes ~0.4 µs): :func:`format_rows` makes the
text of each distinct value of a block once; where the extension
``orchestrator.observer.csv_text`` is built, :func:`format_rows_c` writes the
same bytes in C.
"""

import csv
import ctypes
import io
import os

import numpy as np

from ..errors import RunError

try:
    from . import csv_text
except ImportError:  # not compiled (a source tree without `pip install -e .`): format_rows in Python
    csv_text = None

#: Rows per block (1000 rows = 5 s simulated at 200 Hz).
BLOCK_ROWS = 1000

#: Rows turned into text at a time (bounds the temporary text and lists to a quarter block).
TEXT_ROWS = 250


def format_rows(rows, whole=None):
    """CSV text of a 2-D block of floats: one line per row, values as ``repr``, joined by commas.

    ``whole`` (one flag per column, or None) marks the columns written as whole numbers
    (Integer and Boolean columns: ``3``, ``0``, ``1``) instead.

    Equal to ``"".join(",".join(map(repr, row)) + "\\n" for row in rows.tolist())``,
    but each distinct value is turned into text once (outputs that hold between
    a slow component's steps, constant references and converged signals repeat
    a lot): values are told apart by their bits (so ``-0.0`` stays ``-0.0``),
    the ``repr`` of the list of distinct values gives every value's ``repr``
    in one C call, and the lines are assembled by indexing and ``str.join``.
    """
    if not len(rows):
        return ""
    if whole is not None and any(whole):
        table = np.array([[str(int(v)) if flag else repr(v) for v, flag in zip(row, whole)] for row in rows.tolist()],
                         dtype=object)
        return "\n".join(map(",".join, table.tolist())) + "\n"
    bits = np.ascontiguousarray(rows, dtype=np.float64).view(np.int64)
    distinct, where = np.unique(bits, return_inverse=True)
    texts = np.array(repr(distinct.view(np.float64).tolist())[1:-1].split(", "), dtype=object)
    table = texts[where.reshape(rows.shape)]
    return "\n".join(map(",".join, table.tolist())) + "\n"


def format_rows_c(rows, whole=None):
    """:func:`format_rows` as ASCII bytes, in C (``csv_text.c``; docs/PERFORMANCE.md, "CSV text"): the same text.

    ``whole`` (one flag per column, or None) marks the columns written as whole numbers.
    """
    rows = rows if rows.flags.c_contiguous else rows.copy()
    n_rows, width = rows.shape
    if whole is None:
        return csv_text.format_rows(rows, n_rows, width)
    return csv_text.format_rows(rows, n_rows, width, bytes(whole))


def _format_ascii(rows, whole=None):
    return format_rows(rows, whole).encode("ascii")


def _adjacent(buffers):
    """Whether the ctypes double arrays ``buffers`` lie one after the other in memory."""
    if not all(isinstance(buffer, ctypes.Array) and buffer._type_ is ctypes.c_double for buffer in buffers):
        return False
    address = ctypes.addressof(buffers[0])
    for buffer in buffers:
        if ctypes.addressof(buffer) != address:
            return False
        address += ctypes.sizeof(buffer)
    return True


class BlockObserver:
    """Base class: collects rows into a numpy block and calls :meth:`write_block`."""

    def __init__(self, block_rows=BLOCK_ROWS):
        self.block_rows = block_rows
        self.columns = []
        self._block = None
        self._row = 0
        self._slices = []
        self.rows_written = 0

    def start(self, columns, buffers, kinds=None):
        """Called once: column names (``time`` first), the slaves' output buffers, and each column's FMI type
        (``"Real"``, ``"Integer"`` or ``"Boolean"``; None: all Real)."""
        self.columns = list(columns)
        self.kinds = list(kinds) if kinds is not None else ["Real"] * len(self.columns)
        self._block = np.empty((self.block_rows, len(self.columns)))
        self._width = len(self.columns)
        self._flat = memoryview(self._block.reshape(-1))  # 1-D, format 'd', shares the block's memory
        self._buffers = [buffer for buffer in buffers if len(buffer)]  # also keeps them alive
        self._views = []
        position = 1
        for buffer in self._buffers:
            n = len(buffer)
            self._views.append((position, position + n, memoryview(np.frombuffer(buffer, dtype=np.float64))))
            position += n
        if len(self._views) > 1 and _adjacent(self._buffers):
            # The algorithm keeps all outputs side by side (FixedStepAlgorithm.outputs): one copy per row.
            whole = (ctypes.c_double * (position - 1)).from_address(ctypes.addressof(self._buffers[0]))
            self._views = [(1, position, memoryview(np.frombuffer(whole, dtype=np.float64)))]
        self._offset = 0

    def observe(self, time):
        """Record one row at ``time`` from the buffers given to :meth:`start`."""
        flat = self._flat
        offset = self._offset
        flat[offset] = time
        for start, stop, source in self._views:
            flat[offset + start:offset + stop] = source
        self._row += 1
        self._offset = offset + self._width
        if self._row == self.block_rows:
            self.flush()

    def observe_rows(self, rows):
        """Record several rows at once (a 2-D array, columns as given to :meth:`start`)."""
        first = 0
        while first < len(rows):
            take = min(self.block_rows - self._row, len(rows) - first)
            self._block[self._row:self._row + take] = rows[first:first + take]
            self._row += take
            self._offset = self._row * self._width
            first += take
            if self._row == self.block_rows:
                self.flush()

    def flush(self):
        """Hand the rows collected so far to :meth:`write_block`."""
        if self._row:
            self.write_block(self._block[:self._row])
            self.rows_written += self._row
            self._row = 0
            self._offset = 0

    def finish(self):
        """End of run: flush what is left."""
        self.flush()

    def write_block(self, rows):  # pragma: no cover - abstract
        raise NotImplementedError


def csv_header(columns):
    """The header line of ``results.csv``: the names joined by commas, quoted only where CSV needs it."""
    text = io.StringIO()
    csv.writer(text, lineterminator="\n").writerow(columns)
    return text.getvalue()


class RecordingError(RunError):
    """Results could not be written (e.g. a full disk); ``kept_time`` is the time of the last row kept."""

    def __init__(self, message, kept_time=None):
        super().__init__(message)
        self.kept_time = kept_time


def os_reason(error):
    """A few words for an :class:`OSError`: "the disk is full", "the file system is read-only", ..."""
    import errno

    return {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is exceeded",
            errno.EROFS: "the file system is read-only", errno.EACCES: "permission denied",
            errno.EPERM: "permission denied"}.get(error.errno, error.strerror or str(error))


class CsvObserver(BlockObserver):
    """Writes ``results.csv`` block by block, each block straight to the file (no buffer held back).

    The file only ever ends after a complete block: if a write fails, it is
    cut back to the end of the last complete block and :class:`RecordingError`
    says so.
    """

    def __init__(self, path, block_rows=BLOCK_ROWS):
        super().__init__(block_rows)
        self.path = path
        self._fd = None
        self._good = 0  # bytes of the header and complete blocks
        self._kept_time = None
        self.failed = False

    def start(self, columns, buffers, kinds=None):
        super().start(columns, buffers, kinds)
        flags = [kind != "Real" for kind in self.kinds]
        self._whole = bytes(flags) if any(flags) else None  # columns written as whole numbers
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError as error:
            self.failed = True
            raise RecordingError(f"cannot create {self.path}: {os_reason(error)}") from None
        self._write(csv_header(self.columns).encode("utf-8"))
        self._good = os.lseek(self._fd, 0, os.SEEK_CUR)

    def _write(self, data):
        try:
            view = memoryview(data)
            while len(view):
                view = view[os.write(self._fd, view):]
        except OSError as error:
            self.failed = True
            try:
                os.ftruncate(self._fd, self._good)
            except OSError:
                pass
            kept = "only the header" if self._kept_time is None else f"every row up to t = {self._kept_time!r} s"
            raise RecordingError(f"cannot write {self.path}: {os_reason(error)}; it holds {kept}",
                                 self._kept_time) from None

    def flush(self):
        if not self.failed:
            super().flush()

    def write_block(self, rows):
        text_of = format_rows_c if csv_text is not None else _format_ascii
        for first in range(0, len(rows), TEXT_ROWS):
            self._write(text_of(rows[first:first + TEXT_ROWS], self._whole))
        self._good = os.lseek(self._fd, 0, os.SEEK_CUR)
        self._kept_time = float(rows[-1, 0])

    def finish(self):
        try:
            super().finish()
        finally:
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None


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
