"""Each refusal of orchestrator/archive.py, with its exact text, and each size limit on and either side of it
(issue 25: a check that refuses for the wrong reason, or at the wrong size, must turn a test red).

The archives are real zip files written by :mod:`zipfile`; a few header fields are patched in place to say
what zipfile would not write (symbolic links, encryption, other compression methods, lying sizes).
"""

import stat
import struct
import zipfile
from pathlib import Path

import pytest

from orchestrator.errors import InputError
from orchestrator.archive import (Limits, check_fmu_archive, entry_name_problem, extract_archive,
                                      inspect_archive, parse_xml, read_member)

REFUSED = "the archive is refused; rebuild it from trusted sources"
MODEL = b'<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{0}"/>'


def make_zip(path, entries, method=zipfile.ZIP_DEFLATED):
    with zipfile.ZipFile(path, "w", method) as archive:
        for info, data in entries:
            archive.writestr(info, data)
    return path


def lines(function, path, **kwargs):
    """The problems ``function(path)`` raises, as the CLI prints them (one line each)."""
    with pytest.raises(InputError) as caught:
        function(path, **kwargs)
    return [str(problem) for problem in caught.value.problems]


# -- entry names --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, reason", [
    ("", "has an empty name"),
    ("a\x00b", "has a NUL character in its name"),
    ("a\\b", "has a backslash in its name (a Windows path separator that can escape the folder)"),
    ("/etc/x", "has an absolute path"),
    ("C:x", "has a drive-letter path"),
    ("c:/x", "has a drive-letter path"),
    ("..", "has '..' in its path (it would be written outside the extraction folder)"),
    ("../x", "has '..' in its path (it would be written outside the extraction folder)"),
    ("binaries/../../x", "has '..' in its path (it would be written outside the extraction folder)"),
    ("a/b/..", "has '..' in its path (it would be written outside the extraction folder)"),
    ("..a", None), ("a..", None), ("a/..b/c", None), ("...", None), ("a:b", "has a drive-letter path"),
    ("1:x", None), ("ab:c", None), ("./a", None)])
def test_entry_name_problem(name, reason):
    assert entry_name_problem(name) == reason


@pytest.mark.parametrize("check", [inspect_archive, check_fmu_archive])
def test_a_dot_dot_inside_an_fmu_path_is_refused_by_the_header_check_with_its_reason(tmp_path, check):
    fmu = make_zip(tmp_path / "Slip.fmu", [("modelDescription.xml", MODEL), ("binaries/../../x", b"x")])
    assert lines(check, fmu) == [
        f"{fmu}: zip entry 'binaries/../../x': has '..' in its path (it would be written outside the extraction "
        f"folder); {REFUSED}"]


def test_names_that_only_look_like_dot_dot_are_extracted(tmp_path):
    ssp = make_zip(tmp_path / "dots.ssp", [("..a", b"1"), ("a/..b", b"2"), ("...", b"3")])
    extract_archive(ssp, tmp_path / "work")
    assert sorted(str(p.relative_to(tmp_path / "work")) for p in (tmp_path / "work").rglob("*") if p.is_file()) == [
        "...", "..a", "a/..b"]


def test_two_entries_on_one_path_and_an_entry_below_a_file(tmp_path):
    ssp = make_zip(tmp_path / "dup.ssp", [("a.txt", b"1"), ("a.txt/b", b"2"), ("d/", b""), ("d", b"3")])
    assert lines(inspect_archive, ssp) == [
        f"{ssp}: zip entry 'd': has the same path as entry 'd/'; {REFUSED}",
        f"{ssp}: zip entry 'a.txt/b': lies below 'a.txt', which is a file entry; {REFUSED}"]


# -- entry kinds ----------------------------------------------------------------------------------------------

