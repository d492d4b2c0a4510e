"""Write a :class:`~orchestrator.model.system.System` as SSP 1.0 files.

Layout (the same SSD text in both, so an unpacked archive equals the sources
plus the FMUs)::

    ssp/<name>/SystemStructure.ssd          human-readable sources (in git)
    ssp/<name>/resources/<instance>.ssv     one parameter set per component with parameters
    ssp/<name>.ssp                          the archive (built, not in git):
        SystemStructure.ssd
        resources/<Fmu>.fmu                 each FMU once (at the component's source)
        resources/<instance>.ssv

The SSD declares every component's connectors (``ssc:Real`` with ``unit``),
the units they use in ``ssd:Units`` (``ssc:BaseUnit`` exponents copied from
the FMUs' ``UnitDefinitions``), the parameter bindings
(``<ssd:ParameterBinding source="resources/<instance>.ssv"/>``: a path relative
to the SSD, which is how fmpy -- a zip member name -- and libcosim -- relative
to the SSD's folder -- both resolve it), the connections, a
``ssd:DefaultExperiment`` with ``startTime``/``stopTime`` and the ICD's
step-size annotations in the form libcosim reads::

    <ssd:DefaultExperiment startTime="0.0" stopTime="25.0">
      <ssd:Annotations>
        <ssc:Annotation type="com.opensimulationplatform">
          <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.005"/></osp:Algorithm>
        </ssc:Annotation>
      </ssd:Annotations>
    </ssd:DefaultExperiment>
    ... <ssd:Component name="slow" ...>
          ...
          <ssd:Annotations>
            <ssc:Annotation type="com.opensimulationplatform"><osp:StepSizeHint value="0.02"/></ssc:Annotation>
          </ssd:Annotations>

A system with a sequential order of exchange (``System.step_order``) also
gets this master's own annotation of it in ``ssd:DefaultExperiment``, after
the OSP one (:mod:`.exchange_order`); other tools ignore it.

(The ``Annotation`` element is in the ``ssc`` namespace: the SSP 1.0 schema
defines ``TAnnotations`` there. All namespaces are declared on the root element
with the usual prefixes, because libcosim matches ``ssd:Component`` etc. as
literal text and would take an ``xmlns`` attribute on ``osp:Algorithm`` for an
algorithm.)

Output is deterministic: elements in the system's order, parameters and
units sorted, numbers as Python's shortest round-trip ``repr``, zip entries
sorted with a fixed timestamp and permissions. Files whose bytes would not
change are not rewritten, so unchanged inputs leave the files untouched.
"""

import io
import math
import os
import tempfile
import zipfile
from pathlib import Path, PurePosixPath
from typing import Dict, Mapping, Optional

from lxml import etree

from ..errors import InputError, Problem
from ..archive import entry_name_problem
from .exchange_order import EXCHANGE_ANNOTATION, EXCHANGE_PREFIX
from .validate import BASE_UNITS, NS, OSP_ANNOTATION, SSD_NAME, UnitDefinition, schema, readable
from ..fmi.model_description import load_model_description

ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_DECLARATION = b'<?xml version="1.0" encoding="UTF-8"?>\n'


def _q(prefix, name):
    return f"{{{NS[prefix]}}}{name}"


def _number(value):
    """Shortest text that reads back as the same float."""
    return repr(float(value))


def ssv_source(instance):
    """The SSD-relative path of an instance's parameter set: ``resources/<instance>.ssv``."""
    return f"resources/{instance}.ssv"


def fmu_source(component):
    """The SSD-relative path of a component's FMU: its ``source``, or ``resources/<file name>``."""
    return component.source or f"resources/{Path(component.fmu).name}"


# -- units ----------------------------------------------------------------------

