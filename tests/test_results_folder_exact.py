"""orchestrator.results.folder in this process: safe names, atomic writes, each refusal of a place with its
text, the lock, overwrite and clean-up, the record written in place, and the operating system's failures (a
read-only or full tmpfs; a system call failing with a given errno; a rival taking the folder between the check and
the lock) with their one-line reasons (issue 25; tests/test_hardening_results.py runs the same through the command
line, out of mutmut's sight)."""

import errno
import json
import os

import pytest

from orchestrator.errors import InputError, Problem
from orchestrator.results.folder import (RECORD_RESERVE, ResultsFolder, is_partial_name, is_pseudo_path, safe_name,
                                         write_file_atomically)

MEMBERS = ("results.csv", "run.json", "plots")


def lines(call):
    with pytest.raises(InputError) as caught:
        call()
    return caught.value.lines()


@pytest.mark.parametrize("name, safe", [
    ("ledges", "ledges"), ("../../x", "x"), ("/etc", "etc"), ("a b/c", "a_b_c"), ("._a_.", "a"), ("...", "system"),
    ("", "system"), ("x" * 150, "x" * 100), ("a" * 99 + "._b", "a" * 99), ("ü-1.2", "-1.2"), ("Ab-9_z.q", "Ab-9_z.q"),
])
def test_safe_name(name, safe):
    assert safe_name(name) == safe


def test_safe_name_falls_back_to_the_name_given():
    assert safe_name("..", fallback="campaign") == "campaign"


def test_an_atomic_write_replaces_the_file_whole_and_leaves_no_temporary_file(tmp_path):
    path = tmp_path / "run.json"
    write_file_atomically(path, "first")
    write_file_atomically(path, b"second \xe2\x82\xac")
    assert path.read_bytes() == b"second \xe2\x82\xac"
    write_file_atomically(path, "é")
    assert path.read_bytes() == "é".encode("utf-8") and os.listdir(tmp_path) == ["run.json"]


def test_an_atomic_write_that_fails_raises_and_leaves_nothing(tmp_path):
    with pytest.raises(OSError):
        write_file_atomically(tmp_path / "missing" / "run.json", "x")
    (tmp_path / "run.json").mkdir()  # the rename over a folder fails after the temporary file was written
    with pytest.raises(OSError):
        write_file_atomically(tmp_path / "run.json", "x")
    assert sorted(os.listdir(tmp_path)) == ["run.json"]


@pytest.mark.parametrize("name, partial", [(".run.json.12.partial", True), ("run.json.partial", False),
                                           (".run.json", False), (".partial", True)])
def test_is_partial_name(name, partial):
    assert is_partial_name(name) is partial


@pytest.mark.parametrize("path, pseudo", [("/proc", True), ("/proc/self", True), ("/dev/null", True), ("/sys", True),
                                          ("/procx", False), ("/tmp", False)])
def test_is_pseudo_path(path, pseudo):
    assert is_pseudo_path(path) is pseudo


def test_each_place_results_cannot_go_is_refused_with_its_text(tmp_path):
    assert lines(ResultsFolder("/proc/x", MEMBERS).check) == [
        "--out: /proc/x: is on a pseudo file system (/proc, /dev, /sys), not storage; choose a folder on a disk"]
    file = tmp_path / "file"
    file.write_text("")
    assert lines(ResultsFolder(file, MEMBERS, option="--report").check) == [
        f"--report: {file}: is a file, not a folder; choose a folder"]
    assert lines(ResultsFolder(file / "a" / "b", MEMBERS).check) == [
        f"--out: {file / 'a' / 'b'}: lies under the file {file}, not a folder; choose a folder"]


def test_a_folder_with_other_files_is_refused_even_with_overwrite(tmp_path):
    for name in ("a", "b", "c", "d", "e", "f", "results.csv", ".run.json.1.partial"):
        (tmp_path / name).write_text("")
    assert lines(ResultsFolder(tmp_path, MEMBERS, overwrite=True).check) == [
        f"--out: {tmp_path}: is not empty and holds files no run writes (a, b, c, d, e, ...); "
        f"choose a new or empty folder"]
    (tmp_path / "f").unlink()
    assert lines(ResultsFolder(tmp_path, MEMBERS, overwrite=True).check)[0].endswith(
        "holds files no run writes (a, b, c, d, e); choose a new or empty folder")


