"""orchestrator.observer.result_formats in this process: the MAT and Parquet writers block by block, read back
bit for bit (the MAT v4 bytes, the Parquet fields, types and metadata, the space reserved ahead), the part
block, and each failure's one-line text, on a real read-only or full tmpfs or with a system call failing with
a given errno (issue 25; tests/test_result_formats.py runs the formats through the command line, out of
mutmut's sight)."""

import errno
import os
import struct
import subprocess

import numpy as np
import pytest

from orchestrator.observer import matv4
from orchestrator.observer.observers import CsvObserver, RecordingError
from orchestrator.observer.result_formats import (FORMATS, RESULT_FILES, MatObserver, ParquetObserver, _ReservingSink,
                                                  field_metadata, results_observer)

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
scipy_io = pytest.importorskip("scipy.io")

COLUMNS = [{"name": "time", "unit": "s", "description": "simulation time", "fmu": None},
           {"name": "lag.y", "unit": "m", "description": "the lag's output", "fmu": "Lag.fmu"},
           {"name": "count.n", "unit": "", "description": "a whole number", "fmu": "Count.fmu"},
           {"name": "switch.on", "unit": None, "description": None, "fmu": "Switch.fmu"}]
NAMES = [c["name"] for c in COLUMNS]
KINDS = ["Real", "Real", "Integer", "Boolean"]


def table(rows):
    """``rows`` rows: time k/8 s, doubles with extreme exponents, -0.0 and the smallest subnormal, whole numbers
    and 0/1 (Boolean) values."""
    rng = np.random.default_rng(25)
    data = np.empty((rows, 4))
    data[:, 0] = np.arange(rows) / 8
    data[:, 1] = rng.standard_normal(rows) * 10.0 ** rng.integers(-300, 300, rows)
    data[:, 2] = rng.integers(-2 ** 31, 2 ** 31, rows)
    data[:, 3] = rng.integers(0, 2, rows)
    data[1:2, 1], data[2:3, 1] = -0.0, 5e-324  # where there are such rows
    return data


def same_bits(a, b):
    return np.asarray(a, dtype=np.float64).tobytes() == np.asarray(b, dtype=np.float64).tobytes()


def write(observer, data, kinds=KINDS, step=3):
    """``data`` handed to ``observer`` ``step`` rows at a time, as a run does; finished."""
    observer.start(NAMES, [], kinds)
    for first in range(0, len(data), step):
        observer.observe_rows(data[first:first + step])
    observer.finish()


def mat_bytes(data, start_time):
    """The bytes a MAT file of ``data`` must have: the OpenModelica layout's header (matv4), ``data_2``'s count
    and ``data_1``'s last time set, then each row as a column of ``data_2``."""
    head, last_time_at, count_at = matv4.header_bytes(COLUMNS, start_time)
    head = bytearray(head)
    struct.pack_into("<i", head, count_at, len(data))
    if len(data):
        struct.pack_into("<d", head, last_time_at, data[-1, 0])
    return bytes(head) + data.astype("<f8").tobytes()


# -- the formats -----------------------------------------------------------------------------------------------

def test_each_format_has_its_file_and_observer(tmp_path):
    assert RESULT_FILES == {"csv": "results.csv", "parquet": "results.parquet", "mat": "results.mat"}
    assert FORMATS == ("csv", "parquet", "mat")
    csv = results_observer("csv", tmp_path / "a", COLUMNS, "s", 0.0)
    parquet = results_observer("parquet", tmp_path / "b", COLUMNS, "the system", 0.0)
    mat = results_observer("mat", tmp_path / "c", COLUMNS, "s", 1.5)
    assert type(csv) is CsvObserver and csv.path == tmp_path / "a"
    assert type(parquet) is ParquetObserver and parquet.path == tmp_path / "b"
    assert parquet.column_info == COLUMNS and parquet.metadata == {"system": "the system"}
    assert type(mat) is MatObserver and mat.file.path == tmp_path / "c"
    assert mat.column_info == COLUMNS and mat.start_time == 1.5
    with pytest.raises(ValueError) as caught:
        results_observer("xls", tmp_path / "d", COLUMNS, "s", 0.0)
    assert str(caught.value) == "unknown results format 'xls'; one of csv, parquet, mat"


