"""orchestrator/archive.py: the display name through every entry point, the read errors, what the decompression
counts, the FMU check and its cache, the extraction's modes and clean-up, the XML parser's options (issue 25, the
survivors of its mutation run; the refusals themselves are in tests/test_archive_refusals.py).
"""

import os
import zipfile

import pytest
from test_archive_refusals import MODEL, REFUSED, _lie, _patch, lines, make_zip

from orchestrator.archive import (Limits, check_fmu_archive, extract_archive, inspect_archive, parse_xml,
                                  parse_xml_file, read_file_bounded, read_member)
from orchestrator.errors import InputError

DOT_DOT = "has '..' in its path (it would be written outside the extraction folder)"
NOT_A_ZIP = ("is not a zip archive (SSP and FMU files are zip archives); rebuild it, e.g. with "
             "`python -m orchestrator build-ssp` or `make fmus`")
BIG = 200_000  # more than the 64 KiB the decompression reads at a time
UNREADABLE = "/proc/self/mem"  # a regular file whose first read fails (EIO), even for root


def read_failure_is_available():
    try:
        with open(UNREADABLE, "rb") as handle:
            handle.read(4)
    except OSError:
        return True
    return False


needs_unreadable = pytest.mark.skipif(not read_failure_is_available(), reason=f"{UNREADABLE} reads on this system")


def entry_points(path, tmp_path):
    """Each reader of an archive, called on ``path`` with the display name ``shown.ssp``."""
    return {"inspect_archive": lambda: inspect_archive(path, display="shown.ssp"),
            "extract_archive": lambda: extract_archive(path, tmp_path / "work", display="shown.ssp"),
            "read_member": lambda: read_member(path, "modelDescription.xml", display="shown.ssp"),
            "check_fmu_archive": lambda: check_fmu_archive(path, display="shown.ssp")}


def problems(call):
    with pytest.raises(InputError) as caught:
        call()
    return caught.value.lines()


# -- the display name, through every entry point ---------------------------------------------------------------
@pytest.mark.parametrize("reader", ["inspect_archive", "extract_archive", "read_member", "check_fmu_archive"])
def test_every_reader_names_the_display_for_the_file_and_for_its_entries(tmp_path, reader):
    text = tmp_path / "text.ssp"
    text.write_text("hello")
    assert problems(entry_points(text, tmp_path)[reader]) == [f"shown.ssp: file: {NOT_A_ZIP}"]
    bad = make_zip(tmp_path / "bad.ssp", [("modelDescription.xml", MODEL), ("../x", b"")])
    assert problems(entry_points(bad, tmp_path)[reader]) == [f"shown.ssp: zip entry '../x': {DOT_DOT}; {REFUSED}"]


@needs_unreadable
def test_an_archive_that_cannot_be_read_says_so():
    assert lines(inspect_archive, UNREADABLE, display="mem.ssp") == [
        "mem.ssp: file: cannot be read: Input/output error; check the permissions"]


# -- entry names and sizes in the header check -----------------------------------------------------------------
def test_a_nul_in_a_stored_name_is_refused_though_zipfile_cuts_the_name_there(tmp_path):
    ssp = make_zip(tmp_path / "nul.ssp", [("aXb", b"1")])
    ssp.write_bytes(ssp.read_bytes().replace(b"aXb", b"a\x00b"))
    (info,) = zipfile.ZipFile(ssp).infolist()
    assert (info.orig_filename, info.filename) == ("a\x00b", "a")
    assert lines(inspect_archive, ssp) == [f"{ssp}: zip entry 'a\\x00b': has a NUL character in its name; {REFUSED}"]


def test_a_two_character_drive_path_is_refused(tmp_path):
    ssp = make_zip(tmp_path / "drive.ssp", [("C:", b"1")])
    assert lines(inspect_archive, ssp) == [f"{ssp}: zip entry 'C:': has a drive-letter path; {REFUSED}"]


def test_the_ratio_of_an_entry_compressed_to_one_byte(tmp_path):
    """A header announcing 150 bytes from 1 compressed byte: 150 times, over a limit of 100 (not 75 over 2)."""
    ssp = make_zip(tmp_path / "one.ssp", [("a.bin", bytes(150))], method=zipfile.ZIP_STORED)
    _patch(ssp, "a.bin", local=(18, "<I", 1), central=(20, "<I", 1))
    assert lines(inspect_archive, ssp, limits=Limits(max_ratio=100.0, ratio_floor=10)) == [
        f"{ssp}: zip entry 'a.bin': would expand 150 times (limit 100): a zip bomb; {REFUSED}"]