def unit_definitions_from_fmus(system, limits=None) -> Dict[str, UnitDefinition]:
    """The unit definitions of all the system's FMUs (read from their ``modelDescription.xml``).

    Raises :class:`InputError` if an FMU cannot be read or two FMUs define a
    unit name differently.
    """
    from ..archive import DEFAULT_LIMITS

    limits = limits or DEFAULT_LIMITS
    units, origin, problems = {}, {}, []
    seen = set()
    for component in system.components:
        fmu = Path(component.fmu)
        if fmu in seen:
            continue
        seen.add(fmu)
        try:
            description = load_model_description(fmu, str(fmu), limits)
        except InputError as error:
            problems.extend(error.problems)
            continue
        for unit in description.unitDefinitions:
            definition = UnitDefinition.from_fmpy(unit)
            if unit.name in units and not units[unit.name].same_as(definition):
                problems.append(Problem(str(fmu), f"Unit '{unit.name}'",
                                        f"is defined as {definition.describe()} but {origin[unit.name]} defines it as "
                                        f"{units[unit.name].describe()}",
                                        "make the FMUs declare the same unit definition"))
                continue
            units.setdefault(unit.name, definition)
            origin.setdefault(unit.name, str(fmu))
    if problems:
        raise InputError(problems)
    return units


def _unit_element(parent, definition):
    unit = etree.SubElement(parent, _q("ssc", "Unit"), name=definition.name)
    attributes = {name: str(value) for name, value in zip(BASE_UNITS, definition.exponents) if value}
    if definition.factor != 1.0:
        attributes["factor"] = _number(definition.factor)
    if definition.offset != 0.0:
        attributes["offset"] = _number(definition.offset)
    etree.SubElement(unit, _q("ssc", "BaseUnit"), attributes)
    return unit


def _needed_units(names, units, where):
    problems = []
    for name in sorted(names):
        if name not in units:
            problems.append(Problem(where, f"unit '{name}'", "has no definition (none of the FMUs defines it)",
                                    "declare it in the FMU's UnitDefinitions or pass its definition in units="))
    if problems:
        raise InputError(problems)
    return [units[name] for name in sorted(names)]


def _serialise(root, xsd, where):
    data = _DECLARATION + etree.tostring(root, pretty_print=True, encoding="UTF-8", xml_declaration=False)
    check = schema(xsd)
    if not check.validate(etree.fromstring(data).getroottree()):
        raise InputError([Problem(where, f"line {entry.line}", f"the written file would violate {xsd}: "
                                  f"{readable(entry.message)}", "fix the system description")
                          for entry in check.error_log])
    return data


# -- SSV ------------------------------------------------------------------------

def _value_element(parent, name, value, unit, where):
    parameter = etree.SubElement(parent, _q("ssv", "Parameter"), name=name)
    if isinstance(value, bool):
        etree.SubElement(parameter, _q("ssv", "Boolean"), value="true" if value else "false")
    elif isinstance(value, int):
        etree.SubElement(parameter, _q("ssv", "Integer"), value=str(value))
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise InputError.single(where, f"parameter '{name}'", f"value {value!r} is not finite",
                                    "give a finite number")
        attributes = {"value": _number(value)}
        if unit:
            attributes["unit"] = unit
        etree.SubElement(parameter, _q("ssv", "Real"), attributes)
    elif isinstance(value, str):
        etree.SubElement(parameter, _q("ssv", "String"), value=value)
    else:
        raise InputError.single(where, f"parameter '{name}'", f"value {value!r} is a {type(value).__name__}",
                                "use a float, int, bool or str")


def ssv_bytes(parameters: Mapping, name="parameters", parameter_units: Optional[Mapping[str, str]] = None,
              units: Optional[Mapping[str, UnitDefinition]] = None, where="parameter set") -> bytes:
    """An SSP 1.0 parameter set (``ssv:ParameterSet``) with ``parameters`` sorted by name.

    ``parameter_units`` gives the unit of Real parameters (written as the
    ``unit`` attribute, and defined in ``ssv:Units`` from ``units``).
    """
    parameter_units = {k: v for k, v in (parameter_units or {}).items()
                       if v and isinstance(parameters.get(k), float)}
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssc": NS["ssc"], "ssv": NS["ssv"]},
                         version="1.0", name=name)
    container = etree.SubElement(root, _q("ssv", "Parameters"))
    for key in sorted(parameters):
        _value_element(container, key, parameters[key], parameter_units.get(key), where)
    needed = set(parameter_units.values())
    if needed:
        definitions = _needed_units(needed, units or {}, where)
        unit_container = etree.SubElement(root, _q("ssv", "Units"))
        for definition in definitions:
            _unit_element(unit_container, definition)
    return _serialise(root, "SystemStructureParameterValues.xsd", where)


