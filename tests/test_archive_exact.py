"""orchestrator/archive.py: the display name through every entry point, the read errors, what the decompression
counts, the FMU check and its cache, the extraction's modes and clean-up, the XML parser's options (issue 25, the
survivors of its mutation run; the refusals themselves are in tests/test_archive_refusals.py).

The checks repeated behind the header check (the byte counts while decompressing, where an extracted entry lands,
the parsed document's DOCTYPE and entity references) are tested by calling the step that holds them directly,
with what the header check or the DOCTYPE byte search would have refused first.
"""

import io
import os
import shutil
import subprocess
import zipfile

import pytest
from test_archive_refusals import MODEL, REFUSED, _lie, _patch, lines, make_zip

from lxml import etree

from orchestrator.archive import (DEFAULT_LIMITS, Limits, _Budget, _parse_untrusted, _parser,
                                  _remove_partial_extraction, _remove_quietly, _write_entry, check_fmu_archive,
                                  extract_archive, inspect_archive, parse_xml, parse_xml_file, read_file_bounded,
                                  read_member)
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


# -- the byte counts while decompressing, behind the header check ------------------------------------------------
class _OverProducing:
    """An archive whose entry decompresses to ``data``, whatever its header says (zipfile stops at the header's
    size, so only a broken or hostile decompressor gets here)."""

    def __init__(self, data):
        self.data = data

    def open(self, info):
        return io.BytesIO(self.data)


def _announcing(name, size):
    info = zipfile.ZipInfo(name)
    info.file_size = size
    return info


def test_an_entry_that_decompresses_to_more_than_its_header_announces_is_refused_before_any_byte_is_given():
    budget = _Budget("shown.ssp", DEFAULT_LIMITS)
    chunks = []
    with pytest.raises(InputError) as caught:
        for chunk in budget.stream(_OverProducing(bytes(101)), _announcing("a.bin", 100)):
            chunks.append(chunk)
    assert caught.value.lines() == [
        f"shown.ssp: zip entry 'a.bin': expands beyond the 100 bytes its header announces; {REFUSED}"]
    assert chunks == []


def test_an_entry_that_decompresses_to_exactly_its_header_size_is_given_whole():
    budget = _Budget("shown.ssp", DEFAULT_LIMITS)
    assert b"".join(budget.stream(_OverProducing(bytes(100)), _announcing("a.bin", 100))) == bytes(100)
    assert budget.total == 100


def test_the_entry_limit_is_enforced_on_the_bytes_decompressed(tmp_path):
    ssp = make_zip(tmp_path / "big.ssp", [("a.bin", bytes(101)), ("b.bin", bytes(100))])
    with zipfile.ZipFile(ssp) as archive:
        budget = _Budget("shown.ssp", Limits(max_entry_size=100))
        assert problems(lambda: list(budget.stream(archive, archive.getinfo("a.bin")))) == [
            f"shown.ssp: zip entry 'a.bin': expands beyond the limit of 100 bytes; {REFUSED}"]
        assert b"".join(_Budget("shown.ssp", Limits(max_entry_size=100)).stream(
            archive, archive.getinfo("b.bin"))) == bytes(100)


def test_the_total_limit_is_enforced_on_the_bytes_decompressed_by_all_entries(tmp_path):
    ssp = make_zip(tmp_path / "sum.ssp", [("a.bin", bytes(60)), ("b.bin", bytes(41)), ("c.bin", bytes(40))])
    with zipfile.ZipFile(ssp) as archive:
        budget = _Budget("shown.ssp", Limits(max_total_size=100))
        assert list(budget.stream(archive, archive.getinfo("a.bin"))) == [bytes(60)]
        assert list(budget.stream(archive, archive.getinfo("c.bin"))) == [bytes(40)]  # 100 in all: the limit
        assert budget.total == 100
        budget = _Budget("shown.ssp", Limits(max_total_size=100))
        list(budget.stream(archive, archive.getinfo("a.bin")))
        assert problems(lambda: list(budget.stream(archive, archive.getinfo("b.bin")))) == [
            f"shown.ssp: zip entry 'b.bin': the entries expand beyond the limit of 100 bytes in all; {REFUSED}"]


def test_the_decompression_holds_at_most_64_kib_of_an_entry_at_a_time(tmp_path):
    fmu = make_zip(tmp_path / "M.fmu", [("big.bin", bytes(BIG))])
    with zipfile.ZipFile(fmu) as archive:
        sizes = [len(chunk) for chunk in _Budget("M.fmu", DEFAULT_LIMITS).stream(archive, archive.getinfo("big.bin"))]
    assert sizes == [65536, 65536, 65536, BIG - 3 * 65536]


