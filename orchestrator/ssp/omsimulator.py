"""An SSP in the form OpenModelica's OMSimulator imports: the ``omsimulator`` dialect.

OMSimulator (checked with v3.0.0-114, commit acb56d9d; docs/INTEROP.md
section 3) imports an SSD under rules of its own, stricter than SSP 1.0:

* the root system is created only if the **first** ``ssc:Annotation`` of
  ``ssd:System/ssd:Annotations`` is of type ``org.openmodelica`` and holds
  ``oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster`` with
  ``description="oms-ma"`` and a ``stepSize`` (without it: ``[NewSystem]
  internal error`` and an abort; without ``stepSize``: a run that never ends);
* an ``ssd:Component`` may hold only ``ssd:Connectors``,
  ``ssd:ElementGeometry`` and ``ssd:ParameterBindings``: any
  ``ssd:Annotations`` there (where libcosim reads ``osp:StepSizeHint``) aborts
  the import, in every position;
* ``ssc:String`` connectors and ``ssv:String`` values are not applied (the
  command line logs an error and goes on, the Python API drops them silently).

:func:`omsimulator_dialect` writes an ``.ssp`` archive that obeys those rules
and stays valid SSP 1.0 (FMPy's ``read_ssd(validate=True)`` reads it, libcosim
runs it, our master runs it):

* the ``org.openmodelica`` annotation, with ``stepSize`` = the base step, is
  the first ``ssc:Annotation`` of the system's ``ssd:Annotations`` (the last
  child of ``ssd:System``, where the schema puts it);
* no component has ``ssd:Annotations``, so **every component steps at the
  base step**, in OMSimulator and in every other tool that runs this archive
  (OMSimulator has no per-component step at all: one ``FixedStepMaster`` step
  for the whole system). :attr:`OmsimulatorArchive.base_step_instances` names
  the components whose step-size hint was dropped; compare OMSimulator's
  results with our master run at a single rate, not with the ICD's rates;
* String parameters whose value equals the FMU's default start value are left
  out (they change nothing, and OMSimulator would only log errors about
  them), and so are String connectors that no connection uses. A String value
  that differs from the FMU's default, and a connection of String
  connectors, are refused (:class:`~orchestrator.errors.InputError`, one line
  each): OMSimulator would silently run with the default, i.e. another
  system. Such a value has to be set after ``instantiate()`` in OMSimulator's
  Python API, and the problem line says how.

Everything else (connectors, units, Real/Integer/Boolean parameter sets, the
``ssd:DefaultExperiment``, the FMUs) is written by :mod:`.writer` exactly as
in our own archives. The input is read with the project's hardened reader
(:func:`~orchestrator.ssp.reader.read_system`) and checked with
:func:`~orchestrator.ssp.validate.check_system` first.

Run as ``python -m orchestrator.ssp.omsimulator SYSTEM.ssp --out OUT.ssp``.
"""

import argparse
import io
import os
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Dict, Mapping, Optional, Tuple, Union

from lxml import etree

from ..errors import InputError, Problem
from ..model.system import System
from ..archive import DEFAULT_LIMITS
from .reader import read_system
from .validate import NS, SSD_NAME, check_system, schema, source_info
from .writer import ssd_bytes, ssp_bytes, unit_definitions_from_fmus, write_if_changed

#: The namespace OMSimulator writes for its annotations; its importer compares the ``oms:`` prefix literally.
OMS_NS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
#: The ``ssc:Annotation`` type OMSimulator reads.
OPENMODELICA_ANNOTATION = "org.openmodelica"
#: The fixed-step master OMSimulator's importer accepts (``description`` is compared literally).
FIXED_STEP_MASTER = "oms-ma"

_DECLARATION = b'<?xml version="1.0" encoding="UTF-8"?>\n'


def _q(prefix, name):
    return f"{{{OMS_NS if prefix == 'oms' else NS[prefix]}}}{name}"


@dataclass(frozen=True)
class OmsimulatorArchive:
    """What :func:`omsimulator_dialect` wrote, and what it changed on the way.

    Attributes
    ----------
    path : Path
        The archive written.
    system : System
        The system as written: no step-size hints, the String parameters and
        connectors left out.
    base_step_instances : dict
        Instance -> the step-size hint [s] it had; it steps at the base step
        in this archive.
    left_out : tuple of str
        ``instance.name`` of the String parameters (equal to the FMU's
        default) and String connectors left out.
    """

    path: Path
    system: System
    base_step_instances: Dict[str, float]
    left_out: Tuple[str, ...]

    def notes(self):
        """One line per change, for a user to read."""
        lines = [f"{name} steps at the base step {self.system.base_step!r} s instead of {step!r} s "
                 "(OMSimulator has one step for the whole system)"
                 for name, step in self.base_step_instances.items()]
        if self.left_out:
            lines.append("left out (Strings OMSimulator does not apply; each equals the FMU's default): "
                         + ", ".join(self.left_out))
        return lines