def _patch(path, name, local, central):
    """Set a header field of entry ``name`` in both headers: ``(offset, format, value)`` (16-bit ones OR-ed)."""
    data = bytearray(Path(path).read_bytes())
    encoded = name.encode()
    for signature, length_at, name_at, (offset, fmt, value) in ((b"PK\x03\x04", 26, 30, local),
                                                                 (b"PK\x01\x02", 28, 46, central)):
        position = data.find(signature)
        while position >= 0:
            length = struct.unpack_from("<H", data, position + length_at)[0]
            if bytes(data[position + name_at:position + name_at + length]) == encoded:
                if fmt == "<H" and offset in (6, 8):  # the flags: OR
                    value = struct.unpack_from(fmt, data, position + offset)[0] | value
                struct.pack_into(fmt, data, position + offset, value)
            position = data.find(signature, position + 4)
    Path(path).write_bytes(bytes(data))


@pytest.mark.parametrize("kind, reason", [
    (stat.S_IFLNK, "is a symbolic link"), (stat.S_IFIFO, "is a special file (device, FIFO or socket)"),
    (stat.S_IFCHR, "is a special file (device, FIFO or socket)"), (stat.S_IFSOCK, "is a special file (device, FIFO or socket)")])
def test_links_and_special_files_are_refused(tmp_path, kind, reason):
    info = zipfile.ZipInfo("resources/odd")
    info.external_attr = (kind | 0o644) << 16
    ssp = make_zip(tmp_path / "odd.ssp", [(info, b"/etc/passwd")])
    assert lines(inspect_archive, ssp) == [f"{ssp}: zip entry 'resources/odd': {reason}; {REFUSED}"]


@pytest.mark.parametrize("kind", [0, stat.S_IFREG, stat.S_IFDIR])
def test_regular_files_folders_and_entries_without_a_mode_pass(tmp_path, kind):
    info = zipfile.ZipInfo("resources/" if kind == stat.S_IFDIR else "resources/file")
    info.external_attr = (kind | 0o644) << 16 if kind else 0
    ssp = make_zip(tmp_path / "fine.ssp", [(info, b"")])
    assert [i.filename for i in inspect_archive(ssp)] == [info.filename]


def test_a_folder_entry_with_content_is_refused(tmp_path):
    ssp = make_zip(tmp_path / "dir.ssp", [("d/", b"content")])
    assert lines(inspect_archive, ssp) == [f"{ssp}: zip entry 'd/': is a folder entry with content; {REFUSED}"]


def test_an_encrypted_entry_is_refused(tmp_path):
    ssp = make_zip(tmp_path / "enc.ssp", [("secret.bin", b"x")])
    _patch(ssp, "secret.bin", local=(6, "<H", 0x1), central=(8, "<H", 0x1))
    assert lines(inspect_archive, ssp) == [f"{ssp}: zip entry 'secret.bin': is encrypted; {REFUSED}"]


@pytest.mark.parametrize("method", [zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA])
def test_compression_methods_other_than_stored_and_deflate_are_refused(tmp_path, method):
    ssp = make_zip(tmp_path / "method.ssp", [("a.txt", b"hello")], method=method)
    assert lines(inspect_archive, ssp) == [
        f"{ssp}: zip entry 'a.txt': uses compression method {method} (only stored and deflate are accepted); "
        f"{REFUSED}"]


# -- size limits on and either side ---------------------------------------------------------------------------

@pytest.mark.parametrize("count, refused", [(19, False), (20, False), (21, True)])
def test_the_entry_count_limit(tmp_path, count, refused):
    ssp = make_zip(tmp_path / "many.ssp", [(f"{i}.txt", b"") for i in range(count)])
    if not refused:
        assert len(inspect_archive(ssp, limits=Limits(max_entries=20))) == count
        return
    assert lines(inspect_archive, ssp, limits=Limits(max_entries=20)) == [
        f"{ssp}: zip directory: has 21 entries, more than the limit of 20; this is not an SSP/FMU of this project"]


@pytest.mark.parametrize("size, refused", [(999, False), (1000, False), (1001, True)])
def test_the_entry_size_limit(tmp_path, size, refused):
    ssp = make_zip(tmp_path / "big.ssp", [("a.bin", bytes(size))], method=zipfile.ZIP_STORED)
    limits = Limits(max_entry_size=1000)
    if not refused:
        extract_archive(ssp, tmp_path / "work", limits=limits)
        assert (tmp_path / "work" / "a.bin").stat().st_size == size
        return
    assert lines(inspect_archive, ssp, limits=limits) == [
        f"{ssp}: zip entry 'a.bin': would expand to 1001 bytes, more than the limit of 1000; {REFUSED}"]