def write_ssv(parameters: Mapping, path, name="parameters", parameter_units=None, units=None) -> Path:
    """Write :func:`ssv_bytes` to ``path`` (unless it already holds them); return ``path``."""
    return write_if_changed(Path(path), ssv_bytes(parameters, name, parameter_units, units, str(path)))


def _parameter_units(component):
    return {c.name: c.unit for c in component.connectors if c.kind == "parameter" and c.unit}


# -- SSD ------------------------------------------------------------------------

def _osp_annotation(parent):
    annotations = etree.SubElement(parent, _q("ssd", "Annotations"))
    return etree.SubElement(annotations, _q("ssc", "Annotation"), type=OSP_ANNOTATION)


def _check_names(system, where):
    problems = []
    for component in system.components:
        reason = entry_name_problem(fmu_source(component))
        if reason or PurePosixPath(fmu_source(component)).suffix.lower() != ".fmu":
            problems.append(Problem(where, f"component '{component.name}'",
                                    f"source '{fmu_source(component)}' {reason or 'is not an .fmu path'}",
                                    "use resources/<Name>.fmu"))
        if component.parameters and entry_name_problem(ssv_source(component.name)):
            problems.append(Problem(where, f"component '{component.name}'",
                                    "the instance name cannot be used as a file name",
                                    "use letters, digits and underscores"))
    if problems:
        raise InputError(problems)


def ssd_bytes(system, units: Optional[Mapping[str, UnitDefinition]] = None) -> bytes:
    """The ``SystemStructure.ssd`` of ``system`` as bytes (schema-checked).

    ``units`` maps unit names to definitions; by default they are read from the
    components' FMUs (:func:`unit_definitions_from_fmus`).
    """
    where = f"system '{system.name}'"
    _check_names(system, where)
    if units is None:
        units = unit_definitions_from_fmus(system)
    namespaces = {"ssc": NS["ssc"], "ssd": NS["ssd"], "ssv": NS["ssv"], "osp": NS["osp"]}
    if system.step_order:  # declared only where used: a Jacobi system's SSD stays as it was, byte for byte
        namespaces[EXCHANGE_PREFIX] = NS[EXCHANGE_PREFIX]
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=namespaces,
                         version="1.0", name=system.name, generationTool="orchestrator.ssp")
    system_element = etree.SubElement(root, _q("ssd", "System"), name=system.name)
    if system.description:
        system_element.set("description", system.description)
    elements = etree.SubElement(system_element, _q("ssd", "Elements"))
    used_units = set()
    for component in system.components:
        element = etree.SubElement(elements, _q("ssd", "Component"), name=component.name,
                                   type="application/x-fmu-sharedlibrary", source=fmu_source(component))
        if component.connectors:
            connectors = etree.SubElement(element, _q("ssd", "Connectors"))
            for connector in component.connectors:
                node = etree.SubElement(connectors, _q("ssd", "Connector"), name=connector.name, kind=connector.kind)
                type_node = etree.SubElement(node, _q("ssc", connector.type))
                if connector.type == "Real" and connector.unit:
                    type_node.set("unit", connector.unit)
                    used_units.add(connector.unit)
        if component.parameters:
            bindings = etree.SubElement(element, _q("ssd", "ParameterBindings"))
            etree.SubElement(bindings, _q("ssd", "ParameterBinding"), type="application/x-ssp-parameter-set",
                             source=ssv_source(component.name))
        if component.step_size is not None:
            annotation = _osp_annotation(element)
            etree.SubElement(annotation, _q("osp", "StepSizeHint"), value=_number(component.step_size))
    if system.connections:
        connections = etree.SubElement(system_element, _q("ssd", "Connections"))
        for connection in system.connections:
            etree.SubElement(connections, _q("ssd", "Connection"), startElement=connection.start_element,
                             startConnector=connection.start_connector, endElement=connection.end_element,
                             endConnector=connection.end_connector)
    if used_units:
        unit_container = etree.SubElement(root, _q("ssd", "Units"))
        for definition in _needed_units(used_units, units, where):
            _unit_element(unit_container, definition)
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=_number(system.start_time),
                                  stopTime=_number(system.stop_time))
    algorithm = etree.SubElement(_osp_annotation(experiment), _q("osp", "Algorithm"))
    etree.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=_number(system.base_step))
    if system.step_order:
        annotation = etree.SubElement(experiment.find(_q("ssd", "Annotations")), _q("ssc", "Annotation"),
                                      type=EXCHANGE_ANNOTATION)
        sequential = etree.SubElement(annotation, _q(EXCHANGE_PREFIX, "SequentialExchange"))
        for name in system.step_order:
            etree.SubElement(sequential, _q(EXCHANGE_PREFIX, "Step"), component=name)
    return _serialise(root, "SystemStructureDescription.xsd", where)


