"""``python -m orchestrator export``: a system described in Python, checked and written as an ``.ssp``.

A system comes from ``FILE.py[:FUNCTION]``, a user's function that returns a
:class:`~orchestrator.model.system.System` (or something an installed application
turns into one), or from a name an application registers (see
:meth:`~orchestrator.run.application.GenericApplication.named_systems`).
"""

import importlib.util
import inspect
import re
import sys
from pathlib import Path

from ..run.application import installed_applications
from ..errors import InputError, Problem
from ..model.system import System


def _load_user_function(spec, where):
    file_part, colon, function_name = spec.partition(":")
    if not colon:
        file_part, function_name = spec, "system"
    path = Path(file_part)
    if not path.is_file():
        raise InputError.single(where, spec, f"no such Python file '{path}'",
                                "give FILE.py or FILE.py:FUNCTION, or a registered system name")
    module_name = f"orchestrator_user_system_{abs(hash(str(path.resolve())))}"
    loader_spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[module_name] = module
    try:
        loader_spec.loader.exec_module(module)
    except SystemExit as error:  # sys.exit() while being imported: the file is not a system description
        sys.modules.pop(module_name, None)
        raise InputError.single(str(path), "-", f"importing it called sys.exit({error.code!r})",
                                "a system file must define its function, not end the program") from None
    except Exception as error:  # noqa: BLE001 - the user's file: report, don't crash
        sys.modules.pop(module_name, None)
        raise InputError.single(str(path), "-", f"importing it failed: {type(error).__name__}: {error}") from None
    function = getattr(module, function_name, None)
    if not callable(function):
        raise InputError.single(str(path), function_name, "is not a function defined in the file",
                                f"define `def {function_name}(fmu_dir): ...` returning a System, "
                                "or a SystemBuilder, or name another function with FILE.py:FUNCTION")
    return path, function


def named_systems(applications=None):
    """``{name: build(fmu_dir) -> System}`` of every system the installed applications register."""
    systems = {}
    for application in installed_applications() if applications is None else applications:
        systems.update(application.named_systems())
    return systems


def _as_system(result, fmu_dir, applications):
    """A function's result as a System: as it is, ``.build()`` of a builder, or an application's conversion."""
    if hasattr(result, "build") and not isinstance(result, System):
        result = result.build()
    for application in installed_applications() if applications is None else applications:
        if isinstance(result, System):
            break
        result = application.as_system(result, fmu_dir)
    return result


def load_system_description(name, fmu_dir="fmus", applications=None):
    """The :class:`~orchestrator.model.system.System` called ``name`` (see ``python -m orchestrator export --help``).

    ``name`` is a system an installed application registers (``named_systems``),
    or ``FILE.py[:FUNCTION]``: a Python file whose function (default
    ``system``) returns a :class:`~orchestrator.model.system.System`, a
    :class:`~orchestrator.ssp.builder.SystemBuilder` (built here) or an object an
    application turns into a system. The function is called with ``fmu_dir``
    (a :class:`~pathlib.Path`) if it has a parameter of that name, else with no
    arguments.
    """
    fmu_dir = Path(fmu_dir)
    registered = named_systems(applications)
    if name in registered:
        return registered[name](fmu_dir)
    if not (name.endswith(".py") or ".py:" in name):
        known = ", ".join(sorted(registered)) or "(none installed)"
        raise InputError.single("export", name, "is neither a registered system nor a Python file",
                                f"use one of: {known}, or FILE.py[:FUNCTION]")
    path, function = _load_user_function(name, "export")
    try:
        takes_dir = "fmu_dir" in inspect.signature(function).parameters
        result = function(fmu_dir=fmu_dir) if takes_dir else function()
        result = _as_system(result, fmu_dir, applications)
    except InputError:
        raise
    except SystemExit as error:
        raise InputError.single(str(path), function.__name__, f"called sys.exit({error.code!r})",
                                "return the system instead of ending the program") from None
    except Exception as error:  # noqa: BLE001 - the user's code
        raise InputError.single(str(path), function.__name__,
                                f"raised {type(error).__name__}: {error}") from None
    if not isinstance(result, System):
        raise InputError.single(str(path), function.__name__,
                                f"returned {type(result).__name__}, not a System or a SystemBuilder")
    return result