@pytest.mark.parametrize("size, refused", [(499, False), (500, False), (501, True)])
def test_the_total_size_limit(tmp_path, size, refused):
    ssp = make_zip(tmp_path / "total.ssp", [("a.bin", bytes(500)), ("b.bin", bytes(size))],
                   method=zipfile.ZIP_STORED)
    limits = Limits(max_total_size=1000)
    if not refused:
        assert len(inspect_archive(ssp, limits=limits)) == 2
        return
    assert lines(inspect_archive, ssp, limits=limits) == [
        f"{ssp}: zip directory: entries would expand to 1001 bytes in all, more than the limit of 1000; "
        f"this is not an SSP/FMU of this project"]


def test_the_compression_ratio_limit_on_and_either_side(tmp_path):
    """zeros deflate about 1000 times: a ratio limit just under the entry's ratio refuses it, one on it passes."""
    ssp = make_zip(tmp_path / "ratio.ssp", [("zeros.bin", bytes(2_000_000))])
    info = zipfile.ZipFile(ssp).getinfo("zeros.bin")
    ratio = info.file_size / info.compress_size
    assert inspect_archive(ssp, limits=Limits(max_ratio=ratio, ratio_floor=1000))
    assert lines(inspect_archive, ssp, limits=Limits(max_ratio=ratio * (1 - 1e-9), ratio_floor=1000)) == [
        f"{ssp}: zip entry 'zeros.bin': would expand {ratio:.0f} times (limit {ratio * (1 - 1e-9):g}): a zip bomb; "
        f"{REFUSED}"]
    # the ratio is checked only above the floor: on the floor it passes whatever the ratio
    assert inspect_archive(ssp, limits=Limits(max_ratio=1.0, ratio_floor=info.file_size))
    assert lines(inspect_archive, ssp, limits=Limits(max_ratio=1.0, ratio_floor=info.file_size - 1))[0].endswith(
        f"would expand {ratio:.0f} times (limit 1): a zip bomb; {REFUSED}")


# -- sizes counted while decompressing ----------------------------------------------------------------------------

def _lie(path, name, size):
    _patch(path, name, local=(22, "<I", size), central=(24, "<I", size))


def test_an_entry_that_expands_beyond_its_header_is_refused_while_extracting(tmp_path):
    ssp = make_zip(tmp_path / "liar.ssp", [("a.bin", bytes(300_000))])
    _lie(ssp, "a.bin", 1000)
    problems = lines(extract_archive, ssp, dest=tmp_path / "work")
    assert len(problems) == 1 and problems[0].startswith(f"{ssp}: zip entry 'a.bin': cannot be decompressed (")
    assert problems[0].endswith("; the archive is damaged; rebuild or re-download it")
    assert not (tmp_path / "work").exists()


def test_an_entry_shorter_than_its_header_says_is_refused(tmp_path):
    ssp = make_zip(tmp_path / "short.ssp", [("a.bin", b"12345")], method=zipfile.ZIP_STORED)
    info = zipfile.ZipFile(ssp).getinfo("a.bin")
    assert info.file_size == 5
    # a member read with a smaller size bound: the bytes beyond the announced size are counted
    assert read_member(ssp, "a.bin", max_size=5) == b"12345"
    assert lines(read_member, ssp, name="a.bin", max_size=4) == [
        f"{ssp}: zip entry 'a.bin': is 5 bytes, more than the limit of 4; this is not a file of this project"]


def test_a_missing_member_and_a_missing_model_description(tmp_path):
    fmu = make_zip(tmp_path / "NoModel.fmu", [("resources/a.txt", b"")])
    assert lines(read_member, fmu, name="modelDescription.xml") == [
        f"{fmu}: zip entry 'modelDescription.xml': is missing; the archive is not a valid FMU/SSP; rebuild it"]
    assert lines(check_fmu_archive, fmu) == [
        f"{fmu}: zip entry 'modelDescription.xml': is missing: this is not an FMU; rebuild it, e.g. with `make fmus`"]


