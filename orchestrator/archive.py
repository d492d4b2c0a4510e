"""Safe handling of untrusted input files: zip archives (SSPs, FMUs) and XML.

An SSP and the FMUs in it are zip archives from wherever the user got them, and
the SSD, SSV and ``modelDescription.xml`` inside are XML. Nothing here trusts
them.

Zip archives (:func:`inspect_archive`, :func:`extract_archive`,
:func:`check_fmu_archive`, :func:`read_member`) are refused, with one
:class:`~orchestrator.errors.Problem` per offending entry, when

* the file is not a zip archive at all (checked by its first bytes, not by its
  name), or the zip structure is damaged;
* an entry name is absolute (``/x``, ``C:x``), contains ``..``, a backslash
  or a NUL (zip slip), or two entries would land on the same path;
* an entry is a symbolic link or another special file (the Unix mode in the
  high 16 bits of ``external_attr``);
* an entry is encrypted, or compressed with a method other than *stored* or
  *deflate* (bzip2 and lzma decompress without an output bound);
* there are more entries than :attr:`Limits.max_entries`;
* an entry's uncompressed size exceeds :attr:`Limits.max_entry_size`, the sum
  exceeds :attr:`Limits.max_total_size`, or an entry larger than
  :attr:`Limits.ratio_floor` expands more than :attr:`Limits.max_ratio` times
  (zip bombs).

The sizes are checked twice: from the central directory before anything is
written, and again while decompressing, by counting the bytes actually
produced -- a header that lies about the size cannot get more than the limit
(nor more than the header announced) onto the disk. Extraction writes only
below the given, empty work folder, never follows or creates links, and
removes what it wrote if it fails.

XML (:func:`parse_xml`) is parsed with lxml with entity resolution, DTD
loading and network access switched off and libxml2's default size and depth
limits on. Documents with a ``DOCTYPE`` (and so with entity declarations: the
billion-laughs and external-entity attacks) are refused outright; SSP and FMI
files never need one.
"""

import os
import shutil
import stat
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import List

from lxml import etree

from .errors import InputError, Problem

MB = 1024 * 1024


@dataclass(frozen=True)
class Limits:
    """Limits applied to untrusted archives and XML files.

    Attributes
    ----------
    max_entries : int
        Most entries an archive may have.
    max_entry_size : int
        Largest uncompressed size of one entry [bytes].
    max_total_size : int
        Largest uncompressed size of all entries together [bytes].
    max_ratio : float
        Largest uncompressed/compressed size ratio of one entry ...
    ratio_floor : int
        ... checked only for entries larger than this [bytes] (small text
        files legitimately compress very well).
    max_xml_size : int
        Largest XML document (SSD, SSV, modelDescription.xml) read [bytes].
    """

    max_entries: int = 10_000
    max_entry_size: int = 200 * MB
    max_total_size: int = 1024 * MB
    max_ratio: float = 100.0
    ratio_floor: int = 1 * MB
    max_xml_size: int = 16 * MB


DEFAULT_LIMITS = Limits()

_CHUNK = 64 * 1024
_ALLOWED_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflate"}
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")  # a local file header, or an empty archive


def _display(path, display):
    return display if display is not None else str(path)


def _entry(info):
    return f"zip entry {info.orig_filename!r}"


def entry_name_problem(name):
    """Why the archive member ``name`` is unsafe to extract, or ``None``."""
    if not name:
        return "has an empty name"
    if "\x00" in name:
        return "has a NUL character in its name"
    if "\\" in name:
        return "has a backslash in its name (a Windows path separator that can escape the folder)"
    if name.startswith("/"):
        return "has an absolute path"
    if len(name) >= 2 and name[1] == ":" and name[0].isalpha():
        return "has a drive-letter path"
    if ".." in PurePosixPath(name).parts:
        return "has '..' in its path (it would be written outside the extraction folder)"
    return None