# -- where an extracted entry lands, behind the header check -------------------------------------------------------
LANDING = "the archive is refused"


def write_entry(tmp_path, name, data=b"new"):
    """``_write_entry`` of one entry ``name`` into the work folder ``tmp_path/work`` (made if missing)."""
    ssp = make_zip(tmp_path / "one.ssp", [(name, data)])
    root = (tmp_path / "work").resolve()
    root.mkdir(exist_ok=True)
    with zipfile.ZipFile(ssp) as archive:
        (info,) = archive.infolist()
        _write_entry(archive, info, root, _Budget("shown.ssp", DEFAULT_LIMITS))
    return root


def test_an_entry_is_written_below_the_work_folder(tmp_path):
    root = write_entry(tmp_path, "d/e/a.txt", b"abc")
    assert (root / "d" / "e" / "a.txt").read_bytes() == b"abc"


def test_an_absolute_entry_name_would_be_written_outside_the_work_folder(tmp_path):
    name = f"{tmp_path}/outside.txt"  # absolute: below tmp_path, beside the work folder
    with pytest.raises(InputError) as caught:
        write_entry(tmp_path, name)
    assert caught.value.lines() == [
        f"shown.ssp: zip entry '{name}': would be written outside the work folder; {LANDING}"]
    assert not (tmp_path / "outside.txt").exists()


def test_a_dot_dot_entry_name_would_be_written_outside_the_work_folder(tmp_path):
    with pytest.raises(InputError) as caught:
        write_entry(tmp_path, "../outside.txt")
    assert caught.value.lines() == [
        f"shown.ssp: zip entry '../outside.txt': would be written outside the work folder; {LANDING}"]
    assert not (tmp_path / "outside.txt").exists()


def test_an_entry_below_a_link_in_the_work_folder_would_be_written_through_it(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "link").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(InputError) as caught:
        write_entry(tmp_path, "link/a.txt")
    assert caught.value.lines() == [f"shown.ssp: zip entry 'link/a.txt': would be written through a link; {LANDING}"]
    assert list(elsewhere.iterdir()) == []


def test_an_entry_onto_an_existing_file_clashes_and_leaves_the_file(tmp_path):
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "a.txt").write_bytes(b"old")
    with pytest.raises(InputError) as caught:
        write_entry(tmp_path, "a.txt")
    assert caught.value.lines() == [
        f"shown.ssp: zip entry 'a.txt': clashes with another entry of the archive; {LANDING}"]
    assert (tmp_path / "work" / "a.txt").read_bytes() == b"old"


@pytest.mark.parametrize("victim_exists", [True, False])
def test_an_entry_onto_a_link_clashes_and_neither_follows_nor_replaces_it(tmp_path, victim_exists):
    victim = tmp_path / "victim.txt"
    if victim_exists:
        victim.write_bytes(b"old")
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "a.txt").symlink_to(victim)
    with pytest.raises(InputError) as caught:
        write_entry(tmp_path, "a.txt")
    assert caught.value.lines() == [
        f"shown.ssp: zip entry 'a.txt': clashes with another entry of the archive; {LANDING}"]
    assert (tmp_path / "work" / "a.txt").is_symlink()
    assert (victim.read_bytes() if victim_exists else victim.exists()) == (b"old" if victim_exists else False)


# -- the clean-up of a failed extraction ------------------------------------------------------------------------
def test_the_clean_up_of_a_work_folder_already_gone_does_not_raise(tmp_path):
    _remove_partial_extraction(tmp_path / "gone", created=True)
    _remove_quietly(tmp_path / "gone")
    assert not (tmp_path / "gone").exists()


def immutable_file(path):
    """``path`` made a file that not even root can remove (``chattr +i``), or skip the test where that fails."""
    path.write_bytes(b"stays")
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode:
        pytest.skip("chattr +i is not available here")
    return path


def test_a_folder_that_cannot_be_removed_stays_and_the_clean_up_does_not_raise(tmp_path):
    folder = tmp_path / "work" / "d"
    folder.mkdir(parents=True)
    stuck = immutable_file(folder / "stuck.bin")
    try:
        _remove_quietly(folder)
        _remove_partial_extraction(tmp_path / "work", created=False)
        _remove_partial_extraction(tmp_path / "work", created=True)
        assert stuck.read_bytes() == b"stays"
    finally:
        subprocess.run(["chattr", "-i", str(stuck)], check=True)