@pytest.mark.parametrize("kind", ["mat", "parquet"])
def test_a_results_file_has_not_failed_before_during_or_after_a_run_that_writes_it(tmp_path, kind):
    observer = results_observer(kind, tmp_path / RESULT_FILES[kind], COLUMNS, "s", 0.0)
    assert observer.failed is False  # a bool (ResultsObserver.failed), read by the runner at any time
    observer.start(NAMES, [], KINDS)
    assert observer.failed is False
    observer.observe_rows(table(3))
    observer.finish()
    assert observer.failed is False


@pytest.mark.parametrize("kind", [MatObserver, ParquetObserver])
def test_column_descriptions_that_do_not_match_the_columns_are_refused(tmp_path, kind):
    extra = (0.0,) if kind is MatObserver else ({},)
    observer = kind(tmp_path / "x", COLUMNS[:3], *extra)
    with pytest.raises(ValueError) as caught:
        observer.start(NAMES, [], KINDS)
    assert str(caught.value) == "the column descriptions do not match the recorded columns"
    assert not (tmp_path / "x").exists()


# -- MAT -------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("rows", [0, 1, 8, 11])  # none, one, two whole blocks, two and a part
def test_a_mat_file_holds_the_openmodelica_layout_and_every_row_bit_for_bit(tmp_path, rows):
    data = table(rows)
    path = tmp_path / "results.mat"
    observer = MatObserver(path, COLUMNS, 0.25, block_rows=4)
    write(observer, data)
    assert path.read_bytes() == mat_bytes(data, 0.25)
    assert observer.file.fd is None and observer.rows_written == rows and not observer.failed
    mat = scipy_io.loadmat(str(path))
    assert same_bits(mat["data_1"], [[0.25, data[-1, 0] if rows else 0.25]])
    assert same_bits(mat["data_2"], data.T) if rows else mat["data_2"].size == 0


def test_a_mat_file_is_complete_after_each_block(tmp_path):
    data = table(10)
    path = tmp_path / "results.mat"
    observer = MatObserver(path, COLUMNS, 0.0, block_rows=4)
    observer.start(NAMES, [], KINDS)
    assert path.read_bytes() == mat_bytes(data[:0], 0.0) and observer.file.good == len(mat_bytes(data[:0], 0.0))
    observer.observe_rows(data[:6])  # a whole block written, two rows held
    assert path.read_bytes() == mat_bytes(data[:4], 0.0) and observer.file.good == len(mat_bytes(data[:4], 0.0))
    assert observer.file.kept_time == 0.375
    observer.observe_rows(data[6:9])
    assert path.read_bytes() == mat_bytes(data[:8], 0.0) and observer.file.kept_time == 0.875
    observer.finish()
    assert path.read_bytes() == mat_bytes(data[:9], 0.0) and observer.file.kept_time == 1.0


@pytest.mark.parametrize("kind", ["mat", "parquet"])
def test_a_results_file_is_made_readable_and_writable_by_all_under_the_umask(tmp_path, kind):
    path = tmp_path / RESULT_FILES[kind]
    umask = os.umask(0o002)
    try:
        write(results_observer(kind, path, COLUMNS, "s", 0.0), table(2))
    finally:
        os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o664


def test_a_mat_file_replaces_an_older_longer_file(tmp_path):
    path = tmp_path / "results.mat"
    path.write_bytes(b"x" * 100_000)
    write(MatObserver(path, COLUMNS, 0.0), table(3))
    assert path.read_bytes() == mat_bytes(table(3), 0.0)


def _remount(mount, options):
    subprocess.run(["mount", "-o", f"remount,{options}", str(mount)], check=True)