def openmodelica_annotation(step) -> etree._Element:
    """The ``ssc:Annotation`` of type ``org.openmodelica`` that makes OMSimulator build a fixed-step system.

    ``step`` [s] becomes ``oms:FixedStepMaster@stepSize``: OMSimulator takes
    its one communication step from there (its command line's ``--stepSize``
    applies to single FMUs only).
    """
    annotation = etree.Element(_q("ssc", "Annotation"), type=OPENMODELICA_ANNOTATION)
    annotations = etree.SubElement(annotation, _q("oms", "Annotations"))
    information = etree.SubElement(annotations, _q("oms", "SimulationInformation"))
    etree.SubElement(information, _q("oms", "FixedStepMaster"), description=FIXED_STEP_MASTER,
                     stepSize=repr(float(step)))
    return annotation


# -- the system -----------------------------------------------------------------

def _where(system, component, name):
    info = source_info(system)
    if info is not None:
        return info.parameter_files.get((component.name, name), info.ssd)
    return f"system '{system.name}'"


def omsimulator_system(system, descriptions: Optional[Mapping] = None):
    """``system`` as OMSimulator can run it: ``(copy, base_step_instances, left_out)``.

    The copy has no step-size hints and none of the String parameters and
    connectors OMSimulator cannot apply (see the module docstring).
    ``descriptions`` maps instance names to fmpy model descriptions (as
    :func:`~orchestrator.ssp.validate.check_system` fills them); the FMUs'
    default start values come from there.

    Raises
    ------
    InputError
        One problem per String parameter whose value differs from the FMU's
        default, and per connection of String connectors.
    """
    descriptions = descriptions or {}
    problems, components, left_out, stepped = [], [], [], {}
    string_connectors = {(c.name, k.name) for c in system.components for k in c.connectors if k.type == "String"}
    for connection in system.connections:
        if (connection.start_element, connection.start_connector) in string_connectors:
            problems.append(Problem(f"system '{system.name}'", f"connection {connection.source} -> {connection.target}",
                                    "connects String connectors, which OMSimulator cannot import (it would run "
                                    "without this connection)",
                                    "use an Integer or Real signal between the FMUs, or run the system in "
                                    "another master"))
    connected = {(c.start_element, c.start_connector) for c in system.connections}
    connected |= {(c.end_element, c.end_connector) for c in system.connections}
    for component in system.components:
        description = descriptions.get(component.name)
        defaults = {v.name: v.start for v in description.modelVariables} if description is not None else {}
        parameters = {}
        for name, value in component.parameters.items():
            if not isinstance(value, str):
                parameters[name] = value
            elif name in defaults and defaults[name] == value:
                left_out.append(f"{component.name}.{name}")
            else:
                default = repr(defaults[name]) if defaults.get(name) is not None else "(unknown)"
                problems.append(Problem(
                    _where(system, component, name), f"{component.name}.{name}",
                    f"the String value {value!r} differs from the FMU's default {default}, and OMSimulator does "
                    "not apply String parameters from an SSP (it would run with the default)",
                    f"for OMSimulator, bind it at its default {default} and set it after instantiate() in "
                    f"OMSimulator's Python API: inst.setValue(CRef({system.name!r}, {component.name!r}, "
                    f"{name!r}), {value!r})"))
        connectors = []
        for connector in component.connectors:
            if connector.type == "String" and (component.name, connector.name) not in connected:
                if f"{component.name}.{connector.name}" not in left_out:
                    left_out.append(f"{component.name}.{connector.name}")
            else:
                connectors.append(connector)
        if component.step_size is not None:
            stepped[component.name] = component.step_size
        components.append(replace(component, step_size=None, parameters=parameters, connectors=connectors))
    if problems:
        raise InputError(problems)
    copy = replace(system, components=components, connections=list(system.connections))
    return copy, stepped, tuple(left_out)


# -- the files ------------------------------------------------------------------

def with_openmodelica_annotation(ssd: bytes, step) -> bytes:
    """An SSD (bytes, as :func:`~orchestrator.ssp.writer.ssd_bytes` writes it) with the system annotation first.

    An ``org.openmodelica`` annotation already in ``ssd:System/ssd:Annotations``
    is replaced; other tools' annotations stay, after it. ``oms`` is declared
    on the root element with the other prefixes. The result is checked
    against the SSP 1.0 schema.
    """
    parser = etree.XMLParser(remove_blank_text=True, resolve_entities=False, no_network=True)
    old = etree.fromstring(ssd, parser)
    root = etree.Element(old.tag, attrib=dict(old.attrib), nsmap={**old.nsmap, "oms": OMS_NS})
    root.extend(list(old))
    system_element = root.find("ssd:System", NS)
    annotations = system_element.find("ssd:Annotations", NS)
    if annotations is None:
        annotations = etree.SubElement(system_element, _q("ssd", "Annotations"))
    for existing in annotations.findall("ssc:Annotation", NS):
        if existing.get("type") == OPENMODELICA_ANNOTATION:
            annotations.remove(existing)
    annotations.insert(0, openmodelica_annotation(step))
    data = _DECLARATION + etree.tostring(root, pretty_print=True, encoding="UTF-8", xml_declaration=False)
    check = schema("SystemStructureDescription.xsd")
    if not check.validate(etree.fromstring(data).getroottree()):  # our own bytes: a failure here is a bug
        raise AssertionError(f"the OMSimulator SSD violates the SSP schema: {check.error_log}")
    return data