def test_the_clean_up_removes_a_folder_it_created_whole(tmp_path):
    work = tmp_path / "work"
    (work / "d").mkdir(parents=True)
    (work / "d" / "a.txt").write_bytes(b"a")
    _remove_partial_extraction(work, created=True)
    assert not work.exists()


def test_the_clean_up_of_an_existing_folder_removes_links_not_what_they_point_to(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_bytes(b"keep")
    work = tmp_path / "work"
    (work / "d" / "e").mkdir(parents=True)
    (work / "d" / "e" / "a.txt").write_bytes(b"a")
    (work / "b.txt").write_bytes(b"b")
    (work / "folder_link").symlink_to(elsewhere, target_is_directory=True)
    (work / "file_link").symlink_to(elsewhere / "keep.txt")
    _remove_partial_extraction(work, created=False)
    assert list(work.iterdir()) == []
    assert (elsewhere / "keep.txt").read_bytes() == b"keep"


# -- the XML parser and the checks behind the DOCTYPE byte search ------------------------------------------------
INTERNAL_ENTITY = b'<!DOCTYPE a [<!ENTITY e "x">]>\n<a>\n&e;</a>'
DECLARATION_HINT = "SSP and FMI files never need a DOCTYPE; remove it (entity declarations are refused for safety)"


def test_the_parser_does_not_resolve_a_declared_entity():
    root = etree.fromstring(INTERNAL_ENTITY, _parser())
    assert root.text == "\n"
    assert [(node.text, node.sourceline) for node in root] == [("&e;", 3)]


@pytest.mark.parametrize("content", [b'<!ENTITY e "x">', b"<!ENTITY broken"])
def test_the_parser_reads_no_external_dtd(tmp_path, content):
    dtd = tmp_path / "d.dtd"
    dtd.write_bytes(content)
    document = f'<!DOCTYPE a SYSTEM "{dtd}"><a>&e;</a>'.encode()
    root = etree.fromstring(document, _parser())
    external = root.getroottree().docinfo.externalDTD
    assert external is None or [entity.name for entity in external.entities()] == []
    assert (root.text, [node.text for node in root]) == (None, ["&e;"])


@pytest.mark.skipif(etree.LIBXML_VERSION >= (2, 15), reason="lxml skips the IDs without loading the subset")
def test_without_its_resolver_the_parsers_options_would_read_an_external_dtd(tmp_path):
    """Why ``_parser`` has a resolver: lxml's collect_ids=False makes libxml2 load the subset despite load_dtd=False."""
    dtd = tmp_path / "d.dtd"
    dtd.write_bytes(b"<!ENTITY broken")
    with pytest.raises(etree.XMLSyntaxError, match="Space required after the entity name"):
        etree.fromstring(f'<!DOCTYPE a SYSTEM "{dtd}"><a/>'.encode(),
                         etree.XMLParser(resolve_entities=False, load_dtd=False, collect_ids=False))


def test_the_parser_builds_no_id_table_so_a_repeated_xml_id_is_not_a_syntax_error():
    root = parse_xml(b'<a><b xml:id="x"/><c xml:id="x"/></a>', "f.xml")
    assert [child.tag for child in root] == ["b", "c"]
    assert root.xpath("id('x')") == []


def test_text_that_lxml_cannot_take_cannot_be_parsed_as_xml():
    assert problems(lambda: _parse_untrusted('<?xml version="1.0" encoding="utf-8"?><a/>', "f.xml", "SSD")) == [
        "f.xml: SSD: cannot be parsed as XML: Unicode strings with encoding declaration are not supported. "
        "Please use bytes input or XML fragments without declaration.; fix the XML syntax"]


@pytest.mark.parametrize("document", [b"<!DOCTYPE a><a/>", b'<!DOCTYPE a SYSTEM "x.dtd"><a/>',
                                      b'<!DOCTYPE a [<!ENTITY e "x">]><a/>'])
def test_a_parsed_document_with_a_doctype_is_refused(document):
    assert problems(lambda: _parse_untrusted(document, "f.xml", "SSD")) == [
        f"f.xml: SSD: has a DOCTYPE or entity declaration; {DECLARATION_HINT}"]


def test_a_parsed_entity_reference_is_refused_with_its_line():
    assert problems(lambda: _parse_untrusted(INTERNAL_ENTITY, "f.xml", "SSD")) == [
        f"f.xml: SSD (line 3): uses the entity reference &e;; {DECLARATION_HINT}"]


def test_a_document_without_a_doctype_or_entity_reference_is_parsed():
    root = _parse_untrusted(b"<a>&lt;&#65;<b/></a>", "f.xml", "SSD")
    assert (root.text, [child.tag for child in root]) == ("<A", ["b"])