def write_ssd(system, path, units=None) -> Path:
    """Write :func:`ssd_bytes` to ``path`` (unless it already holds them); return ``path``."""
    return write_if_changed(Path(path), ssd_bytes(system, units))


def _ssv_files(system, units):
    files = {}
    for component in system.components:
        if component.parameters:
            files[ssv_source(component.name)] = ssv_bytes(component.parameters, component.name,
                                                          _parameter_units(component), units,
                                                          f"component '{component.name}'")
    return files


def write_sources(system, folder, units=None) -> Path:
    """Write the human-readable sources: ``folder/SystemStructure.ssd`` and ``folder/resources/*.ssv``.

    Stale ``.ssv`` files in ``folder/resources`` are removed. Returns ``folder``.
    """
    folder = Path(folder)
    if units is None:
        units = unit_definitions_from_fmus(system)
    files = {SSD_NAME: ssd_bytes(system, units), **_ssv_files(system, units)}
    for name, data in files.items():
        write_if_changed(folder / name, data)
    resources = folder / "resources"
    if resources.is_dir():
        for stale in resources.glob("*.ssv"):
            if f"resources/{stale.name}" not in files:
                stale.unlink()
    return folder


def ssp_bytes(system, fmu_paths: Optional[Mapping[str, os.PathLike]] = None, units=None) -> bytes:
    """The ``.ssp`` archive of ``system`` as bytes (see the module docstring for the layout).

    ``fmu_paths`` maps instance names to FMU files (default: each component's ``fmu``).
    """
    where = f"system '{system.name}'"
    fmu_paths = dict(fmu_paths or {})
    if units is None:
        units = unit_definitions_from_fmus(system)
    members = {SSD_NAME: ssd_bytes(system, units), **_ssv_files(system, units)}
    fmus = {}
    problems = []
    for component in system.components:
        fmu = Path(fmu_paths.get(component.name, component.fmu))
        member = fmu_source(component)
        if member in fmus and fmus[member].resolve() != fmu.resolve():
            problems.append(Problem(where, f"component '{component.name}'",
                                    f"source '{member}' is used for two different FMUs ({fmus[member]}, {fmu})",
                                    "give the FMUs different file names"))
        elif not fmu.is_file():
            problems.append(Problem(where, f"component '{component.name}'", f"FMU {fmu} does not exist",
                                    "build the FMUs with `make fmus`"))
        fmus[member] = fmu
    if problems:
        raise InputError(problems)
    for member, fmu in fmus.items():
        if member in members:
            raise InputError.single(where, f"zip entry '{member}'", "is used twice", "rename the FMU")
        members[member] = fmu.read_bytes()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name in sorted(members):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.create_system = 3
            info.external_attr = 0o100644 << 16
            if name.lower().endswith(".fmu"):
                info.compress_type = zipfile.ZIP_STORED  # already compressed
                archive.writestr(info, members[name])
            else:
                info.compress_type = zipfile.ZIP_DEFLATED
                archive.writestr(info, members[name], compresslevel=9)
    return buffer.getvalue()


def write_ssp(system, archive_path, fmu_paths=None, units=None) -> Path:
    """Write :func:`ssp_bytes` to ``archive_path`` (unless it already holds them); return the path."""
    return write_if_changed(Path(archive_path), ssp_bytes(system, fmu_paths, units))


def write_if_changed(path, data):
    """Write ``data`` to ``path`` through a temporary file renamed into place (never half written),
    unless the file already holds exactly these bytes; return the path."""
    path = Path(path)
    try:
        if path.is_file() and path.stat().st_size == len(data) and path.read_bytes() == data:
            return path
    except OSError:
        pass
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(descriptor, "wb") as handle:
            handle.write(data)
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path