def omsimulator_ssd_bytes(system, units=None) -> bytes:
    """The ``SystemStructure.ssd`` of an :func:`omsimulator_system` copy, with the system annotation first."""
    return with_openmodelica_annotation(ssd_bytes(system, units), system.base_step)


def omsimulator_ssp_bytes(system, units=None) -> bytes:
    """The ``.ssp`` archive of an :func:`omsimulator_system` copy: our archive with its SSD replaced.

    Members, their order, timestamps and compression are those of
    :func:`~orchestrator.ssp.writer.ssp_bytes`, so the output is deterministic.
    """
    if units is None:
        units = unit_definitions_from_fmus(system)
    ssd = omsimulator_ssd_bytes(system, units)
    buffer = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(ssp_bytes(system, units=units))) as ours, zipfile.ZipFile(buffer, "w") as out:
        for member in ours.infolist():
            info = zipfile.ZipInfo(member.filename, date_time=member.date_time)
            info.create_system, info.external_attr = member.create_system, member.external_attr
            info.compress_type = member.compress_type
            data = ssd if member.filename == SSD_NAME else ours.read(member)
            out.writestr(info, data, compresslevel=9 if member.compress_type == zipfile.ZIP_DEFLATED else None)
    return buffer.getvalue()


def write_omsimulator_ssp(system, path, units=None) -> Path:
    """Write :func:`omsimulator_ssp_bytes` to ``path`` through a temporary file (never half written)."""
    return write_if_changed(path, omsimulator_ssp_bytes(system, units))


def omsimulator_dialect(source: Union[System, str, os.PathLike], out, *, limits=DEFAULT_LIMITS) -> OmsimulatorArchive:
    """Write ``source`` as an ``.ssp`` archive that OMSimulator imports, and that FMPy and libcosim still read.

    Parameters
    ----------
    source : System or path
        A :class:`~orchestrator.model.system.System`, or an ``.ssp`` archive, SSP
        folder or ``.ssd`` file (read with
        :func:`~orchestrator.ssp.reader.read_system`).
    out : path
        The archive to write.
    limits : Limits
        Archive and XML limits for reading ``source``.

    Returns
    -------
    OmsimulatorArchive
        The path, the system as written and what was changed (see the module
        docstring: every component at the base step; Strings left out).

    Raises
    ------
    InputError
        ``source`` is not a valid system, or holds a String value OMSimulator
        would not apply (one problem each). Nothing is written then.
    """
    work = None
    try:
        if isinstance(source, System):
            system = source
        else:
            work = Path(tempfile.mkdtemp(prefix="orchestrator_oms_"))
            system = read_system(source, work_dir=work, limits=limits, validate=False)
        descriptions = {}
        check_system(system, limits, descriptions)
        copy, stepped, left_out = omsimulator_system(system, descriptions)
        path = write_omsimulator_ssp(copy, out)
        return OmsimulatorArchive(path, copy, stepped, left_out)
    finally:
        if work is not None:
            shutil.rmtree(work, ignore_errors=True)


def main(argv=None):
    """``python -m orchestrator.ssp.omsimulator SYSTEM --out OUT.ssp``: exit 0 written, 2 bad input."""
    parser = argparse.ArgumentParser(prog="python -m orchestrator.ssp.omsimulator",
                                     description="Write an SSP in the form OpenModelica's OMSimulator imports "
                                                 "(every component at the base step; see docs/INTEROP.md).")
    parser.add_argument("system", help="an .ssp archive, an SSP folder or an .ssd file")
    parser.add_argument("--out", required=True, metavar="FILE.ssp", help="the archive to write")
    args = parser.parse_args(argv)
    try:
        if Path(args.out).suffix.lower() != ".ssp":
            raise InputError.single("--out", args.out, "must end in .ssp")
        written = omsimulator_dialect(args.system, args.out)
    except InputError as error:
        for line in error.lines():
            print(line, file=sys.stderr)
        return 2
    print(f"wrote {written.path} (system '{written.system.name}', for OMSimulator)")
    for line in written.notes():
        print(f"  {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
