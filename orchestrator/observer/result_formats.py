"""The results file of a run in each format: ``results.csv``, ``results.parquet`` or ``results.mat``.

Every format holds the same values, bit for bit (doubles as computed; an
Integer or Boolean output as its whole number), with
``time`` first and then ``instance.connector``, and is written block by block
as the run goes (:class:`~orchestrator.observer.observers.BlockObserver`), so memory
stays bounded however long the run:

* ``csv``: :class:`~orchestrator.observer.observers.CsvObserver` (floats as ``repr``).
* ``parquet``: :class:`ParquetObserver`, one row group per block, a Real
  column as ``double``, an Integer as ``int32``, a Boolean as ``bool``; each
  field's metadata carries the column's ``unit``, ``description`` and
  ``fmu`` (as ``run.json``'s ``columns``), the schema's metadata the system.
* ``mat``: :class:`MatObserver`, the OpenModelica/Dymola result layout
  (:mod:`orchestrator.observer.matv4`), which OMEdit's plot view, OpenModelica's
  readers, DyMat and ``scipy.io.loadmat`` open; like OpenModelica, it holds
  Integer and Boolean variables as doubles (a Boolean 0 or 1).

What each file holds when a run ends early (docs/MASTER.md, "What a results
folder guarantees"): after an FMU failure, Ctrl-C or SIGTERM, every row up to
then, in a complete file. After a full disk, every complete block: the CSV
and MAT files are cut back to the last block written, and the Parquet
writer keeps room for its footer in space allocated ahead of the data, so
the footer still fits. After a kill (SIGKILL), the CSV and MAT files hold
every whole block written (the MAT file counts a block after writing it);
a Parquet file has no footer then and cannot be read.
"""

import os

import numpy as np

from . import matv4
from .observers import BLOCK_ROWS, BlockObserver, CsvObserver, RecordingError, os_reason

#: The formats ``run --format`` accepts, and the file each writes.
RESULT_FILES = {"csv": "results.csv", "parquet": "results.parquet", "mat": "results.mat"}
FORMATS = tuple(RESULT_FILES)


def results_observer(results_format, path, columns, system_name, start_time):
    """The observer that writes ``path`` in ``results_format``.

    Parameters
    ----------
    results_format : {"csv", "parquet", "mat"}
    path : Path
    columns : list of dict
        ``name``, ``unit``, ``description`` and ``fmu`` of every recorded
        column, ``time`` first (``run.json``'s ``columns``).
    system_name : str
        Named in the Parquet schema's metadata.
    start_time : float
        [s]; the MAT file's first time until a row is written.
    """
    if results_format == "csv":
        return CsvObserver(path)
    if results_format == "parquet":
        return ParquetObserver(path, columns, {"system": system_name})
    if results_format == "mat":
        return MatObserver(path, columns, start_time)
    raise ValueError(f"unknown results format {results_format!r}; one of {', '.join(FORMATS)}")