# -- the file itself and the work folder ----------------------------------------------------------------------

def test_not_a_file_not_a_zip_and_a_damaged_zip(tmp_path):
    missing = tmp_path / "missing.ssp"
    assert lines(inspect_archive, missing) == [f"{missing}: file: does not exist; check the path"]
    assert lines(inspect_archive, tmp_path) == [f"{tmp_path}: file: is not a file; check the path"]
    text = tmp_path / "text.ssp"
    text.write_text("hello")
    assert lines(inspect_archive, text) == [
        f"{text}: file: is not a zip archive (SSP and FMU files are zip archives); rebuild it, e.g. with "
        f"`python -m orchestrator build-ssp` or `make fmus`"]
    good = make_zip(tmp_path / "good.ssp", [("a.txt", b"x" * 1000)])
    cut = tmp_path / "cut.ssp"
    cut.write_bytes(good.read_bytes()[:60])
    (problem,) = lines(inspect_archive, cut)
    assert problem.startswith(f"{cut}: file: is a damaged zip archive (") and problem.endswith(
        "); rebuild or re-download it")


def test_a_display_name_replaces_the_path(tmp_path):
    ssp = make_zip(tmp_path / "x.ssp", [("../x", b"")])
    assert lines(inspect_archive, ssp, display="shown.ssp") == [
        f"shown.ssp: zip entry '../x': has '..' in its path (it would be written outside the extraction folder); "
        f"{REFUSED}"]


def test_extraction_refuses_a_work_folder_that_is_not_empty(tmp_path):
    ssp = make_zip(tmp_path / "x.ssp", [("a.txt", b"")])
    work = tmp_path / "work"
    work.mkdir()
    (work / "other").write_text("")
    assert lines(extract_archive, ssp, dest=work) == [
        f"{work}: work folder: exists and is not an empty folder; extract into a new or empty folder"]
    assert (work / "other").exists()


# -- XML ----------------------------------------------------------------------------------------------------------

def test_xml_size_limit_on_and_either_side():
    data = b"<a>" + b"x" * 93 + b"</a>"
    assert len(data) == 100
    assert parse_xml(data, "f.xml", limits=Limits(max_xml_size=100)).tag == "a"
    with pytest.raises(InputError) as caught:
        parse_xml(data, "f.xml", limits=Limits(max_xml_size=99))
    assert caught.value.lines() == [
        "f.xml: XML document: is 100 bytes, more than the limit of 99; this is not a file of this project"]


@pytest.mark.parametrize("data", [b'<!DOCTYPE a><a/>', b'<!ENTITY x "y"><a/>',
                                  '<!DOCTYPE a><a/>'.encode("utf-16-le")])
def test_xml_with_a_doctype_or_an_entity_is_refused(data):
    with pytest.raises(InputError) as caught:
        parse_xml(data, "f.xml", what="SSD")
    assert caught.value.lines() == [
        "f.xml: SSD: has a DOCTYPE or entity declaration; SSP and FMI files never need a DOCTYPE; remove it "
        "(entity declarations are refused for safety)"]


# -- extraction, plain files (survivors of the mutation run, docs/TESTING.md) --------------------------------------

def test_extraction_writes_nested_folders_folder_entries_and_dot_parts(tmp_path):
    ssp = make_zip(tmp_path / "tree.ssp", [("d/", b""), ("a/b/c.txt", b"abc"), ("./e.txt", b"e"), ("a/f.txt", b"f"),
                                           ("g/h/", b"")])
    work = extract_archive(ssp, tmp_path / "new" / "work")  # parents created too
    assert work == tmp_path / "new" / "work"
    found = {str(p.relative_to(work)): (p.read_bytes() if p.is_file() else None) for p in work.rglob("*")}
    assert found == {"d": None, "a": None, "a/b": None, "a/b/c.txt": b"abc", "e.txt": b"e", "a/f.txt": b"f",
                     "g": None, "g/h": None}