def _fill(mount):
    """Fill ``mount`` (a tmpfs) to its last block."""
    fd = os.open(mount / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError as error:
        assert error.errno == errno.ENOSPC
    finally:
        os.close(fd)


@pytest.mark.parametrize("kind", ["mat", "parquet"])
def test_a_results_file_on_a_read_only_file_system_cannot_be_created(tmpfs, kind):
    _remount(tmpfs, "ro")
    path = tmpfs / RESULT_FILES[kind]
    observer = results_observer(kind, path, COLUMNS, "s", 0.0)
    with pytest.raises(RecordingError) as caught:
        observer.start(NAMES, [], KINDS)
    assert str(caught.value) == f"cannot create {path}: the file system is read-only"
    assert caught.value.kept_time is None and observer.failed
    observer.finish()  # nothing to flush or close
    assert os.listdir(tmpfs) == []


def test_a_mat_header_on_a_full_disk_leaves_an_empty_file_and_no_rows(tmpfs):
    _fill(tmpfs)
    path = tmpfs / "results.mat"
    observer = MatObserver(path, COLUMNS, 0.0)
    with pytest.raises(RecordingError) as caught:
        observer.start(NAMES, [], KINDS)
    assert str(caught.value) == f"cannot write {path}: the disk is full; it holds no rows"
    assert caught.value.kept_time is None and observer.failed
    observer.finish()
    assert path.stat().st_size == 0 and observer.file.fd is None


def test_a_mat_file_on_a_full_disk_is_cut_back_to_its_last_whole_block(tmpfs):
    data = table(40_000)
    path = tmpfs / "results.mat"
    observer = MatObserver(path, COLUMNS, 0.0, block_rows=1000)
    observer.start(NAMES, [], KINDS)
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(data)  # 1.28 MB: more than the tmpfs holds
    blocks = observer.rows_written
    assert blocks and blocks % 1000 == 0 and blocks < 40_000
    kept = float(data[blocks - 1, 0])
    assert str(caught.value) == f"cannot write {path}: the disk is full; it holds every row up to t = {kept!r} s"
    assert caught.value.kept_time == kept and observer.failed
    observer.finish()  # the failed block is not written again: the file stays as it was cut
    assert path.read_bytes() == mat_bytes(data[:blocks], 0.0)


def _failing_nth(call, times, code):
    """``call`` that fails with ``OSError(code)`` on its ``times``-th call (1-based) and passes every other
    call through: a disk that fails one write."""
    calls = []

    def failing(*args):
        calls.append(args)
        if len(calls) == times:
            raise OSError(code, os.strerror(code))
        return call(*args)
    return failing


def test_a_first_mat_block_whose_count_cannot_be_written_leaves_the_header_of_no_rows(tmp_path, monkeypatch):
    path = tmp_path / "results.mat"
    observer = MatObserver(path, COLUMNS, 0.5, block_rows=4)
    observer.start(NAMES, [], KINDS)
    monkeypatch.setattr(os, "pwrite", _failing_nth(os.pwrite, 1, errno.EIO))
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(table(4))
    assert str(caught.value) == f"cannot write {path}: Input/output error; it holds no rows"
    monkeypatch.undo()
    observer.finish()
    assert path.read_bytes() == mat_bytes(table(0), 0.5)  # data_1's last time still the start time


@pytest.mark.parametrize("which", [1, 2])  # the count, the last time
def test_a_mat_header_rewrite_that_fails_puts_back_the_count_and_time_of_the_rows_kept(tmp_path, monkeypatch, which):
    data = table(8)
    path = tmp_path / "results.mat"
    observer = MatObserver(path, COLUMNS, 0.0, block_rows=4)
    observer.start(NAMES, [], KINDS)
    observer.observe_rows(data[:4])
    monkeypatch.setattr(os, "pwrite", _failing_nth(os.pwrite, which, errno.EIO))
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(data[4:])
    assert str(caught.value) == f"cannot write {path}: Input/output error; it holds every row up to t = 0.375 s"
    assert caught.value.kept_time == 0.375
    monkeypatch.undo()
    observer.finish()
    assert path.read_bytes() == mat_bytes(data[:4], 0.0)


def test_a_mat_header_that_cannot_be_put_back_leaves_the_cut_file(tmp_path, monkeypatch):
    """The rewrite fails and so does putting back the header's count (the disk is gone): the error still names
    the rows kept, and the file is cut to them."""
    data = table(8)
    path = tmp_path / "results.mat"
    observer = MatObserver(path, COLUMNS, 0.0, block_rows=4)
    observer.start(NAMES, [], KINDS)
    observer.observe_rows(data[:4])
    real = os.pwrite
    monkeypatch.setattr(os, "pwrite", lambda *args: (_ for _ in ()).throw(OSError(errno.EIO, "gone")))
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(data[4:])
    assert str(caught.value) == f"cannot write {path}: gone; it holds every row up to t = 0.375 s"
    monkeypatch.setattr(os, "pwrite", real)
    observer.finish()
    assert len(path.read_bytes()) == len(mat_bytes(data[:4], 0.0))


def test_a_mat_file_that_cannot_be_cut_back_still_says_what_it_holds(tmp_path, monkeypatch):
    path = tmp_path / "results.mat"
    observer = MatObserver(path, COLUMNS, 0.0, block_rows=4)
    observer.start(NAMES, [], KINDS)
    monkeypatch.setattr(os, "write", _failing_nth(os.write, 1, errno.ENOSPC))
    monkeypatch.setattr(os, "ftruncate", _failing_nth(os.ftruncate, 1, errno.EIO))
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(table(4))
    assert str(caught.value) == f"cannot write {path}: the disk is full; it holds no rows"
    monkeypatch.undo()
    observer.finish()


# -- Parquet ---------------------------------------------------------------------------------------------------

def test_field_metadata_names_unit_description_and_fmu_as_text():
    assert field_metadata(COLUMNS[0]) == {"unit": "s", "description": "simulation time"}
    assert field_metadata(COLUMNS[1]) == {"unit": "m", "description": "the lag's output", "fmu": "Lag.fmu"}
    assert field_metadata(COLUMNS[3]) == {"unit": "", "description": "", "fmu": "Switch.fmu"}
    assert field_metadata({"name": "x"}) == {"unit": "", "description": ""}
    assert field_metadata({"name": "x", "fmu": ""}) == {"unit": "", "description": ""}
    from pathlib import Path
    assert field_metadata({"name": "x", "fmu": Path("a/b.fmu")})["fmu"] == "a/b.fmu"


@pytest.mark.parametrize("rows", [0, 1, 8, 11])
def test_a_parquet_file_holds_one_row_group_a_block_typed_columns_and_their_metadata(tmp_path, rows):
    data = table(rows)
    data[:, 3] = [(-0.0, 2.0, 0.0, np.nan, 1.0, -1.0)[k % 6] for k in range(rows)]  # Boolean: value != 0
    path = tmp_path / "results.parquet"
    observer = ParquetObserver(path, COLUMNS, {"system": "lags", "seed": 7}, block_rows=4)
    write(observer, data)
    parquet = pq.ParquetFile(path)
    schema = parquet.schema_arrow
    assert schema.names == NAMES and schema.types == [pa.float64(), pa.float64(), pa.int32(), pa.bool_()]
    assert [schema.field(n).nullable for n in NAMES] == [False] * 4
    assert [schema.field(n).metadata for n in NAMES] == [
        {k.encode(): v.encode() for k, v in field_metadata(c).items()} for c in COLUMNS]
    assert {k: v for k, v in schema.metadata.items() if k != b"ARROW:schema"} == {b"system": b"lags", b"seed": b"7"}
    assert [parquet.metadata.row_group(g).num_rows for g in range(parquet.num_row_groups)] == [
        min(4, rows - first) for first in range(0, rows, 4)]
    got = parquet.read()
    assert same_bits(got.column("time").to_numpy(), data[:, 0])
    assert same_bits(got.column("lag.y").to_numpy(), data[:, 1])
    assert got.column("count.n").to_pylist() == [int(v) for v in data[:, 2]]
    assert got.column("switch.on").to_pylist() == [bool(v != 0.0) for v in data[:, 3]]
    assert path.read_bytes()[-4:] == b"PAR1" and path.stat().st_size == observer._sink.position
    assert observer._fd is None and not observer.failed


def test_a_block_longer_than_pyarrows_default_row_group_is_still_one_row_group(tmp_path):
    rows = 2 ** 20 + 1  # pyarrow's default row group holds 2**20 rows
    path = tmp_path / "results.parquet"
    observer = ParquetObserver(path, COLUMNS[:1], {}, block_rows=rows)
    observer.start(["time"], [])
    observer.observe_rows(np.arange(rows, dtype=np.float64)[:, None])
    observer.finish()
    parquet = pq.ParquetFile(path)
    assert parquet.num_row_groups == 1 and parquet.metadata.row_group(0).num_rows == rows


def test_parquet_columns_are_double_without_kinds(tmp_path):
    path = tmp_path / "results.parquet"
    observer = ParquetObserver(path, COLUMNS, {})
    observer.start(NAMES, [])
    observer.observe_rows(table(3))
    observer.finish()
    assert pq.read_schema(path).types == [pa.float64()] * 4
    assert same_bits(np.column_stack([c.to_numpy() for c in pq.read_table(path).columns]), table(3))


def test_parquet_reserves_the_footer_and_each_row_group_ahead_on_disk(tmp_path):
    data = table(9)
    path = tmp_path / "results.parquet"
    observer = ParquetObserver(path, COLUMNS, {"system": "lags"}, block_rows=4)
    observer.start(NAMES, [], KINDS)
    schema = pa.schema([pa.field(c["name"], t, nullable=False, metadata=field_metadata(c))
                        for c, t in zip(COLUMNS, [pa.float64(), pa.float64(), pa.int32(), pa.bool_()])],
                       metadata={"system": "lags"})
    footer = 65536 + 2 * len(schema.serialize())
    per_group = sum(512 + 2 * len(n.encode()) for n in NAMES)
    assert observer._footer_base == footer and observer._per_group == per_group
    assert path.stat().st_size == footer
    for groups in (1, 2):
        position = observer._sink.position
        observer.observe_rows(data[4 * groups - 4:4 * groups])
        assert path.stat().st_size == position + int(1.5 * 4 * 4 * 8) + 4096 + footer + groups * per_group
        assert observer._groups == groups and observer._kept_time == data[4 * groups - 1, 0]
    observer.observe_rows(data[8:])
    observer.finish()
    assert path.stat().st_size == observer._sink.position and pq.read_table(path).num_rows == 9


def test_parquet_keeps_footer_room_per_byte_of_each_column_name(tmp_path):
    columns = [{"name": "time"}, {"name": "ü" * 10, "unit": "m"}]  # 4 and 20 bytes of UTF-8
    observer = ParquetObserver(tmp_path / "results.parquet", columns, {})
    observer.start([c["name"] for c in columns], [])
    assert observer._per_group == 2 * 512 + 2 * (4 + 20)
    assert (observer.FOOTER_BASE, observer.FOOTER_PER_CHUNK) == (65536, 512)
    observer.finish()


def test_a_parquet_file_on_a_full_disk_keeps_every_whole_row_group_and_its_footer(tmpfs):
    data = table(100_000)
    path = tmpfs / "results.parquet"
    observer = ParquetObserver(path, COLUMNS, {"system": "lags"}, block_rows=1000)
    observer.start(NAMES, [], KINDS)
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(data)
    groups = observer._groups
    assert groups and observer.rows_written == 1000 * groups < 100_000
    kept = float(data[1000 * groups - 1, 0])
    assert str(caught.value) == f"cannot write {path}: the disk is full; it holds every row up to t = {kept!r} s"
    assert caught.value.kept_time == kept and observer.failed
    observer.finish()  # the failed block is not written again; the footer goes into the room kept
    got = pq.read_table(path)
    assert got.num_rows == 1000 * groups and same_bits(got.column("time").to_numpy(), data[:1000 * groups, 0])
    assert path.stat().st_size == observer._sink.position


def test_a_parquet_file_whose_footer_room_does_not_fit_cannot_be_created_and_is_left_empty(tmpfs):
    _fill(tmpfs)
    path = tmpfs / "results.parquet"
    observer = ParquetObserver(path, COLUMNS, {})
    with pytest.raises(RecordingError) as caught:
        observer.start(NAMES, [], KINDS)
    assert str(caught.value) == f"cannot create {path}: the disk is full"
    observer.finish()
    assert path.stat().st_size == 0 and observer._fd is None


def _parquet_write_failing_with_eio(tmp_path, monkeypatch):
    """A Parquet file of one group of four rows whose second group's first write fails with EIO (past the space
    reserved, e.g. on a file system that cannot allocate ahead); the observer, the path and the error."""
    data = table(8)
    path = tmp_path / "results.parquet"
    observer = ParquetObserver(path, COLUMNS, {}, block_rows=4)
    observer.start(NAMES, [], KINDS)
    observer.observe_rows(data[:4])
    real = os.write
    monkeypatch.setattr(os, "write", lambda fd, data: (_ for _ in ()).throw(OSError(errno.EIO, "I/O")))
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(data[4:])
    monkeypatch.setattr(os, "write", real)
    return observer, path, caught.value


def test_a_parquet_write_that_fails_half_way_says_no_row_can_be_read_and_claims_none(tmp_path, monkeypatch):
    observer, path, error = _parquet_write_failing_with_eio(tmp_path, monkeypatch)
    assert str(error) == (f"cannot write {path}: I/O; a row group failed half-way, after which the Parquet file "
                          f"gets no footer: none of its rows can be read (CSV and MAT keep the rows before a failed "
                          f"write)")
    assert error.kept_time is None and observer.failed and observer._groups == 1
    assert observer.rows_written == 0  # the run's record claims no rows
    observer.finish()  # the failed block is not written again
    assert observer._groups == 1 and observer.rows_written == 0
    assert observer._fd is None
    with pytest.raises(pa.ArrowInvalid):  # what the message says: pyarrow wrote no footer
        pq.read_table(path)


def test_a_parquet_writer_failure_without_a_sink_error_says_the_writer_failed(tmp_path, monkeypatch):
    path = tmp_path / "results.parquet"
    observer = ParquetObserver(path, COLUMNS, {}, block_rows=4)
    observer.start(NAMES, [], KINDS)

    def refuse(table, row_group_size=None):
        raise pa.ArrowInvalid("refused")
    monkeypatch.setattr(observer._writer, "write_table", refuse)
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(table(4))
    assert str(caught.value) == (f"cannot write {path}: the Parquet writer failed; a row group failed half-way, "
                                 f"after which the Parquet file gets no footer: none of its rows can be read (CSV "
                                 f"and MAT keep the rows before a failed write)")
    assert caught.value.kept_time is None


# -- the reserving sink -----------------------------------------------------------------------------------------

def test_the_sink_writes_every_byte_and_counts_them(tmp_path):
    fd = os.open(tmp_path / "x", os.O_RDWR | os.O_CREAT)
    try:
        sink = _ReservingSink(fd)
        assert sink.writable() and not sink.closed and sink.tell() == 0 and sink.error is None
        assert sink.write(b"abc") == 3 and sink.write(memoryview(np.array([1.5]))) == 1 and sink.tell() == 11
        assert sink.flush() is None
        sink.reserve(100)
        assert os.fstat(fd).st_size == 111
        sink.close()
        assert sink.closed
    finally:
        os.close(fd)
    assert (tmp_path / "x").read_bytes()[:11] == b"abc" + np.array([1.5]).tobytes()


def test_the_sink_writes_what_a_short_write_left(tmp_path, monkeypatch):
    real = os.write
    monkeypatch.setattr(os, "write", lambda fd, view: real(fd, view[:2]))  # two bytes at a time
    fd = os.open(tmp_path / "x", os.O_RDWR | os.O_CREAT)
    try:
        sink = _ReservingSink(fd)
        assert sink.write(b"abcde") == 5 and sink.tell() == 5
    finally:
        os.close(fd)
    assert (tmp_path / "x").read_bytes() == b"abcde"


@pytest.mark.parametrize("code", [errno.EOPNOTSUPP, errno.EINVAL, errno.ENOSYS])
def test_a_file_system_that_cannot_allocate_ahead_is_written_without_the_reserve(tmp_path, monkeypatch, code):
    monkeypatch.setattr(os, "posix_fallocate", lambda *args: (_ for _ in ()).throw(OSError(code, "no")))
    data = table(5)
    path = tmp_path / "results.parquet"
    write(ParquetObserver(path, COLUMNS, {}, block_rows=4), data)
    assert same_bits(pq.read_table(path).column("time").to_numpy(), data[:, 0])


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EIO, errno.EFBIG])
def test_the_sink_raises_any_other_allocation_failure(tmp_path, monkeypatch, code):
    monkeypatch.setattr(os, "posix_fallocate", lambda *args: (_ for _ in ()).throw(OSError(code, "no")))
    fd = os.open(tmp_path / "x", os.O_RDWR | os.O_CREAT)
    try:
        with pytest.raises(OSError) as caught:
            _ReservingSink(fd).reserve(10)
        assert caught.value.errno == code
    finally:
        os.close(fd)