class _FileWriter:
    """A file written through a descriptor: whole writes, cut back to the last good size when one fails."""

    def __init__(self, path):
        self.path = path
        self.fd = None
        self.good = 0  # bytes of complete blocks (and headers)
        self.kept_time = None

    def open(self):
        try:
            self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError as error:
            raise RecordingError(f"cannot create {self.path}: {os_reason(error)}") from None

    def failure(self, error):
        """:class:`RecordingError` for ``error``, the file cut back to its last complete block."""
        try:
            os.ftruncate(self.fd, self.good)
        except OSError:
            pass
        kept = "no rows" if self.kept_time is None else f"every row up to t = {self.kept_time!r} s"
        return RecordingError(f"cannot write {self.path}: {os_reason(error)}; it holds {kept}", self.kept_time)

    def write_at_end(self, data):
        view = memoryview(data)
        while len(view):
            view = view[os.write(self.fd, view):]

    def close(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


class MatObserver(BlockObserver):
    """Writes ``results.mat`` in the OpenModelica result layout, ``data_2`` growing block by block.

    After each block the file is a complete result: the block's values are
    appended, then ``data_2``'s column count and ``data_1``'s last time are
    rewritten in place (bytes that already exist: no new disk space).
    """

    def __init__(self, path, columns, start_time, block_rows=BLOCK_ROWS):
        super().__init__(block_rows)
        self.file = _FileWriter(path)
        self.column_info = list(columns)
        self.start_time = start_time
        self.failed = False
        self._count_at = self._last_time_at = None

    def start(self, columns, buffers, kinds=None):
        super().start(columns, buffers, kinds)
        if [c["name"] for c in self.column_info] != self.columns:
            raise ValueError("the column descriptions do not match the recorded columns")
        self.failed = True  # until the header is written
        self.file.open()
        head, self._last_time_at, self._count_at = matv4.header_bytes(self.column_info, self.start_time)
        try:
            self.file.write_at_end(head)
        except OSError as error:
            raise self.file.failure(error) from None
        self.file.good = len(head)
        self.failed = False

    def flush(self):
        if not self.failed:
            super().flush()

    def write_block(self, rows):
        data = np.ascontiguousarray(rows, dtype="<f8")
        try:
            self.file.write_at_end(data.tobytes())
            os.pwrite(self.file.fd, np.array([self.rows_written + len(rows)], dtype="<i4").tobytes(), self._count_at)
            os.pwrite(self.file.fd, data[-1, :1].tobytes(), self._last_time_at)
        except OSError as error:
            self.failed = True
            self._recount()
            raise self.file.failure(error) from None
        self.file.good += data.nbytes
        self.file.kept_time = float(rows[-1, 0])

    def _recount(self):
        """Put back the header's count of the rows kept (a write that failed may have changed it)."""
        try:
            os.pwrite(self.file.fd, np.array([self.rows_written], dtype="<i4").tobytes(), self._count_at)
            if self.file.kept_time is not None:
                os.pwrite(self.file.fd, np.array([self.file.kept_time], dtype="<f8").tobytes(), self._last_time_at)
        except OSError:
            pass

    def finish(self):
        try:
            super().finish()
        finally:
            self.file.close()


class _ReservingSink:
    """The byte stream the Parquet writer writes to, with disk space allocated ahead of it.

    :meth:`reserve` allocates (``posix_fallocate``) the space the next row
    group and the footer need before the group is written; when the disk has
    no room for that, the group is not written and the footer goes into the
    space already allocated.
    """

    closed = False

    def __init__(self, fd):
        self.fd = fd
        self.position = 0
        self.error = None

    def reserve(self, size):
        """Allocate ``size`` bytes from the current position; OSError when the disk has no room."""
        try:
            os.posix_fallocate(self.fd, self.position, size)
        except OSError as error:
            import errno

            if error.errno not in (errno.EOPNOTSUPP, errno.EINVAL, errno.ENOSYS):
                raise  # a file system that cannot allocate ahead is written without the reserve

    def write(self, data):
        view = memoryview(data).cast("B")
        try:
            while len(view):
                written = os.write(self.fd, view)
                self.position += written
                view = view[written:]
        except OSError as error:
            self.error = error
            raise
        return len(data)

    def tell(self):
        return self.position

    def flush(self):
        pass

    def writable(self):
        return True

    def close(self):
        self.closed = True


def field_metadata(column):
    """A Parquet field's metadata: ``unit``, ``description`` and (for an FMU's output) ``fmu``."""
    metadata = {"unit": column.get("unit") or "", "description": column.get("description") or ""}
    if column.get("fmu"):
        metadata["fmu"] = str(column["fmu"])
    return metadata


def _arrow_column(values, kind):
    """One column of a block as an Arrow array of its kind's type, from its bytes."""
    import pyarrow as pa

    if kind == "Real":
        return pa.Array.from_buffers(pa.float64(), len(values), [None, pa.py_buffer(values)])
    if kind == "Integer":
        return pa.Array.from_buffers(pa.int32(), len(values), [None, pa.py_buffer(values.astype(np.int32))])
    return pa.Array.from_buffers(pa.bool_(), len(values), [None, pa.py_buffer(np.packbits(values != 0.0,
                                                                                         bitorder="little"))])


class ParquetObserver(BlockObserver):
    """Writes ``results.parquet``: one row group per block, units and descriptions in the fields' metadata."""

    #: Bytes kept for the footer beyond its estimate, and per column and row group in it.
    FOOTER_BASE, FOOTER_PER_CHUNK = 65536, 512

    def __init__(self, path, columns, metadata, block_rows=BLOCK_ROWS):
        super().__init__(block_rows)
        self.path = path
        self.column_info = list(columns)
        self.metadata = dict(metadata)
        self.failed = False
        self._writer = self._sink = self._fd = None
        self._kept_time = None
        self._groups = 0

    def start(self, columns, buffers, kinds=None):
        import pyarrow as pa
        import pyarrow.parquet as pq

        super().start(columns, buffers, kinds)
        if [c["name"] for c in self.column_info] != self.columns:
            raise ValueError("the column descriptions do not match the recorded columns")
        self.failed = True  # until the writer is open
        arrow_types = {"Real": pa.float64(), "Integer": pa.int32(), "Boolean": pa.bool_()}
        self._types = [arrow_types[kind] for kind in self.kinds]
        self._schema = pa.schema([pa.field(c["name"], arrow_type, nullable=False, metadata=field_metadata(c))
                                  for c, arrow_type in zip(self.column_info, self._types)],
                                 metadata={key: str(value) for key, value in self.metadata.items()})
        self._footer_base = self.FOOTER_BASE + 2 * len(self._schema.serialize())
        self._per_group = sum(self.FOOTER_PER_CHUNK + 2 * len(c["name"].encode("utf-8")) for c in self.column_info)
        try:
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o666)
            self._sink = _ReservingSink(self._fd)
            self._sink.reserve(self._footer_base)
            self._writer = pq.ParquetWriter(self._sink, self._schema)
        except OSError as error:
            raise RecordingError(f"cannot create {self.path}: {os_reason(error)}") from None
        self.failed = False

    def flush(self):
        if not self.failed:
            super().flush()

    def write_block(self, rows):
        import pyarrow as pa

        # Plain and dictionary pages of doubles, page headers, compression's worst case: under 1.5 x the raw size.
        group = int(1.5 * rows.nbytes) + 4096
        try:
            self._sink.reserve(group + self._footer_base + (self._groups + 1) * self._per_group)
        except OSError as error:
            self.failed = True
            raise self._failure(error) from None
        # From the columns' bytes: pa.array() of a numpy array would import pandas (half a second).
        columns = np.ascontiguousarray(rows.T, dtype=np.float64)
        table = pa.Table.from_arrays([_arrow_column(column, kind) for column, kind in zip(columns, self.kinds)],
                                     schema=self._schema)
        try:
            self._writer.write_table(table, row_group_size=len(rows))
        except Exception:  # noqa: BLE001 - pyarrow wraps the sink's OSError in its own error
            self.failed = True
            self.rows_written = 0  # pyarrow closes a file whose row group failed half-way without a footer
            raise self._lost(self._sink.error or OSError("the Parquet writer failed")) from None
        self._groups += 1
        self._kept_time = float(rows[-1, 0])

    def _failure(self, error):
        kept = "no rows" if self._kept_time is None else f"every row up to t = {self._kept_time!r} s"
        return RecordingError(f"cannot write {self.path}: {os_reason(error)}; it holds {kept}", self._kept_time)

    def _lost(self, error):
        """The error of a row group that failed half-way: the file gets no footer, so no row can be read."""
        return RecordingError(f"cannot write {self.path}: {os_reason(error)}; a row group failed half-way, after "
                              f"which the Parquet file gets no footer: none of its rows can be read (CSV and MAT "
                              f"keep the rows before a failed write)")

    def finish(self):
        try:
            super().finish()
        finally:
            self._close()

    def _close(self):
        """Write the footer (into the space reserved for it) and cut the file to what was written."""
        if self._fd is None:
            return
        try:
            if self._writer is not None:
                self._writer.close()
            os.ftruncate(self._fd, self._sink.position)
        finally:
            os.close(self._fd)
            self._fd = None