def _file_type_problem(info):
    mode = info.external_attr >> 16
    kind = stat.S_IFMT(mode)
    if kind == stat.S_IFLNK:
        return "is a symbolic link"
    if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
        return "is a special file (device, FIFO or socket)"
    return None


def _open_zip(path, display):
    """A :class:`zipfile.ZipFile` for ``path``, or an :class:`InputError`."""
    shown = _display(path, display)
    path = Path(path)
    if not path.is_file():
        what = "is not a file" if path.exists() else "does not exist"
        raise InputError.single(shown, "file", what, "check the path")
    try:
        with open(path, "rb") as handle:
            magic = handle.read(4)
    except OSError as error:
        raise InputError.single(shown, "file", f"cannot be read: {error.strerror or error}", "check the permissions")
    if magic not in _ZIP_MAGIC:
        raise InputError.single(shown, "file", "is not a zip archive (SSP and FMU files are zip archives)",
                                "rebuild it, e.g. with `python -m orchestrator build-ssp` or `make fmus`")
    try:
        return zipfile.ZipFile(path)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, ValueError, OSError, EOFError) as error:
        raise InputError.single(shown, "file", f"is a damaged zip archive ({error})", "rebuild or re-download it")


def _header_problems(archive, shown, limits):
    problems = []
    infos = archive.infolist()
    if len(infos) > limits.max_entries:
        return [Problem(shown, "zip directory",
                        f"has {len(infos)} entries, more than the limit of {limits.max_entries}",
                        "this is not an SSP/FMU of this project")]
    seen = {}
    files = set()
    total = 0
    for info in infos:
        element = _entry(info)
        reasons = []
        reason = entry_name_problem(info.orig_filename) or entry_name_problem(info.filename)
        if reason:
            reasons.append(reason)
        if info.is_dir() and info.file_size:
            reasons.append("is a folder entry with content")
        reason = _file_type_problem(info)
        if reason:
            reasons.append(reason)
        if info.flag_bits & 0x1:
            reasons.append("is encrypted")
        if info.compress_type not in _ALLOWED_METHODS:
            reasons.append(f"uses compression method {info.compress_type} (only stored and deflate are accepted)")
        if info.file_size > limits.max_entry_size:
            reasons.append(f"would expand to {info.file_size} bytes, more than the limit of {limits.max_entry_size}")
        elif (info.file_size > limits.ratio_floor
              and info.file_size > limits.max_ratio * max(info.compress_size, 1)):
            reasons.append(f"would expand {info.file_size / max(info.compress_size, 1):.0f} times "
                           f"(limit {limits.max_ratio:g}): a zip bomb")
        key = info.filename.rstrip("/")
        if key in seen:
            reasons.append(f"has the same path as entry '{seen[key]}'")
        seen.setdefault(key, info.filename)
        if not info.is_dir():
            files.add(key)
        total += info.file_size
        for reason in reasons:
            problems.append(Problem(shown, element, reason, "the archive is refused; rebuild it from trusted sources"))
    for name in seen:
        for parent in PurePosixPath(name).parents:
            if str(parent) in files:
                problems.append(Problem(shown, f"zip entry '{seen[name]}'",
                                        f"lies below '{parent}', which is a file entry",
                                        "the archive is refused; rebuild it from trusted sources"))
                break
    if total > limits.max_total_size:
        problems.append(Problem(shown, "zip directory",
                                f"entries would expand to {total} bytes in all, more than the limit of "
                                f"{limits.max_total_size}", "this is not an SSP/FMU of this project"))
    return problems


def inspect_archive(path, display=None, limits=DEFAULT_LIMITS) -> List[zipfile.ZipInfo]:
    """Check a zip archive's directory; its entries, or an :class:`InputError` listing every problem.

    ``display`` is how ``path`` is named in problems (default: ``str(path)``).
    """
    shown = _display(path, display)
    with _open_zip(path, display) as archive:
        problems = _header_problems(archive, shown, limits)
        if problems:
            raise InputError(problems)
        return archive.infolist()