def test_an_earlier_run_is_refused_without_overwrite_and_replaced_with_it(tmp_path):
    (tmp_path / "results.csv").write_text("old")
    (tmp_path / "plots").mkdir()
    (tmp_path / "plots" / "x.png").write_text("")
    (tmp_path / ".run.json.7.partial").write_text("")
    assert lines(ResultsFolder(tmp_path, MEMBERS).check) == [
        f"--out: {tmp_path}: holds the results of an earlier run (.run.json.7.partial, plots, results.csv); "
        f"give --overwrite to replace them, or choose another folder"]
    with ResultsFolder(tmp_path, MEMBERS, overwrite=True, clean=False):
        assert sorted(os.listdir(tmp_path)) == [".run.json.7.partial", "plots", "results.csv"]
    with ResultsFolder(tmp_path, MEMBERS, overwrite=True):
        assert os.listdir(tmp_path) == []


def test_an_empty_or_new_folder_is_opened_and_its_new_parents_removed_after_bad_input(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    ResultsFolder(empty, MEMBERS).open().close()
    target = tmp_path / "a" / "b" / "c"
    folder = ResultsFolder(target, MEMBERS).open()
    assert target.is_dir()
    folder.close()
    folder.abandon()
    assert not (tmp_path / "a").exists() and empty.is_dir()
    with pytest.raises(InputError):
        with ResultsFolder(tmp_path / "x" / "y", MEMBERS):
            raise InputError([Problem("x.ssd", "system", "is bad", "fix it")])
    assert not (tmp_path / "x").exists()
    with pytest.raises(RuntimeError):
        with ResultsFolder(tmp_path / "kept", MEMBERS):
            raise RuntimeError("not bad input")
    assert (tmp_path / "kept").is_dir()


def test_a_folder_another_writer_holds_is_refused_naming_its_pid(tmp_path):
    first = ResultsFolder(tmp_path / "run", MEMBERS).open()
    first.write_record({"status": "running", "pid": 4321})
    second = ResultsFolder(tmp_path / "run", MEMBERS, overwrite=True)
    busy = [f"--out: {tmp_path / 'run'}: is being written by another process (pid 4321); "
            f"wait for it to end or choose another folder"]
    assert lines(second.check) == busy and lines(second.open) == busy
    first.close()
    second.open().close()  # the lock is released with close


def test_the_record_reserves_room_and_is_rewritten_in_place(tmp_path):
    folder = ResultsFolder(tmp_path / "run", MEMBERS).open()
    folder.write_record({"status": "running"})
    first = json.dumps({"status": "running"}, indent=2) + "\n"
    path = tmp_path / "run" / "run.json"
    assert path.read_bytes() == first.encode() + b" " * RECORD_RESERVE
    folder.write_record({"status": "done", "rows": 3})
    assert path.read_text() == json.dumps({"status": "done", "rows": 3}, indent=2) + "\n"
    big = {"status": "done", "values": [0] * 12_000}
    assert len(json.dumps(big, indent=2)) > len(first) + RECORD_RESERVE > len(json.dumps(big))
    folder.write_record(big)
    assert path.read_text() == json.dumps(big) + "\n"
    folder.write_record({"status": "again"}, name="other.json")
    assert (tmp_path / "run" / "other.json").read_bytes().endswith(b" " * RECORD_RESERVE)
    folder.close()


def test_safe_name_strips_the_ends_before_it_cuts_to_100_characters():
    assert safe_name("_" * 5 + "a" * 100) == "a" * 100
    assert safe_name("Xa.X") == "Xa.X"


def test_a_busy_folder_without_a_record_names_no_pid(tmp_path):
    first = ResultsFolder(tmp_path / "run", MEMBERS).open()
    assert lines(ResultsFolder(tmp_path / "run", MEMBERS, overwrite=True).check) == [
        f"--out: {tmp_path / 'run'}: is being written by another process; wait for it to end or choose another folder"]
    first.write_record({"status": "running", "pid": "not a number"})
    assert lines(ResultsFolder(tmp_path / "run", MEMBERS, overwrite=True).check)[0].endswith(
        "is being written by another process; wait for it to end or choose another folder")
    first.close()


def test_a_record_holds_values_json_does_not_know_as_text(tmp_path):
    folder = ResultsFolder(tmp_path / "run", MEMBERS).open()
    folder.write_record({"out": tmp_path})
    assert json.loads((tmp_path / "run" / "run.json").read_text()) == {"out": str(tmp_path)}
    folder.write_record({"out": tmp_path, "values": [0] * 12_000})  # compact, past the reserve
    assert json.loads((tmp_path / "run" / "run.json").read_text())["out"] == str(tmp_path)
    folder.close()


def test_close_and_abandon_may_be_called_again(tmp_path):
    folder = ResultsFolder(tmp_path / "a" / "b", MEMBERS).open()
    folder.close()
    folder.close()
    folder.abandon()
    folder.abandon()
    assert not (tmp_path / "a").exists()


def test_an_atomic_write_makes_a_file_readable_by_all_and_writable_by_its_owner(tmp_path):
    umask = os.umask(0o022)
    try:
        write_file_atomically(tmp_path / "run.json", "x")
    finally:
        os.umask(umask)
    assert (tmp_path / "run.json").stat().st_mode & 0o777 == 0o644


# -- failures of the operating system, in this process ----------------------------------------------------------
# A real read-only or full tmpfs where the kernel can make the failure (root only: the tmpfs fixture skips
# otherwise); where it cannot for root (permission, quota, I/O), the system call itself fails with that errno.

def _remount(mount, options):
    import subprocess

    subprocess.run(["mount", "-o", f"remount,{options}", str(mount)], check=True)


def _everything_below(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_a_read_only_file_system_is_refused_with_its_reason_and_leaves_no_folder(tmpfs):
    _remount(tmpfs, "ro")
    target = tmpfs / "new" / "deeper"
    assert lines(ResultsFolder(target, MEMBERS, option="--report").open) == [
        f"--report: {target}: cannot create the folder: the file system is read-only; "
        f"choose a folder you can write to"]
    assert _everything_below(tmpfs) == []


def test_a_file_system_without_room_for_a_folder_is_refused_as_full_and_keeps_what_was_there(tmpfs):
    (tmpfs / "a").mkdir()
    _remount(tmpfs, "nr_inodes=2")  # the root and a: no inode for another folder
    target = tmpfs / "a" / "b" / "c"
    assert lines(ResultsFolder(target, MEMBERS).open) == [
        f"--out: {target}: cannot create the folder: the disk is full; choose a folder you can write to"]
    assert _everything_below(tmpfs) == ["a"]


def _failing(call, errno_or_text, where):
    """``call`` (an ``os`` function) that fails as the kernel does for ``where``: ``OSError(errno, strerror)``,
    or an ``OSError`` with only a text (no errno, as some libraries raise); any other path is served."""
    def failing(path, *args, **kwargs):
        if os.fspath(path) != os.fspath(where):
            return call(path, *args, **kwargs)
        if isinstance(errno_or_text, str):
            raise OSError(errno_or_text)
        raise OSError(errno_or_text, os.strerror(errno_or_text), os.fspath(path))
    return failing


OS_REASONS = [
    (errno.ENOSPC, "the disk is full"), (errno.EDQUOT, "the disk quota is exceeded"),
    (errno.EROFS, "the file system is read-only"), (errno.EACCES, "permission denied"),
    (errno.EPERM, "permission denied"), (errno.ENOTDIR, "a part of the path is a file"),
    (errno.EIO, "Input/output error"),  # any other errno: the system's own words
    ("the device went away", "the device went away"),  # no errno: the error's text
]


@pytest.mark.parametrize("error, reason", OS_REASONS)
def test_a_folder_that_cannot_be_made_is_refused_with_the_reason_and_nothing_is_left(tmp_path, monkeypatch,
                                                                                      error, reason):
    target = tmp_path / "a" / "b"
    monkeypatch.setattr(os, "mkdir", _failing(os.mkdir, error, target))
    assert lines(ResultsFolder(target, MEMBERS, option="--report").open) == [
        f"--report: {target}: cannot create the folder: {reason}; choose a folder you can write to"]
    assert os.listdir(tmp_path) == []  # a, made before b failed, removed again


@pytest.mark.parametrize("error, reason", OS_REASONS)
def test_a_folder_that_cannot_be_read_is_refused_with_the_reason(tmp_path, monkeypatch, error, reason):
    monkeypatch.setattr(os, "scandir", _failing(os.scandir, error, tmp_path))
    expected = [f"--report: {tmp_path}: cannot read the folder: {reason}; choose a folder you can write to"]
    folder = ResultsFolder(tmp_path, MEMBERS, option="--report")
    assert lines(folder.check) == expected and lines(folder.open) == expected


def _between_check_and_lock(monkeypatch, folder, act):
    """Run ``act`` when ``folder``'s :meth:`~ResultsFolder.open` opens the descriptor it locks, after
    :meth:`~ResultsFolder.check` has passed: as another process that takes the folder just then would."""
    real_open = os.open
    opened = []

    def open_then_act(path, *args, **kwargs):
        if os.fspath(path) == os.fspath(folder):
            opened.append(path)
            if len(opened) == 2:  # 1: check's probe of the lock; 2: the descriptor open locks
                act()
        return real_open(path, *args, **kwargs)
    monkeypatch.setattr(os, "open", open_then_act)


def test_a_folder_another_writer_locks_after_the_check_is_refused_and_left_to_it(tmp_path, monkeypatch):
    rivals = []

    def rival_takes_it():
        rivals.append(ResultsFolder(tmp_path, MEMBERS).open())
        rivals[0].write_record({"status": "running", "pid": 777})
    _between_check_and_lock(monkeypatch, tmp_path, rival_takes_it)
    assert lines(ResultsFolder(tmp_path, MEMBERS).open) == [
        f"--out: {tmp_path}: is being written by another process (pid 777); "
        f"wait for it to end or choose another folder"]
    assert os.listdir(tmp_path) == ["run.json"]  # the rival's record, untouched
    rivals[0].close()


def test_files_written_after_the_check_are_found_again_under_the_lock(tmp_path, monkeypatch):
    _between_check_and_lock(monkeypatch, tmp_path, lambda: (tmp_path / "results.csv").write_text("theirs"))
    assert lines(ResultsFolder(tmp_path, MEMBERS).open) == [
        f"--out: {tmp_path}: holds the results of an earlier run (results.csv); "
        f"give --overwrite to replace them, or choose another folder"]
    assert (tmp_path / "results.csv").read_text() == "theirs"
    monkeypatch.undo()
    ResultsFolder(tmp_path, MEMBERS, overwrite=True).open().close()  # the refused open released its lock
    assert os.listdir(tmp_path) == []


def test_a_record_exactly_as_long_as_its_room_is_kept_indented(tmp_path):
    folder = ResultsFolder(tmp_path / "run", MEMBERS).open()
    folder.write_record({"status": "running"})
    room = len(json.dumps({"status": "running"}, indent=2) + "\n") + RECORD_RESERVE
    filler = room - len(json.dumps({"status": "done", "note": ""}, indent=2) + "\n")
    exact = {"status": "done", "note": "x" * filler}
    assert len(json.dumps(exact, indent=2) + "\n") == room
    folder.write_record(exact)
    assert (tmp_path / "run" / "run.json").read_text() == json.dumps(exact, indent=2) + "\n"
    folder.close()


def test_a_record_is_written_whole_by_writes_the_kernel_shortens(tmp_path, monkeypatch):
    """``pwrite`` may write fewer bytes than asked (POSIX): the rest follows from where it stopped."""
    folder = ResultsFolder(tmp_path / "run", MEMBERS).open()
    folder.write_record({"status": "running"})
    real_pwrite = os.pwrite
    offsets = []

    def at_most_100_bytes(fd, data, offset):
        assert offset not in offsets, "the same bytes written twice"
        offsets.append(offset)
        return real_pwrite(fd, data[:100], offset)
    monkeypatch.setattr(os, "pwrite", at_most_100_bytes)
    record = {"status": "done", "values": list(range(100))}
    folder.write_record(record)
    expected = json.dumps(record, indent=2) + "\n"
    assert (tmp_path / "run" / "run.json").read_text() == expected
    assert offsets == list(range(0, len(expected.encode()), 100))
    folder.close()


def test_a_parent_another_process_makes_meanwhile_is_used_and_not_removed(tmp_path, monkeypatch):
    real_mkdir = os.mkdir

    def rival_first(path, *args, **kwargs):
        if os.fspath(path) == os.fspath(tmp_path / "a"):
            real_mkdir(path)  # the rival's, just before ours
        return real_mkdir(path, *args, **kwargs)
    monkeypatch.setattr(os, "mkdir", rival_first)
    folder = ResultsFolder(tmp_path / "a" / "b" / "c", MEMBERS).open()
    assert (tmp_path / "a" / "b" / "c").is_dir()
    folder.close()
    folder.abandon()
    assert os.listdir(tmp_path) == ["a"] and os.listdir(tmp_path / "a") == []  # b and c ours, a the rival's


def test_abandon_forgets_the_folders_it_had_to_keep(tmp_path):
    folder = ResultsFolder(tmp_path / "a" / "b", MEMBERS).open()
    (tmp_path / "a" / "b" / "kept").write_text("")
    folder.close()
    folder.abandon()  # b holds a file: b and a kept
    (tmp_path / "a" / "b" / "kept").unlink()
    folder.abandon()  # the folders are no longer this command's to remove
    assert (tmp_path / "a" / "b").is_dir()
