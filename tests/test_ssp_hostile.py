"""Hostile input files: zip slip, links, zip bombs, XML entity attacks, garbage -- with real crafted files.

Every case must end in an InputError whose problems name the file and the
element (zip entry, XML line), and nothing may be written outside the work
folder.
"""

import os
import stat
import struct
import time
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from lxml import etree

from orchestrator.errors import InputError
from orchestrator.archive import Limits, check_fmu_archive, extract_archive
from orchestrator.fmi.model_description import load_model_description
from orchestrator.ssp import read_system
from orchestrator.archive import parse_xml

from test_ssp_validation import fake_model_description, write_folder

MB = 1024 * 1024


def make_zip(path, entries):
    """A zip at ``path`` from ``[(ZipInfo or name, bytes)]``."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for info, data in entries:
            archive.writestr(info, data)
    return path


def valid_ssp(tmp_path):
    """A valid .ssp (the crafted plant/controller system) and its members."""
    source = tmp_path / "source"
    write_folder(source)
    members = [(str(p.relative_to(source)), p.read_bytes()) for p in sorted(source.rglob("*")) if p.is_file()]
    return make_zip(tmp_path / "good.ssp", members), members


def files_below(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


def refused(path, **kwargs):
    """Read ``path`` expecting an InputError; its problems."""
    with pytest.raises(InputError) as caught:
        read_system(path, **kwargs)
    assert caught.value.problems
    for problem in caught.value.problems:
        assert "\n" not in str(problem)
    return caught.value.problems


@pytest.fixture
def work(tmp_path):
    folder = tmp_path / "work"
    folder.mkdir()
    return folder


def test_a_valid_archive_is_read_into_the_work_folder(tmp_path, work):
    ssp, _ = valid_ssp(tmp_path)
    system = read_system(ssp, work_dir=work)
    (extracted,) = work.iterdir()
    assert system.component("plant").fmu == extracted / "resources" / "Plant.fmu"
    assert system.component("plant").fmu.is_file()


# -- zip slip, links, special entries ---------------------------------------------

@pytest.mark.parametrize("name", ["../evil.txt", "resources/../../evil.txt", "/ABSOLUTE/evil.txt",
                                  "..\\evil.txt", "C:evil.txt", "resources/\x00evil.txt"])
def test_zip_slip_entries_are_refused(tmp_path, work, name):
    name = name.replace("/ABSOLUTE", str(tmp_path / "abs"))
    _, members = valid_ssp(tmp_path)
    ssp = make_zip(tmp_path / "slip.ssp", members + [(name, b"pwned")])
    before = files_below(tmp_path)
    problems = refused(ssp, work_dir=work)
    assert problems[0].file == str(ssp)
    assert problems[0].element.startswith("zip entry '")
    assert files_below(work) == []
    assert files_below(tmp_path) == before
    assert not (tmp_path / "abs").exists() and not (tmp_path.parent / "evil.txt").exists()


def test_a_symbolic_link_entry_is_refused(tmp_path, work):
    _, members = valid_ssp(tmp_path)
    link = zipfile.ZipInfo("resources/passwd")
    link.create_system = 3
    link.external_attr = (stat.S_IFLNK | 0o777) << 16
    ssp = make_zip(tmp_path / "link.ssp", members + [(link, b"/etc/passwd")])
    problem = next(p for p in refused(ssp, work_dir=work) if "symbolic link" in p.message)
    assert problem.element == "zip entry 'resources/passwd'"
    assert files_below(work) == []


def test_an_fmu_with_a_link_or_slip_is_refused_before_fmpy_sees_it(tmp_path):
    fmu = tmp_path / "Evil.fmu"
    link = zipfile.ZipInfo("binaries/linux64/Evil.so")
    link.external_attr = (stat.S_IFLNK | 0o777) << 16
    make_zip(fmu, [("modelDescription.xml", fake_model_description("Evil")), (link, b"/usr/lib/libc.so.6"),
                   ("../../outside.txt", b"x")])
    with pytest.raises(InputError) as caught:
        check_fmu_archive(fmu)
    text = str(caught.value)
    assert "symbolic link" in text and "'..'" in text and str(fmu) in text
    with pytest.raises(InputError):
        load_model_description(fmu)


@pytest.mark.filterwarnings("ignore:Duplicate name")
def test_duplicate_and_encrypted_entries_are_refused(tmp_path, work):
    _, members = valid_ssp(tmp_path)
    ssp = make_zip(tmp_path / "dup.ssp", members + [("SystemStructure.ssd", b"<other/>")])
    assert "same path" in str(refused(ssp, work_dir=work)[0])
    ssp = make_zip(tmp_path / "enc.ssp", members + [("resources/secret.bin", b"x")])
    _patch_headers(ssp, "resources/secret.bin", local=(6, "<H", 0x1), central=(8, "<H", 0x1))
    problem = next(p for p in refused(ssp, work_dir=work) if "encrypted" in p.message)
    assert problem.element == "zip entry 'resources/secret.bin'"


def test_too_many_entries(tmp_path, work):
    ssp = make_zip(tmp_path / "many.ssp", [(f"resources/{i}.txt", b"") for i in range(30)])
    problem = refused(ssp, work_dir=work, limits=Limits(max_entries=20))[0]
    assert problem.element == "zip directory" and "30 entries" in problem.message


# -- zip bombs ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def bomb_300mb(tmp_path_factory):
    """A real zip bomb: 300 MB of zeros deflated to about 300 kB."""
    path = tmp_path_factory.mktemp("bomb") / "bomb.ssp"
    info = zipfile.ZipInfo("resources/zeros.bin")
    info.compress_type = zipfile.ZIP_DEFLATED
    chunk = bytes(MB)
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("SystemStructure.ssd", b"<x/>")
        with archive.open(info, "w") as out:
            for _ in range(300):
                out.write(chunk)
    return path


def test_a_300_mb_bomb_is_refused_from_its_header_without_writing(bomb_300mb, work):
    started = time.perf_counter()
    problem = next(p for p in refused(bomb_300mb, work_dir=work) if "zeros.bin" in p.element)
    assert time.perf_counter() - started < 5
    assert "314572800 bytes" in problem.message and "limit" in problem.message
    assert files_below(work) == []


def test_compression_ratio_limit(tmp_path, work):
    ssp = make_zip(tmp_path / "ratio.ssp", [("SystemStructure.ssd", b"<x/>"), ("resources/zeros.bin", bytes(4 * MB))])
    problem = refused(ssp, work_dir=work, limits=Limits(max_ratio=50, ratio_floor=MB))[0]
    assert "zip bomb" in problem.message and problem.element == "zip entry 'resources/zeros.bin'"
    # the same archive passes with default limits for the ratio floor but a small entry limit catches it
    problem = refused(ssp, work_dir=work, limits=Limits(max_entry_size=MB))[0]
    assert "4194304 bytes" in problem.message


def test_total_size_limit(tmp_path, work):
    ssp = make_zip(tmp_path / "total.ssp", [(f"resources/{i}.bin", os.urandom(200_000)) for i in range(6)])
    problem = refused(ssp, work_dir=work, limits=Limits(max_total_size=MB))[0]
    assert problem.element == "zip directory" and "in all" in problem.message


def _patch_headers(path, name, local, central):
    """Overwrite a field of entry ``name`` in its local and central headers: ``(offset, struct format, value)``.

    ``value`` is OR-ed into 16-bit fields (flags) and replaces 32-bit ones (sizes).
    """
    data = bytearray(Path(path).read_bytes())
    encoded = name.encode()
    for signature, name_length_at, name_at, (offset, fmt, value) in ((b"PK\x03\x04", 26, 30, local),
                                                                      (b"PK\x01\x02", 28, 46, central)):
        position = data.find(signature)
        while position >= 0:
            length = struct.unpack_from("<H", data, position + name_length_at)[0]
            if bytes(data[position + name_at:position + name_at + length]) == encoded:
                if fmt == "<H":
                    value = struct.unpack_from(fmt, data, position + offset)[0] | value
                struct.pack_into(fmt, data, position + offset, value)
            position = data.find(signature, position + 4)
    Path(path).write_bytes(bytes(data))


def _lie_about_size(path, name, size):
    """Rewrite the uncompressed size of entry ``name`` in both its local and central headers."""
    _patch_headers(path, name, local=(22, "<I", size), central=(24, "<I", size))


def test_a_lying_header_cannot_get_more_onto_the_disk_than_announced(tmp_path, work):
    ssp = make_zip(tmp_path / "liar.ssp", [("SystemStructure.ssd", b"<x/>"), ("resources/zeros.bin", bytes(8 * MB))])
    _lie_about_size(ssp, "resources/zeros.bin", 1000)
    assert zipfile.ZipFile(ssp).getinfo("resources/zeros.bin").file_size == 1000  # passes the header checks
    problem = next(p for p in refused(ssp, work_dir=work, limits=Limits(max_entry_size=MB)) if "zeros" in p.element)
    assert problem.file == str(ssp) and "cannot be decompressed" in problem.message
    assert files_below(work) == []  # partial output removed
    # extracting explicitly behaves the same and leaves nothing behind
    with pytest.raises(InputError):
        extract_archive(ssp, work / "x", limits=Limits(max_entry_size=MB))
    assert not (work / "x").exists()


def test_a_lying_fmu_is_caught_by_check_fmu_archive(tmp_path):
    fmu = make_zip(tmp_path / "Liar.fmu", [("modelDescription.xml", fake_model_description("Liar")),
                                           ("binaries/linux64/Liar.so", bytes(4 * MB))])
    _lie_about_size(fmu, "binaries/linux64/Liar.so", 10)
    with pytest.raises(InputError, match="Liar.so"):
        check_fmu_archive(fmu)


# -- not a zip / damaged -------------------------------------------------------------

def test_a_non_zip_file_with_an_ssp_name(tmp_path, work):
    fake = tmp_path / "text.ssp"
    fake.write_text("this is not a zip\n")
    problem = refused(fake, work_dir=work)[0]
    assert problem.file == str(fake) and "not a zip archive" in problem.message
    assert files_below(work) == []


def test_a_zip_with_garbage_in_front_is_not_a_zip(tmp_path, work):
    ssp, _ = valid_ssp(tmp_path)
    polyglot = tmp_path / "polyglot.ssp"
    polyglot.write_bytes(b"#!/bin/sh\necho hi\n" + ssp.read_bytes())
    assert "not a zip archive" in refused(polyglot, work_dir=work)[0].message


def test_a_truncated_archive(tmp_path, work):
    ssp, _ = valid_ssp(tmp_path)
    cut = tmp_path / "cut.ssp"
    cut.write_bytes(ssp.read_bytes()[:300])
    assert "damaged" in refused(cut, work_dir=work)[0].message


def test_an_archive_without_an_ssd(tmp_path, work):
    ssp = make_zip(tmp_path / "empty.ssp", [("resources/readme.txt", b"hello")])
    problem = refused(ssp, work_dir=work)[0]
    assert problem.file == f"{ssp} (SystemStructure.ssd)" and "does not exist" in problem.message
    assert files_below(work) == []


def test_a_missing_path(tmp_path):
    assert refused(tmp_path / "nope.ssp")[0].message == "does not exist"


# -- XML attacks -----------------------------------------------------------------------

BILLION_LAUGHS = b"""<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
 <!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
 <!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
 <!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
 <!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">
]>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  version="1.0" name="&lol9;"><ssd:System name="s"/></ssd:SystemStructureDescription>
"""

EXTERNAL_ENTITY = b"""<?xml version="1.0"?>
<!DOCTYPE ssd [ <!ENTITY xxe SYSTEM "file:///etc/passwd"> ]>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  version="1.0" name="&xxe;"><ssd:System name="s"/></ssd:SystemStructureDescription>
"""


@pytest.mark.parametrize("document", [BILLION_LAUGHS, EXTERNAL_ENTITY,
                                      EXTERNAL_ENTITY.decode().replace('version="1.0"?>',
                                                                       'version="1.0" encoding="UTF-16"?>', 1)
                                      .encode("utf-16")],
                         ids=["billion-laughs", "external-entity", "external-entity-utf16"])
def test_entity_attacks_in_the_ssd_are_refused(tmp_path, document):
    (tmp_path / "SystemStructure.ssd").write_bytes(document)
    started = time.perf_counter()
    (problem,) = refused(tmp_path)
    assert time.perf_counter() - started < 2
    assert problem.file == str(tmp_path / "SystemStructure.ssd")
    assert "DOCTYPE" in problem.message
    assert "root:" not in str(problem)


def test_entity_attacks_in_an_archive_and_in_an_ssv(tmp_path, work):
    _, members = valid_ssp(tmp_path)
    members = [(n, BILLION_LAUGHS if n == "resources/plant.ssv" else d) for n, d in members]
    problem = next(p for p in refused(make_zip(tmp_path / "ssv.ssp", members), work_dir=work) if "DOCTYPE" in p.message)
    assert problem.file == f"{tmp_path / 'ssv.ssp'} (resources/plant.ssv)"
    assert files_below(work) == []


def test_entity_attack_in_an_fmu_model_description(tmp_path):
    fmu = make_zip(tmp_path / "Xxe.fmu", [("modelDescription.xml", fake_model_description(
        "Xxe", doctype='<!DOCTYPE x [ <!ENTITY xxe SYSTEM "file:///etc/passwd"> ]>\n'))])
    with pytest.raises(InputError, match="DOCTYPE") as caught:
        load_model_description(fmu)
    assert str(fmu) in str(caught.value)


def test_parse_xml_refuses_what_lxml_would_otherwise_accept():
    with pytest.raises(InputError, match="DOCTYPE"):
        parse_xml(b'<?xml version="1.0"?><!DOCTYPE a SYSTEM "http://example.com/a.dtd"><a/>', "x.xml")
    with pytest.raises(InputError, match="limit"):
        parse_xml(b"<a>" + b" " * 2000 + b"</a>", "x.xml", Limits(max_xml_size=1000))
    deep = b"<a>" * 100_000 + b"</a>" * 100_000
    with pytest.raises(InputError, match="not well-formed"):
        parse_xml(deep, "deep.xml")
    assert isinstance(parse_xml(b"<a/>", "ok.xml"), etree._Element)


def test_malformed_xml_names_the_line(tmp_path):
    ssd = write_folder(tmp_path)
    text = ssd.read_text()
    line = text[:text.index("</ssd:Elements>")].count("\n") + 1
    ssd.write_text(text.replace("</ssd:Elements>", "</ssd:Element>"))
    (problem,) = refused(tmp_path)
    assert problem.file == str(ssd)
    assert "not well-formed" in problem.message and problem.element == f"XML document (line {line})"


def test_hostile_uris_in_the_ssd(tmp_path, work):
    ssd = write_folder(tmp_path)
    edit_text = ssd.read_text()
    for uri in ("../../etc/passwd", "/etc/passwd", "file:///etc/passwd", "http://example.com/x.fmu",
                "resources/%2e%2e/%2e%2e/x.fmu"):
        ssd.write_text(edit_text.replace('source="resources/Plant.fmu"', f'source="{uri}"'))
        problem = next(p for p in refused(tmp_path) if "ssd:Component 'plant'" in p.element)
        assert uri in problem.message
    ssd.write_text(edit_text.replace('source="resources/plant.ssv"', 'source="../../../../etc/passwd"'))
    problem = next(p for p in refused(tmp_path) if "ParameterBinding" in p.element)
    assert "'..'" in problem.message and "root:" not in str(problem)


def test_oversized_xml_is_refused_without_reading_it_all(tmp_path):
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_bytes(b"<a>" + b" " * (2 * MB) + b"</a>")
    problem = refused(tmp_path, limits=Limits(max_xml_size=MB))[0]
    assert problem.file == str(ssd) and "limit" in problem.message


# -- property tests -----------------------------------------------------------------

NAMESPACES = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
              "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
              "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
              "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
TAGS = ["ssd:System", "ssd:Elements", "ssd:Component", "ssd:Connectors", "ssd:Connector", "ssc:Real",
        "ssc:Integer", "ssc:Enumeration", "ssd:Connections", "ssd:Connection", "ssd:DefaultExperiment",
        "ssd:Annotations", "ssc:Annotation", "osp:Algorithm", "osp:FixedStepAlgorithm", "osp:StepSizeHint",
        "ssd:ParameterBindings", "ssd:ParameterBinding", "ssd:ParameterValues", "ssv:ParameterSet",
        "ssv:Parameters", "ssv:Parameter", "ssv:Real", "ssv:Integer", "ssv:Boolean", "ssd:Units", "ssc:Unit",
        "ssc:BaseUnit", "ssc:LinearTransformation", "ssd:ParameterMapping", "ssd:ElementGeometry", "other"]
ATTRIBUTES = ["name", "version", "kind", "source", "startElement", "startConnector", "endElement", "endConnector",
              "baseStepSize", "value", "unit", "type", "startTime", "stopTime", "prefix", "m", "s", "factor"]
VALUES = st.sampled_from(["", "plant", "ctrl", "u", "y", "k", "1.0", "0.005", "0.02", "-1", "NaN", "INF", "1e400",
                          "input", "output", "parameter", "resources/Plant.fmu", "resources/plant.ssv", "../x",
                          "/etc/passwd", "file:///etc/passwd", "com.opensimulationplatform", "m", "rad",
                          "application/x-ssp-parameter-set", "true"]) | st.text(
    alphabet=st.characters(blacklist_categories=("Cs", "Cc")), max_size=8)


def _element(tag):
    prefix, _, local = tag.partition(":")
    return etree.Element(f"{{{NAMESPACES[prefix]}}}{local}" if local else prefix, nsmap=NAMESPACES)


@st.composite
def trees(draw, depth=0):
    element = _element(draw(st.sampled_from(TAGS)))
    for attribute in draw(st.lists(st.sampled_from(ATTRIBUTES), max_size=4, unique=True)):
        element.set(attribute, draw(VALUES))
    if depth < 4:
        for child in draw(st.lists(trees(depth=depth + 1), max_size=3)):
            element.append(child)
    return element


@st.composite
def ssd_documents(draw):
    root = _element("ssd:SystemStructureDescription")
    if draw(st.booleans()):
        root.set("version", "1.0")
    if draw(st.booleans()):
        root.set("name", draw(VALUES))
    for child in draw(st.lists(trees(), max_size=4)):
        root.append(child)
    return etree.tostring(root)


@pytest.fixture(scope="module")
def playground(tmp_path_factory):
    """An SSP folder with FMUs and parameter files; the tests overwrite its SSD."""
    folder = tmp_path_factory.mktemp("playground")
    ssd = write_folder(folder)
    return folder, ssd.read_bytes()


def _read_or_input_error(path, **kwargs):
    try:
        read_system(path, **kwargs)
    except InputError as error:
        assert error.problems and all("\n" not in str(p) for p in error.problems)


@settings(max_examples=100, deadline=3000, suppress_health_check=[HealthCheck.too_slow])
@given(document=ssd_documents())
def test_random_ssd_structures_give_input_errors_or_systems(playground, document):
    folder, _ = playground
    (folder / "SystemStructure.ssd").write_bytes(document)
    _read_or_input_error(folder)


@settings(max_examples=200, deadline=3000, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_randomly_damaged_ssd_text_gives_input_errors_or_systems(playground, data):
    folder, valid = playground
    text = bytearray(valid)
    for _ in range(data.draw(st.integers(1, 4))):
        start = data.draw(st.integers(0, len(text)))
        end = data.draw(st.integers(start, min(len(text), start + 40)))
        replacement = data.draw(st.sampled_from([b"", b"<", b">", b'"', b"&", b"&amp;", b"<!DOCTYPE x>", b"\x00",
                                                 b"\xff\xfe", b"0.013", b"ssd:", b"/>", text[start:end] * 2])
                                | st.binary(max_size=8))
        text[start:end] = replacement
    (folder / "SystemStructure.ssd").write_bytes(bytes(text))
    _read_or_input_error(folder)


@pytest.mark.filterwarnings("ignore:Duplicate name")
@settings(max_examples=60, deadline=5000, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), mode=st.integers(0, 3))
def test_random_archives_give_input_errors_or_systems(tmp_path_factory, playground, data, mode):
    folder, _ = playground
    valid = {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    names = sorted(valid) + ["../up.txt", "/abs.txt", "a/../../b.txt", "dir/", "x\\..\\y", "ok.txt"]
    contents = [b"", b"<x/>", b"PK\x03\x04garbage", b"\x00" * 1000, *valid.values()]
    entries = data.draw(st.lists(st.tuples(st.sampled_from(names), st.sampled_from(contents)), max_size=6))
    if data.draw(st.booleans()):
        entries = list(valid.items()) + entries  # a valid archive plus extra (often hostile) entries
    root = tmp_path_factory.mktemp("random")
    path = root / "random.ssp"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, content in entries:
            info = zipfile.ZipInfo(name)
            if mode == 1:
                info.external_attr = (stat.S_IFLNK | 0o777) << 16
            archive.writestr(info, content)
    if mode == 2:
        path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])
    _read_or_input_error(path, work_dir=root / "work")
    outside = [p for p in files_below(root) if p != "random.ssp" and p != "work" and not p.startswith("work/")]
    assert outside == []


@settings(max_examples=150, deadline=3000, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_edits_of_valid_ssd_and_ssv_trees_give_input_errors_or_systems(playground, data):
    """Schema-valid-ish mutations reach the semantic checks: change, drop or duplicate elements and attributes."""
    folder, valid = playground
    ssv_path = folder / "resources" / "plant.ssv"
    original_ssv = ssv_path.read_bytes()
    roots = {"ssd": etree.fromstring(valid), "ssv": etree.fromstring(original_ssv)}
    for _ in range(data.draw(st.integers(1, 3))):
        root = roots[data.draw(st.sampled_from(["ssd", "ssv"]))]
        element = data.draw(st.sampled_from([e for e in root.iter() if isinstance(e.tag, str)]))
        operation = data.draw(st.sampled_from(["set", "add", "drop", "duplicate"]))
        parent = element.getparent()
        if operation == "set" and element.attrib:
            element.set(data.draw(st.sampled_from(sorted(element.attrib))), data.draw(VALUES))
        elif operation == "drop" and parent is not None:
            parent.remove(element)
        elif operation == "duplicate" and parent is not None:
            parent.append(etree.fromstring(etree.tostring(element)))
        else:
            element.set(data.draw(st.sampled_from(ATTRIBUTES)), data.draw(VALUES))
    (folder / "SystemStructure.ssd").write_bytes(etree.tostring(roots["ssd"]))
    ssv_path.write_bytes(etree.tostring(roots["ssv"]))
    try:
        _read_or_input_error(folder)
    finally:
        ssv_path.write_bytes(original_ssv)


# -- names and numbers (issue 13): whatever a file says, a system read is one the master can run and record ----------

HOSTILE_NAMES = st.sampled_from(["a.b", "a,b", 'q"q', "<b>x</b>", "two\nlines", "tab\there", " padded ", "", "..",
                                 "../x", "/abs", "größe", "a=b", "$x$", "_", "-", "ctrl", "plant", "y", "u"]) | st.text(
    alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=6)
HOSTILE_NUMBERS = st.sampled_from(["0", "-0", "1", "-1", "1e-300", "1e-12", "1e-9", "0.005", "0.0050000001", "0.013",
                                   "0.02", "1e17", "1e308", "1e400", "-1e400", "NaN", "INF", "-INF", "nan", "0x10",
                                   "1,5", " 1", "1_000", "١", "3.0000000000000004", ""]) | st.floats().map(repr)


def _xml_text(value):
    """``value`` as lxml accepts it in an attribute (XML cannot hold most control characters at all)."""
    return "".join(c for c in value if c in "\t\n\r" or ord(c) >= 0x20)


#: One edit of the playground: (what, which, value); ``which`` picks the component or connector (modulo their
#: number) or the time attribute.
HOSTILE_EDITS = st.one_of(
    st.tuples(st.just("instance"), st.integers(0, 9), HOSTILE_NAMES),
    st.tuples(st.just("connector"), st.integers(0, 99), HOSTILE_NAMES),
    st.tuples(st.just("time"), st.sampled_from(["startTime", "stopTime"]), HOSTILE_NUMBERS),
    st.tuples(st.just("step"), st.none(), HOSTILE_NUMBERS),
    st.tuples(st.just("hint"), st.none(), HOSTILE_NUMBERS),
    st.tuples(st.just("ssv"), st.none(), HOSTILE_NUMBERS))


# Failures hypothesis found, kept as explicit examples (issue 25): a 1e308 s hint over the 0.005 s base step,
# and a 0.02 s hint over a 5e-324 s base step, made validate.py call round(inf) (OverflowError).
@example(edits=[("hint", None, "1e308")])
@example(edits=[("step", None, "5e-324")])
@settings(max_examples=150, deadline=5000, suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(HOSTILE_EDITS, min_size=1, max_size=4))
def test_hostile_names_and_numbers_give_input_errors_or_runnable_systems(playground, edits):
    from orchestrator.model.experiment import time_problems
    from orchestrator.ssp.names import connector_name_problem, instance_name_problem

    folder, valid = playground
    ssv_path = folder / "resources" / "plant.ssv"
    original_ssv = ssv_path.read_bytes()
    ssd, ssv = etree.fromstring(valid), etree.fromstring(original_ssv)
    components = ssd.findall(".//{*}Component")
    for what, which, value in edits:
        if what == "instance":
            component = components[which % len(components)]
            old, new = component.get("name"), _xml_text(value)
            component.set("name", new)
            for connection in ssd.iter("{*}Connection"):  # keep the connections pointing at it
                for end in ("startElement", "endElement"):
                    if connection.get(end) == old:
                        connection.set(end, new)
        elif what == "connector":
            connectors = list(ssd.iter("{*}Connector"))
            connectors[which % len(connectors)].set("name", _xml_text(value))
        elif what == "time":
            ssd.find(".//{*}DefaultExperiment").set(which, value)
        elif what == "step":
            ssd.find(".//{*}FixedStepAlgorithm").set("baseStepSize", value)
        elif what == "hint":
            for hint in ssd.iter("{*}StepSizeHint"):
                hint.set("value", value)
        else:
            for real in ssv.iter("{*}Real"):
                real.set("value", value)
    (folder / "SystemStructure.ssd").write_bytes(etree.tostring(ssd))
    ssv_path.write_bytes(etree.tostring(ssv))
    try:
        try:
            system = read_system(folder)
        except InputError as error:
            assert error.problems and all("\n" not in str(p) for p in error.problems)
            return
        for component in system.components:
            assert instance_name_problem(component.name) == ""
            assert all(connector_name_problem(c.name) == "" for c in component.connectors)
            assert all(v == v and abs(v) != float("inf") for v in component.parameters.values()
                       if isinstance(v, float))
        assert time_problems(system.start_time, system.stop_time, system.base_step, "f", "stop", "step") == []
    finally:
        ssv_path.write_bytes(original_ssv)


def test_an_fmu_that_passed_is_checked_again_once_it_changes(tmp_path, monkeypatch):
    import os
    import zipfile

    from orchestrator import archive

    fmu = tmp_path / "A.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", "<fmiModelDescription/>")
    assert [i.filename for i in archive.check_fmu_archive(fmu)] == ["modelDescription.xml"]

    def refuse(*args):
        raise AssertionError("checked again")

    with monkeypatch.context() as patch:  # unchanged: the pass is remembered
        patch.setattr(archive, "_check_fmu_archive", refuse)
        assert [i.filename for i in archive.check_fmu_archive(fmu)] == ["modelDescription.xml"]
    with zipfile.ZipFile(fmu, "w") as zf:  # changed: no model description any more
        zf.writestr("other.txt", "x")
    stat = fmu.stat()
    os.utime(fmu, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))
    with pytest.raises(InputError, match="modelDescription.xml"):
        archive.check_fmu_archive(fmu)