def test_extraction_into_an_existing_empty_folder(tmp_path):
    ssp = make_zip(tmp_path / "x.ssp", [("a/b.txt", b"1")])
    work = tmp_path / "work"
    work.mkdir()
    assert extract_archive(ssp, work) == work and (work / "a" / "b.txt").read_bytes() == b"1"


@pytest.mark.parametrize("existing", [False, True])
def test_extraction_refuses_what_the_header_check_refuses_and_writes_nothing(tmp_path, existing):
    ssp = make_zip(tmp_path / "x.ssp", [("a.txt", b"1"), ("../up.txt", b"2")])
    work = tmp_path / "work"
    if existing:
        work.mkdir()
    assert lines(extract_archive, ssp, dest=work, display="shown.ssp") == [
        f"shown.ssp: zip entry '../up.txt': has '..' in its path (it would be written outside the extraction "
        f"folder); {REFUSED}"]
    assert work.exists() == existing and (not existing or list(work.iterdir()) == [])
    assert not (tmp_path / "up.txt").exists()


@pytest.mark.parametrize("existing", [False, True])
def test_a_failure_while_extracting_removes_what_was_written(tmp_path, existing):
    ssp = make_zip(tmp_path / "liar.ssp", [("a/first.txt", b"kept?"), ("b/zeros.bin", bytes(300_000))])
    _lie(ssp, "b/zeros.bin", 1000)
    work = tmp_path / "work"
    if existing:
        work.mkdir()
    (problem,) = lines(extract_archive, ssp, dest=work, display="shown.ssp")
    assert problem.startswith("shown.ssp: zip entry 'b/zeros.bin': ")
    assert work.exists() == existing and (not existing or list(work.iterdir()) == [])


def test_read_member_names_the_display_and_reads_through_the_budget(tmp_path):
    fmu = make_zip(tmp_path / "M.fmu", [("modelDescription.xml", MODEL), ("big.xml", bytes(300_000))])
    assert read_member(fmu, "modelDescription.xml") == MODEL
    _lie(fmu, "big.xml", 100)
    (problem,) = lines(read_member, fmu, name="big.xml", display="M.fmu (shown)")
    assert problem.startswith("M.fmu (shown): zip entry 'big.xml': cannot be decompressed (")


def test_read_file_bounded_on_and_either_side_of_the_limit(tmp_path):
    from orchestrator.archive import read_file_bounded

    path = tmp_path / "a.xml"
    path.write_bytes(b"x" * 100)
    assert read_file_bounded(path, limits=Limits(max_xml_size=100)) == b"x" * 100
    assert lines(read_file_bounded, path, display="shown.xml", limits=Limits(max_xml_size=99)) == [
        "shown.xml: file: is 100 bytes, more than the limit of 99; this is not a file of this project"]
    assert lines(read_file_bounded, tmp_path / "missing.xml") == [
        f"{tmp_path / 'missing.xml'}: file: does not exist; check the path"]
    assert lines(read_file_bounded, tmp_path) == [f"{tmp_path}: file: is not a file; check the path"]


def test_parse_xml_file_reads_parses_and_names_the_line(tmp_path):
    from orchestrator.archive import parse_xml_file

    good = tmp_path / "good.xml"
    good.write_bytes(b'<?xml version="1.0"?>\n<a x="1"><b/></a>\n')
    root = parse_xml_file(good)
    assert root.tag == "a" and root.get("x") == "1" and [c.tag for c in root] == ["b"]
    bad = tmp_path / "bad.xml"
    bad.write_bytes(b"<a>\n<b>\n</a>\n")
    (problem,) = lines(parse_xml_file, bad, display="shown.xml", what="SSD")
    assert problem.startswith("shown.xml: SSD (line 3): is not well-formed XML: ")
    assert problem.endswith("; fix the XML syntax")
    big = tmp_path / "big.xml"
    big.write_bytes(b"<a>" + b"x" * 200 + b"</a>")
    assert lines(parse_xml_file, big, limits=Limits(max_xml_size=100)) == [
        f"{big}: file: is 207 bytes, more than the limit of 100; this is not a file of this project"]