#: What XML 1.0 cannot hold: control characters but tab, newline and carriage return; lone surrogates;
#: U+FFFE and U+FFFF.
XML_ILLEGAL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def xml_text_problems(system):
    """A :class:`Problem` per text of ``system`` the SSD or an .ssv would have to hold but XML cannot."""
    def illegal(text):
        found = XML_ILLEGAL.search(text)
        return None if found is None else f"U+{ord(found.group()):04X}"

    where = f"system '{system.name.encode('unicode_escape').decode('ascii')}'"
    problems = []
    for what, text in (("name", system.name), ("description", system.description or "")):
        character = illegal(str(text))
        if character:
            problems.append(Problem(where, f"system {what}", f"holds {character}, which XML cannot hold",
                                    "remove the character"))
    for component in system.components:
        for name, value in component.parameters.items():
            shown = f"{component.name}.{name}".encode("unicode_escape").decode("ascii")
            for text in (str(name), value if isinstance(value, str) else ""):
                character = illegal(text)
                if character:
                    problems.append(Problem(where, f"parameter {shown}", f"holds {character}, which XML "
                                            "cannot hold (no SSP file can carry it)", "remove the character"))
                    break
    return problems


#: Forms of the archive other tools import: ``omsimulator`` = OpenModelica's OMSimulator and OMEdit.
DIALECTS = ("omsimulator",)


def export_system(system, out, sources=None, dialect=None):
    """Check ``system`` and write it as the ``.ssp`` archive ``out`` (and the sources folder ``sources``).

    ``dialect="omsimulator"`` writes the archive in the form OpenModelica's
    OMSimulator imports (:mod:`orchestrator.ssp.omsimulator`: every component
    at the base step, Strings equal to the FMU defaults left out, other
    String values refused as problems); ``sources`` stay in our own form.

    Returns the archive path. Every problem (missing FMUs, bad connections,
    units, step sizes, algebraic loops) is raised as one :class:`InputError`
    before anything is written; so is a place that cannot be written (a
    folder, a path under a file, a pseudo file system, a read-only or full
    disk), naming the path. The archive is written to a temporary file and
    renamed into place, so ``out`` is never left half written.
    """
    from ..results.folder import is_pseudo_path
    from ..ssp import check_system, unit_definitions_from_fmus, write_sources, write_ssp
    from ..ssp.omsimulator import omsimulator_system, write_omsimulator_ssp

    out = Path(out)
    problems = []
    if out.suffix.lower() != ".ssp":
        problems.append(Problem("--out", str(out), "must end in .ssp"))
    for option, path in (("--out", out), ("--sources", Path(sources) if sources is not None else None)):
        if path is None:
            continue
        if is_pseudo_path(path):
            problems.append(Problem(option, str(path), "is on a pseudo file system (/proc, /dev, /sys), not storage",
                                    "choose a path on a disk"))
        elif option == "--out" and out.is_dir():
            problems.append(Problem(option, str(path), "is a folder", "give the path of the .ssp file to write"))
        elif any(parent.exists() and not parent.is_dir() for parent in path.parents):
            problems.append(Problem(option, str(path), "lies under a file, not a folder", "choose another path"))
    if dialect is not None and dialect not in DIALECTS:
        problems.append(Problem("--dialect", str(dialect), "is not a known dialect", f"use one of: {', '.join(DIALECTS)}"))
    problems += xml_text_problems(system)
    if problems:
        raise InputError(problems)
    descriptions = {}
    check_system(system, descriptions=descriptions)
    if dialect == "omsimulator":  # refuses what OMSimulator would not apply, before anything is written
        written, _, _ = omsimulator_system(system, descriptions)
    units = unit_definitions_from_fmus(system)
    try:
        if sources is not None:
            write_sources(system, sources, units)
        if dialect == "omsimulator":
            return write_omsimulator_ssp(written, out, units=units)
        return write_ssp(system, out, units=units)
    except OSError as error:
        from .command_line import os_reason

        # Named by the path the user gave: the archive's temporary file beside it is no name of theirs.
        option = "--sources" if sources is not None and str(sources) in str(error.filename or "") else "--out"
        raise InputError([Problem(option, str(sources if option == "--sources" else out),
                                  f"cannot be written: {os_reason(error)}",
                                  "choose a path you can write to")]) from None