class _Budget:
    """Counts the bytes actually decompressed against the limits."""

    def __init__(self, shown, limits):
        self.shown = shown
        self.limits = limits
        self.total = 0

    def stream(self, archive, info):
        """Yield the decompressed chunks of ``info``, enforcing the limits."""
        produced = 0
        element = _entry(info)
        try:
            with archive.open(info) as source:
                while True:
                    chunk = source.read(_CHUNK)
                    if not chunk:
                        break
                    produced += len(chunk)
                    self.total += len(chunk)
                    if produced > info.file_size:
                        raise InputError.single(self.shown, element,
                                                f"expands beyond the {info.file_size} bytes its header announces",
                                                "the archive is refused; rebuild it from trusted sources")
                    if produced > self.limits.max_entry_size:
                        raise InputError.single(self.shown, element,
                                                f"expands beyond the limit of {self.limits.max_entry_size} bytes",
                                                "the archive is refused; rebuild it from trusted sources")
                    if self.total > self.limits.max_total_size:
                        raise InputError.single(self.shown, element,
                                                f"the entries expand beyond the limit of "
                                                f"{self.limits.max_total_size} bytes in all",
                                                "the archive is refused; rebuild it from trusted sources")
                    yield chunk
        except InputError:
            raise
        except (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, NotImplementedError, ValueError, OSError,
                EOFError, RuntimeError) as error:
            raise InputError.single(self.shown, element, f"cannot be decompressed ({error})",
                                    "the archive is damaged; rebuild or re-download it")
        if produced != info.file_size:
            raise InputError.single(self.shown, element,
                                    f"expands to {produced} bytes, not the {info.file_size} its header announces",
                                    "the archive is damaged; rebuild or re-download it")


def extract_archive(path, dest, display=None, limits=DEFAULT_LIMITS) -> Path:
    """Extract the zip archive ``path`` into the folder ``dest`` and return ``dest``.

    ``dest`` must not exist or be empty. Every check of :func:`inspect_archive`
    applies, and the sizes are enforced again while writing. On any problem
    the partly extracted files are removed and an :class:`InputError` raised.
    """
    shown = _display(path, display)
    dest = Path(dest)
    if dest.exists() and (not dest.is_dir() or any(dest.iterdir())):
        raise InputError.single(str(dest), "work folder", "exists and is not an empty folder",
                                "extract into a new or empty folder")
    created = not dest.exists()
    with _open_zip(path, display) as archive:
        problems = _header_problems(archive, shown, limits)
        if problems:
            raise InputError(problems)
        dest.mkdir(parents=True, exist_ok=True)
        root = dest.resolve()
        budget = _Budget(shown, limits)
        try:
            for info in archive.infolist():
                _write_entry(archive, info, root, budget)
        except BaseException:
            _remove_partial_extraction(dest, created)
            raise
    return dest


def _write_entry(archive, info, root, budget):
    """Write the entry ``info`` of ``archive`` below the work folder ``root`` (resolved), counted by ``budget``.

    Checks again where it lands, although the header check refused every name that could escape: no ``..``
    part, nothing outside ``root``, no folder reached through a link, no existing file or link overwritten
    or followed (``O_CREAT | O_EXCL``).
    """
    parts = PurePosixPath(info.filename).parts
    if not parts:
        return
    target = root.joinpath(*parts)
    if ".." in parts or root not in target.parents:
        raise InputError.single(budget.shown, _entry(info), "would be written outside the work folder",
                                "the archive is refused")
    if info.is_dir():
        target.mkdir(parents=True, exist_ok=True)
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.parent.resolve() != target.parent:
        raise InputError.single(budget.shown, _entry(info), "would be written through a link",
                                "the archive is refused")
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_BINARY", 0)
    try:
        descriptor = os.open(target, flags, 0o644)
    except FileExistsError:
        raise InputError.single(budget.shown, _entry(info), "clashes with another entry of the archive",
                                "the archive is refused")
    with os.fdopen(descriptor, "wb") as out:
        for chunk in budget.stream(archive, info):
            out.write(chunk)