def test_only_the_trailing_slash_makes_a_folder_the_same_path(tmp_path):
    ssp = make_zip(tmp_path / "names.ssp", [("dX/", b""), ("d", b"1"), ("eX", b"2"), ("e/", b"")])
    assert [info.filename for info in inspect_archive(ssp)] == ["dX/", "d", "eX", "e/"]


# -- what the decompression counts -----------------------------------------------------------------------------
def test_an_entry_larger_than_one_read_is_extracted_and_read_whole(tmp_path):
    data = bytes(range(256)) * (BIG // 256)
    fmu = make_zip(tmp_path / "M.fmu", [("modelDescription.xml", MODEL), ("big.bin", data)])
    work = extract_archive(fmu, tmp_path / "work")
    assert (work / "big.bin").read_bytes() == data
    assert read_member(fmu, "big.bin", max_size=len(data)) == data
    assert [info.filename for info in check_fmu_archive(fmu)] == ["modelDescription.xml", "big.bin"]


def test_entries_that_fill_the_total_limit_exactly_are_extracted(tmp_path):
    ssp = make_zip(tmp_path / "full.ssp", [("a.bin", bytes(600)), ("b.bin", bytes(400))], method=zipfile.ZIP_STORED)
    work = extract_archive(ssp, tmp_path / "work", limits=Limits(max_total_size=1000))
    assert sorted(p.name for p in work.iterdir()) == ["a.bin", "b.bin"]


def test_an_entry_shorter_than_its_header_is_refused_with_both_sizes(tmp_path):
    ssp = make_zip(tmp_path / "short.ssp", [("a.bin", b"12345")], method=zipfile.ZIP_STORED)
    _lie(ssp, "a.bin", 10)
    assert lines(extract_archive, ssp, dest=tmp_path / "work", display="shown.ssp") == [
        "shown.ssp: zip entry 'a.bin': expands to 5 bytes, not the 10 its header announces; "
        "the archive is damaged; rebuild or re-download it"]


# -- the FMU check ---------------------------------------------------------------------------------------------
def test_an_fmu_passes_its_check_with_its_entries(tmp_path):
    fmu = make_zip(tmp_path / "M.fmu", [("modelDescription.xml", MODEL), ("resources/", b""),
                                        ("resources/a.txt", b"a")])
    assert [info.filename for info in check_fmu_archive(fmu)] == ["modelDescription.xml", "resources/",
                                                                  "resources/a.txt"]


def test_the_fmu_check_decompresses_every_file_entry(tmp_path):
    fmu = make_zip(tmp_path / "Short.fmu", [("modelDescription.xml", MODEL), ("resources/a.bin", b"12345")],
                   method=zipfile.ZIP_STORED)
    _lie(fmu, "resources/a.bin", 10)
    assert lines(check_fmu_archive, fmu) == [
        f"{fmu}: zip entry 'resources/a.bin': expands to 5 bytes, not the 10 its header announces; "
        f"the archive is damaged; rebuild or re-download it"]


def test_an_fmu_that_passed_is_not_checked_again_while_its_identity_stays(tmp_path):
    fmu = make_zip(tmp_path / "Same.fmu", [("modelDescription.xml", MODEL), ("resources/a.bin", b"12345")],
                   method=zipfile.ZIP_STORED)
    other = make_zip(tmp_path / "Other.fmu", [("modelDescription.xml", MODEL)])
    assert len(check_fmu_archive(fmu)) == 2
    status = fmu.stat()
    fmu.write_bytes(fmu.read_bytes().replace(b"12345", b"1234X"))  # same size; the CRC no longer matches
    os.utime(fmu, ns=(status.st_atime_ns, status.st_mtime_ns))
    assert [info.filename for info in check_fmu_archive(fmu)] == ["modelDescription.xml", "resources/a.bin"]
    assert [info.filename for info in check_fmu_archive(fmu)] == ["modelDescription.xml", "resources/a.bin"]
    assert [info.filename for info in check_fmu_archive(other)] == ["modelDescription.xml"]
    os.utime(fmu, ns=(status.st_atime_ns, status.st_mtime_ns + 1))  # now it is another file: checked again
    (problem,) = lines(check_fmu_archive, fmu)
    assert problem.startswith(f"{fmu}: zip entry 'resources/a.bin': cannot be decompressed (")


# -- extraction ------------------------------------------------------------------------------------------------
def test_a_folder_entry_after_a_file_inside_it_is_extracted(tmp_path):
    ssp = make_zip(tmp_path / "late.ssp", [("d/x.txt", b"x"), ("d/", b"")])
    work = extract_archive(ssp, tmp_path / "work")
    assert (work / "d" / "x.txt").read_bytes() == b"x"


def test_an_entry_without_parts_does_not_end_the_extraction(tmp_path):
    ssp = make_zip(tmp_path / "dot.ssp", [("./", b""), ("a.txt", b"a")])
    assert (extract_archive(ssp, tmp_path / "work") / "a.txt").read_bytes() == b"a"


def test_extracted_files_are_read_write_for_the_owner_and_readable_by_others(tmp_path):
    ssp = make_zip(tmp_path / "mode.ssp", [("a.txt", b"a")])
    umask = os.umask(0o022)
    try:
        work = extract_archive(ssp, tmp_path / "work")
    finally:
        os.umask(umask)
    assert (work / "a.txt").stat().st_mode & 0o777 == 0o644


def test_a_failure_removes_the_files_it_wrote_at_the_top_of_an_existing_folder(tmp_path):
    ssp = make_zip(tmp_path / "top.ssp", [("first.txt", b"1"), ("second.bin", b"12345")],
                   method=zipfile.ZIP_STORED)
    _lie(ssp, "second.bin", 10)
    work = tmp_path / "work"
    work.mkdir()
    lines(extract_archive, ssp, dest=work)
    assert list(work.iterdir()) == []


# -- members ---------------------------------------------------------------------------------------------------
def test_a_member_of_a_refused_archive_is_not_read(tmp_path):
    fmu = make_zip(tmp_path / "M.fmu", [("modelDescription.xml", MODEL), ("../x", b""), ("/abs", b"")])
    assert lines(read_member, fmu, name="modelDescription.xml") == [
        f"{fmu}: zip entry '../x': {DOT_DOT}; {REFUSED}", f"{fmu}: zip entry '/abs': has an absolute path; {REFUSED}"]


# -- XML -------------------------------------------------------------------------------------------------------
def test_blank_text_is_kept():
    root = parse_xml(b"<a>\n  <b/>\n</a>", "f.xml")
    assert root.text == "\n  " and root[0].tail == "\n"


def test_the_parser_keeps_libxml2s_depth_limit():
    deep = b"<a>" * 300 + b"</a>" * 300
    (problem,) = problems(lambda: parse_xml(deep, "f.xml"))
    assert problem.startswith("f.xml: XML document (line 1): is not well-formed XML: Excessive depth in document")


def test_a_bad_plain_file_is_named_an_xml_document_by_default(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_bytes(b"<a>")
    (problem,) = lines(parse_xml_file, bad)
    assert problem.startswith(f"{bad}: XML document (line 1): is not well-formed XML: ")
    (problem,) = lines(parse_xml_file, bad, display="shown.xml")
    assert problem.startswith("shown.xml: XML document (line 1): ")
    missing = tmp_path / "missing.xml"
    assert lines(parse_xml_file, missing, display="shown.xml") == ["shown.xml: file: does not exist; check the path"]


@needs_unreadable
def test_a_plain_file_that_cannot_be_read_says_so():
    assert lines(read_file_bounded, UNREADABLE, display="mem.xml") == [
        "mem.xml: file: cannot be read: Input/output error; check the permissions"]


def test_a_plain_file_larger_than_its_size_says_is_refused_after_the_limit():
    """/proc files announce 0 bytes: the limit is then found while reading."""
    assert os.stat("/proc/self/status").st_size == 0
    assert lines(read_file_bounded, "/proc/self/status", display="status.xml", limits=Limits(max_xml_size=10)) == [
        "status.xml: file: is larger than the limit of 10 bytes; this is not a file of this project"]