def test_the_sink_keeps_the_write_error_for_the_message(tmp_path, monkeypatch):
    failure = OSError(errno.EIO, "I/O")
    monkeypatch.setattr(os, "write", lambda fd, view: (_ for _ in ()).throw(failure))
    fd = os.open(tmp_path / "x", os.O_RDWR | os.O_CREAT)
    try:
        sink = _ReservingSink(fd)
        with pytest.raises(OSError) as caught:
            sink.write(b"abc")
        assert caught.value is failure and sink.error is failure and sink.tell() == 0
    finally:
        os.close(fd)


def test_a_first_parquet_group_without_room_on_disk_holds_no_rows_and_the_file_is_read_empty(tmp_path, monkeypatch):
    """The room of a group is allocated before pyarrow writes any of it, so a disk without it leaves the file
    whole: its footer goes into the room allocated at the start."""
    path = tmp_path / "results.parquet"
    observer = ParquetObserver(path, COLUMNS, {}, block_rows=4)
    observer.start(NAMES, [], KINDS)
    monkeypatch.setattr(os, "posix_fallocate", lambda *args: (_ for _ in ()).throw(OSError(errno.ENOSPC, "full")))
    with pytest.raises(RecordingError) as caught:
        observer.observe_rows(table(4))
    monkeypatch.undo()
    assert str(caught.value) == f"cannot write {path}: the disk is full; it holds no rows"
    assert caught.value.kept_time is None and observer.rows_written == 0
    observer.finish()
    assert pq.read_table(path).num_rows == 0