def _remove_partial_extraction(dest, created):
    """Remove what a failed extraction wrote: the folder ``dest`` if it ``created`` it, else everything in it.

    What cannot be removed is left, so that the error that stopped the extraction is the one reported.
    """
    if created:
        shutil.rmtree(dest, ignore_errors=True)
        return
    for child in dest.iterdir():
        _remove_quietly(child)


def _remove_quietly(path):
    """Remove a file, a link (never what it points to) or a folder tree; nothing if it is already gone."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def read_member(path, name, display=None, limits=DEFAULT_LIMITS, max_size=None) -> bytes:
    """The bytes of the archive member ``name`` (no extraction), with all checks.

    ``max_size`` (default :attr:`Limits.max_xml_size`) bounds the member size.
    """
    shown = _display(path, display)
    max_size = limits.max_xml_size if max_size is None else max_size
    with _open_zip(path, display) as archive:
        problems = _header_problems(archive, shown, limits)
        if problems:
            raise InputError(problems)
        try:
            info = archive.getinfo(name)
        except KeyError:
            raise InputError.single(shown, f"zip entry '{name}'", "is missing",
                                    "the archive is not a valid FMU/SSP; rebuild it")
        if info.file_size > max_size:
            raise InputError.single(shown, _entry(info),
                                    f"is {info.file_size} bytes, more than the limit of {max_size}",
                                    "this is not a file of this project")
        # the budget refuses more bytes than the header announced, so no more than max_size reach memory
        return b"".join(_Budget(shown, limits).stream(archive, info))


def file_identity(path):
    """``(real path, size, mtime in ns)`` of a file: what says, within a process, that it is still the same file."""
    status = os.stat(path)
    return os.path.realpath(path), status.st_size, status.st_mtime_ns


#: Archives :func:`check_fmu_archive` passed in this process: ``(file_identity, limits) -> entries``.
_PASSED = {}


def check_fmu_archive(path, display=None, limits=DEFAULT_LIMITS) -> List[zipfile.ZipInfo]:
    """Check an FMU before anything (fmpy) extracts it; its entries, or an :class:`InputError`.

    Applies every zip check of :func:`inspect_archive`, requires a
    ``modelDescription.xml``, and decompresses every entry once without writing
    it, counting the bytes, so that a header that lies about sizes is caught
    too. An archive that passed is not checked again in the same process while
    its path, size and modification time stay the same (a system is checked
    when it is read and again when it is run). To be safe against an FMU that
    changes between this check and its use, extract it with
    :func:`extract_archive` and give fmpy the folder.
    """
    try:
        key = (file_identity(path), limits)
    except OSError:
        key = None
    if key in _PASSED:
        return list(_PASSED[key])
    entries = _check_fmu_archive(path, display, limits)
    if key is not None:
        _PASSED[key] = tuple(entries)
    return entries


def _check_fmu_archive(path, display, limits):
    shown = _display(path, display)
    with _open_zip(path, display) as archive:
        problems = _header_problems(archive, shown, limits)
        if problems:
            raise InputError(problems)
        names = {info.filename for info in archive.infolist()}
        if "modelDescription.xml" not in names:
            raise InputError.single(shown, "zip entry 'modelDescription.xml'", "is missing: this is not an FMU",
                                    "rebuild it, e.g. with `make fmus`")
        budget = _Budget(shown, limits)
        for info in archive.infolist():
            if not info.is_dir():
                for _ in budget.stream(archive, info):
                    pass
        return archive.infolist()


# -- XML ------------------------------------------------------------------------

class _NothingExternal(etree.Resolver):
    """Resolves every external DTD or entity the parser asks for to nothing: none is read from a file or the network.

    ``load_dtd=False`` alone does not keep libxml2 (before 2.15) from loading a document's external DTD subset:
    lxml's ``collect_ids=False`` sets libxml2's ``loadsubset`` to skip the IDs, which loads the subset too.
    """

    def resolve(self, url, public_id, context):
        return self.resolve_string("", context)


def _parser():
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False,
                             huge_tree=False, remove_blank_text=False, collect_ids=False)
    parser.resolvers.add(_NothingExternal())
    return parser


def parse_xml(data: bytes, display: str, limits=DEFAULT_LIMITS, what="XML document") -> etree._Element:
    """Parse untrusted XML ``data``; its root element, or an :class:`InputError`.

    Refuses documents larger than :attr:`Limits.max_xml_size`, documents with a
    ``DOCTYPE`` or entity declarations, and malformed XML (naming the line).
    """
    if len(data) > limits.max_xml_size:
        raise InputError.single(display, what, f"is {len(data)} bytes, more than the limit of {limits.max_xml_size}",
                                "this is not a file of this project")
    if any(marker.encode(encoding) in data for marker in ("<!DOCTYPE", "<!ENTITY")
           for encoding in ("utf-8", "utf-16-le", "utf-16-be", "utf-32-le", "utf-32-be")):
        raise _declaration_refused(display, what, "has a DOCTYPE or entity declaration")
    return _parse_untrusted(data, display, what)


def _declaration_refused(display, where, reason):
    return InputError.single(display, where, reason,
                             "SSP and FMI files never need a DOCTYPE; remove it (entity declarations are refused "
                             "for safety)")


def _parse_untrusted(data, display, what):
    """The root element of ``data`` parsed by :func:`_parser`, or an :class:`InputError`.

    Refuses malformed XML (naming the line), then, behind the byte search of :func:`parse_xml`, an entity
    reference (naming its line) and a DOCTYPE found in the parsed document.
    """
    try:
        root = etree.fromstring(data, _parser())
    except etree.XMLSyntaxError as error:
        line = getattr(error, "lineno", None)
        where = f"{what} (line {line})" if line else what
        raise InputError.single(display, where, f"is not well-formed XML: {error.msg}",
                                "fix the XML syntax")
    except (ValueError, TypeError, UnicodeError) as error:
        raise InputError.single(display, what, f"cannot be parsed as XML: {error}", "fix the XML syntax")
    for node in root.iter(etree.Entity):
        raise _declaration_refused(display, f"{what} (line {node.sourceline})",
                                   f"uses the entity reference {node.text}")
    docinfo = root.getroottree().docinfo
    if docinfo.doctype or docinfo.internalDTD is not None or docinfo.externalDTD is not None:
        raise _declaration_refused(display, what, "has a DOCTYPE or entity declaration")
    return root


def read_file_bounded(path, display=None, limits=DEFAULT_LIMITS) -> bytes:
    """The bytes of a plain (XML) file, refusing files larger than :attr:`Limits.max_xml_size`."""
    shown = _display(path, display)
    path = Path(path)
    try:
        if not path.is_file():
            what = "is not a file" if path.exists() else "does not exist"
            raise InputError.single(shown, "file", what, "check the path")
        size = path.stat().st_size
        if size > limits.max_xml_size:
            raise InputError.single(shown, "file", f"is {size} bytes, more than the limit of {limits.max_xml_size}",
                                    "this is not a file of this project")
        with open(path, "rb") as handle:
            data = handle.read(limits.max_xml_size + 1)
    except OSError as error:
        raise InputError.single(shown, "file", f"cannot be read: {error.strerror or error}", "check the permissions")
    if len(data) > limits.max_xml_size:
        raise InputError.single(shown, "file", f"is larger than the limit of {limits.max_xml_size} bytes",
                                "this is not a file of this project")
    return data


def parse_xml_file(path, display=None, limits=DEFAULT_LIMITS, what="XML document") -> etree._Element:
    """:func:`parse_xml` of a plain file."""
    return parse_xml(read_file_bounded(path, display, limits), _display(path, display), limits, what)

