"""Read an SSP (archive, unpacked folder or bare ``.ssd``) into a :class:`~orchestrator.model.system.System`.

:func:`read_system` is hardened against hostile files (see :mod:`.archive`:
zip slip, links, zip bombs, DOCTYPE/entity attacks, oversized XML) and reports
*every* problem it finds in one :class:`~orchestrator.errors.InputError`:
first the SSD's violations of the SSP 1.0 schema (with line numbers; if there
are any, reading stops there), then everything the reader cannot map onto the
data model, then -- unless ``validate=False`` -- the semantic checks of
:func:`.validate.validate_system` (which open the FMUs).

What is read
------------
* ``ssd:DefaultExperiment``: ``startTime`` (default 0), ``stopTime``
  (required), and the base step from ``ssd:Annotations/ssc:Annotation[@type=
  "com.opensimulationplatform"]/osp:Algorithm/osp:FixedStepAlgorithm/@baseStepSize``
  (required; libcosim needs the ``osp:Algorithm`` wrapper, so a bare
  ``osp:FixedStepAlgorithm`` is reported with that hint);
* ``ssd:Units`` (``ssc:Unit``/``ssc:BaseUnit``), used to check connector units;
* one ``ssd:System`` with ``ssd:Component`` elements (FMUs) with
  ``ssd:Connectors`` (``input``/``output``/``parameter`` of type ``ssc:Real``
  with ``unit``, ``ssc:Integer``, ``ssc:Boolean``, ``ssc:String``),
  ``ssd:ParameterBindings`` (an ``.ssv`` file via ``source``, resolved against
  the SSD's folder as fmpy and libcosim do, or inline ``ssd:ParameterValues``)
  and an ``osp:StepSizeHint`` in an annotation of type
  ``com.opensimulationplatform``;
* ``ssd:Connections`` between component connectors;
* this master's own annotation of a sequential order of exchange in
  ``ssd:DefaultExperiment`` (:mod:`.exchange_order`), checked like the rest.

What is refused (reported as a problem, never silently ignored)
---------------------------------------------------------------
Nested ``ssd:System`` elements, ``ssd:SignalDictionaryReference`` and
``ssd:SignalDictionaries``, connectors of the system itself and connections to
them, system-level parameter bindings, ``ssd:ParameterMapping``, bindings with
a ``prefix``, ``sourceBase="component"`` or a type other than an SSP
parameter set, connection transformations (``ssc:LinearTransformation`` and
the mapping transformations), ``Enumeration``/``Binary`` connectors and
parameters, connectors without a type, ``calculatedParameter``/``inout``
connectors, ``ssd:Enumerations``, components that are not FMUs or require
Model Exchange, URIs with a scheme, an absolute path or ``..``, unknown
elements inside an annotation of type ``com.opensimulationplatform``, and this
master's exchange annotation anywhere but in ``ssd:DefaultExperiment``.
Annotations of other tools and purely graphical elements (geometry, notes) are
ignored, as SSP intends.

Paths: a relative URI is resolved against the SSD's folder. For an archive the
result must stay inside the extraction folder (it contains no links); for a
folder or ``.ssd`` given by the user, links inside it are followed (e.g.
``resources/ROTV.fmu -> ../../fmus/ROTV.fmu``), but ``..`` and absolute paths
are refused all the same.
"""

import atexit
import shutil
import tempfile
from copy import deepcopy
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlsplit

from lxml import etree

from ..errors import InputError, Problem
from ..model.system import Component, Connection, Connector, System
from ..archive import DEFAULT_LIMITS, entry_name_problem, extract_archive, parse_xml, read_file_bounded
from .xmlvalues import BOOLEAN_WORDS, INTEGER_PATTERN, element_children, parse_double, parse_finite, prefixed_tag, q
from .exchange_order import EXCHANGE_ANNOTATION, read_step_order
from .validate import (FMU_TYPE, NS, OSP_ANNOTATION, PARAMETER_SET_TYPE, SSD_NAME, SourceInfo, UnitDefinition,
                       attach_source_info, schema_problems, validate_system, BASE_UNITS)

BASE_STEP_SNIPPET = ('<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
                     '<osp:FixedStepAlgorithm baseStepSize="0.005"/></osp:Algorithm></ssc:Annotation>'
                     '</ssd:Annotations> in ssd:DefaultExperiment')


class _Reader:
    def __init__(self, base, label, contained, fmu_dir, limits, ssd_display):
        self.base = Path(base)
        self.label = label
        self.contained = contained
        self.fmu_dir = Path(fmu_dir) if fmu_dir is not None else None
        self.limits = limits
        self.problems = []
        self.info = SourceInfo(ssd=ssd_display)
        self.file = ssd_display
        self.step_order = ()  # the sequential order of exchange, if ssd:DefaultExperiment declares one

    # -- helpers ---------------------------------------------------------------
    def problem(self, element, message, hint="", file=None):
        self.problems.append(Problem(file or self.file, element, message, hint))

    @staticmethod
    def at(element, text):
        line = getattr(element, "sourceline", None)
        return f"{text} (line {line})" if line else text

    def resolve(self, uri, element, what):
        """The local path a relative URI names, or ``None`` (with a problem)."""
        hint = f"give the {what} as a relative path inside the SSP, e.g. resources/name"
        try:
            parts = urlsplit(uri)
        except ValueError as error:
            self.problem(element, f"'{uri}' is not a valid URI ({error})", hint)
            return None, None
        if parts.scheme or parts.netloc:
            self.problem(element, f"'{uri}' is not a relative path (only files inside the SSP are used)", hint)
            return None, None
        if parts.query or parts.fragment:
            self.problem(element, f"'{uri}' has a query or fragment, which is not supported", hint)
            return None, None
        relative = unquote(parts.path)
        reason = entry_name_problem(relative)
        if reason or relative.endswith("/"):
            self.problem(element, f"'{uri}' {reason or 'names a folder'}", hint)
            return None, None
        clean = PurePosixPath(*[p for p in PurePosixPath(relative).parts if p not in ("", ".")])
        if not clean.parts:
            self.problem(element, f"'{uri}' names no file", hint)
            return None, None
        path = self.base.joinpath(*clean.parts)
        if self.contained:
            root = self.base.resolve()
            if root not in path.resolve().parents:
                self.problem(element, f"'{uri}' leads outside the SSP", hint)
                return None, None
        return path, str(clean)

    # -- document --------------------------------------------------------------
    def read(self, root):
        if root.tag != q("ssd", "SystemStructureDescription"):
            self.problem(self.at(root, prefixed_tag(root.tag)), "is not an ssd:SystemStructureDescription",
                         "give an SSP 1.0 SystemStructure.ssd")
            return None
        name = root.get("name") or ""
        for child in element_children(root):
            if child.tag == q("ssd", "Enumerations"):
                self.problem(self.at(child, "ssd:Enumerations"), "enumerations are not supported",
                             "use Real, Integer, Boolean or String connectors")
            elif child.tag == q("ssd", "Annotations"):
                self.osp_annotations(child, "SystemStructureDescription", allowed=())
        for unit in root.findall("ssd:Units/ssc:Unit", NS):
            self.unit(unit)
        system_element = root.find("ssd:System", NS)
        if system_element is None:
            self.problem("ssd:SystemStructureDescription", "has no ssd:System", "add one")
            return None
        experiment = root.find("ssd:DefaultExperiment", NS)
        start, stop, base_step = self.experiment(experiment)
        description = system_element.get("description") or root.get("description") or ""
        components, connections = self.system(system_element)
        system = System(name=name, components=components, connections=connections, base_step=base_step,
                        start_time=start, stop_time=stop, description=description, step_order=self.step_order)
        return system

    def unit(self, element):
        name = element.get("name")
        base = element.find("ssc:BaseUnit", NS)
        exponents = tuple(int(base.get(key, "0")) if base is not None and INTEGER_PATTERN.match(base.get(key, "0")) else 0
                          for key in BASE_UNITS)
        factor = parse_finite(base.get("factor", "1")) if base is not None else 1.0
        offset = parse_finite(base.get("offset", "0")) if base is not None else 0.0
        where = self.at(element, f"ssc:Unit '{name}'")
        if factor is None or offset is None:
            self.problem(where, "has a non-finite factor or offset", "give finite numbers")
            return
        if name in self.info.units:
            self.problem(where, "is defined twice", "define each unit once")
            return
        self.info.units[name] = UnitDefinition(name, exponents, factor, offset)

    def experiment(self, element):
        start, stop, base_step = 0.0, float("nan"), float("nan")
        if element is None:
            self.problem("ssd:SystemStructureDescription", "has no ssd:DefaultExperiment",
                         f'add <ssd:DefaultExperiment startTime="0" stopTime="..."> with {BASE_STEP_SNIPPET}')
            self.info.reported.add("experiment")
            return start, stop, base_step
        self.info.lines[("experiment",)] = element.sourceline
        where = self.at(element, "ssd:DefaultExperiment")
        if element.get("startTime") is not None:
            start = parse_double(element.get("startTime"))
        if element.get("stopTime") is None:
            self.problem(where, "has no stopTime", "add stopTime in seconds")
            self.info.reported.add("stop_time")
        else:
            stop = parse_double(element.get("stopTime"))
        steps = []
        annotations = element.findall("ssd:Annotations/ssc:Annotation", NS)
        self.step_order, line = read_step_order([a for a in annotations if a.get("type") == EXCHANGE_ANNOTATION],
                                                self.at, self.problem)
        if line is not None:
            self.info.lines[("step_order",)] = line
        for annotation in annotations:
            if annotation.get("type") != OSP_ANNOTATION:
                continue
            for child in element_children(annotation):
                if child.tag == q("osp", "Algorithm"):
                    algorithms = element_children(child)
                    if not algorithms:
                        self.problem(self.at(child, "osp:Algorithm"), "names no algorithm",
                                     'put <osp:FixedStepAlgorithm baseStepSize="0.005"/> in it')
                    for algorithm in algorithms:
                        if algorithm.tag == q("osp", "FixedStepAlgorithm"):
                            steps.append(algorithm)
                        else:
                            self.problem(self.at(algorithm, prefixed_tag(algorithm.tag)),
                                         "is not supported (only osp:FixedStepAlgorithm is)",
                                         'use <osp:FixedStepAlgorithm baseStepSize="0.005"/>')
                elif child.tag == q("osp", "FixedStepAlgorithm"):
                    self.problem(self.at(child, "osp:FixedStepAlgorithm"),
                                 "is not inside an osp:Algorithm element (libcosim reads it only there)",
                                 "wrap it: <osp:Algorithm><osp:FixedStepAlgorithm .../></osp:Algorithm>")
                else:
                    self.problem(self.at(child, prefixed_tag(child.tag)),
                                 "is not a supported element of a com.opensimulationplatform annotation here",
                                 "use osp:Algorithm/osp:FixedStepAlgorithm")
        if not steps:
            self.info.reported.add("base_step")
            if not any(p.element.startswith("osp:") for p in self.problems):
                self.problem(where, "declares no base step", f"add {BASE_STEP_SNIPPET} (see the ICD)")
        elif len(steps) > 1:
            self.info.reported.add("base_step")
            self.problem(self.at(steps[1], "osp:FixedStepAlgorithm"), "is declared more than once",
                         "declare one base step")
        else:
            self.info.lines[("base_step",)] = steps[0].sourceline
            text = steps[0].get("baseStepSize")
            value = parse_double(text) if text is not None else None
            if value is None:
                self.info.reported.add("base_step")
                self.problem(self.at(steps[0], "osp:FixedStepAlgorithm"),
                             f"baseStepSize {text!r} is not a number" if text is not None else "has no baseStepSize",
                             'give baseStepSize in seconds, e.g. baseStepSize="0.005"')
            else:
                base_step = value
        return start, stop, base_step

    def osp_annotations(self, annotations, owner, allowed):
        """Check the OSP annotations of an element; the allowed OSP elements found, by Clark name."""
        found = {}
        for annotation in element_children(annotations, q("ssc", "Annotation")):
            if annotation.get("type") == EXCHANGE_ANNOTATION:  # ours: not to be ignored where it has no effect
                self.problem(self.at(annotation, f'ssc:Annotation type="{EXCHANGE_ANNOTATION}" of {owner}'),
                             "has no effect here", "put the order of exchange in ssd:DefaultExperiment")
            if annotation.get("type") != OSP_ANNOTATION:
                continue
            for child in element_children(annotation):
                if child.tag in allowed:
                    if child.tag in found:
                        self.problem(self.at(child, prefixed_tag(child.tag)), f"is given twice for {owner}",
                                     "give it once")
                    found[child.tag] = child
                else:
                    self.problem(self.at(child, prefixed_tag(child.tag)),
                                 f"is not a supported com.opensimulationplatform annotation of {owner}",
                                 "only osp:StepSizeHint (components) and osp:Algorithm (DefaultExperiment) are")
        return found

    # -- system ----------------------------------------------------------------
    def system(self, element):
        name = element.get("name")
        owner = f"ssd:System '{name}'"
        for child in element_children(element):
            tag = child.tag
            if tag == q("ssd", "Connectors"):
                self.problem(self.at(child, f"ssd:Connectors of {owner}"),
                             "connectors of the system itself are not supported",
                             "connect the components' connectors directly")
            elif tag == q("ssd", "ParameterBindings"):
                self.problem(self.at(child, f"ssd:ParameterBindings of {owner}"),
                             "system-level parameter bindings are not supported",
                             "bind the parameters on each ssd:Component")
            elif tag == q("ssd", "SignalDictionaries"):
                self.problem(self.at(child, "ssd:SignalDictionaries"), "signal dictionaries are not supported",
                             "connect the components' connectors directly")
            elif tag == q("ssd", "Annotations"):
                self.osp_annotations(child, owner, allowed=())
        components = []
        elements = element.find("ssd:Elements", NS)
        for child in element_children(elements) if elements is not None else []:
            if child.tag == q("ssd", "Component"):
                component = self.component(child)
                if component is not None:
                    components.append(component)
            elif child.tag == q("ssd", "System"):
                self.problem(self.at(child, f"ssd:System '{child.get('name')}'"),
                             "nested systems are not supported", "flatten the system into one ssd:System")
            else:
                self.problem(self.at(child, prefixed_tag(child.tag)), "is not supported",
                             "use ssd:Component elements only")
        connections = []
        container = element.find("ssd:Connections", NS)
        for child in element_children(container, q("ssd", "Connection")) if container is not None else []:
            connection = self.connection(child, len(connections))
            if connection is not None:
                connections.append(connection)
        return components, connections

    def connection(self, element, index):
        start_element, start_connector = element.get("startElement"), element.get("startConnector")
        end_element, end_connector = element.get("endElement"), element.get("endConnector")
        where = self.at(element, f"ssd:Connection {start_element}.{start_connector} -> {end_element}.{end_connector}")
        ok = True
        if start_element is None or end_element is None:
            self.problem(where, "connects a connector of the system itself (no startElement/endElement)",
                         "connect component connectors: give startElement and endElement")
            ok = False
        for child in element_children(element):
            if child.tag in (q("ssc", "LinearTransformation"), q("ssc", "BooleanMappingTransformation"),
                             q("ssc", "IntegerMappingTransformation"), q("ssc", "EnumerationMappingTransformation")):
                self.problem(where, f"has an {prefixed_tag(child.tag)}, which is not supported",
                             "connect signals 1:1 in SI units; scale inside an FMU")
                ok = False
        if not ok:
            return None
        self.info.lines[("connection", index)] = element.sourceline
        return Connection(start_element, start_connector, end_element, end_connector)

    def component(self, element):
        name = element.get("name")
        owner = f"ssd:Component '{name}'"
        where = self.at(element, owner)
        self.info.lines.setdefault(("component", name), element.sourceline)
        kind = element.get("type", FMU_TYPE)
        if kind != FMU_TYPE:
            self.problem(where, f"has type '{kind}'; only FMUs ({FMU_TYPE}) are supported",
                         "reference an FMU (nested SSPs/SSDs are not supported)")
            return None
        if element.get("implementation", "any") == "ModelExchange":
            self.problem(where, "requires the Model Exchange implementation", 'use implementation="CoSimulation"')
        source = element.get("source") or ""
        fmu, relative = self.resolve(source, where, "FMU")
        if fmu is not None:
            display = self.label(relative)
            if not fmu.exists() and self.fmu_dir is not None:
                candidate = self.fmu_dir / PurePosixPath(relative).name
                if candidate.exists():
                    fmu, display = candidate, str(candidate)
            self.info.fmu_display[name] = display
        component = Component(name=name, fmu=fmu if fmu is not None else Path(), source=source)
        for connector in element.findall("ssd:Connectors/ssd:Connector", NS):
            parsed = self.connector(connector, name)
            if parsed is not None:
                component.connectors.append(parsed)
        for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            self.binding(binding, component)
        annotations = element.find("ssd:Annotations", NS)
        if annotations is not None:
            found = self.osp_annotations(annotations, owner, allowed=(q("osp", "StepSizeHint"),))
            hint = found.get(q("osp", "StepSizeHint"))
            if hint is not None:
                self.info.lines[("hint", name)] = hint.sourceline
                value = parse_double(hint.get("value")) if hint.get("value") is not None else None
                if value is None:
                    self.problem(self.at(hint, f"osp:StepSizeHint of '{name}'"),
                                 f"value {hint.get('value')!r} is not a number",
                                 'give the step in seconds, e.g. value="0.02"')
                else:
                    component.step_size = value
        return component

    def connector(self, element, component):
        name = element.get("name")
        kind = element.get("kind")
        where = self.at(element, f"ssd:Connector '{component}.{name}'")
        self.info.lines.setdefault(("connector", component, name), element.sourceline)
        if kind not in ("input", "output", "parameter"):
            self.problem(where, f"has kind '{kind}', which is not supported",
                         "use input, output or parameter")
            return None
        types = [child for child in element_children(element) if child.tag.startswith(f"{{{NS['ssc']}}}")]
        if not types:
            self.problem(where, "has no type", 'add e.g. <ssc:Real unit="m"/> (libcosim requires a type)')
            return None
        tag = types[0].tag
        type_name = tag[len(NS["ssc"]) + 2:]
        if type_name not in ("Real", "Integer", "Boolean", "String"):
            self.problem(where, f"has type ssc:{type_name}, which is not supported",
                         "use ssc:Real, ssc:Integer, ssc:Boolean or ssc:String")
            return None
        unit = types[0].get("unit") if type_name == "Real" else None
        if unit is not None and unit not in self.info.units:
            self.problem(where, f"uses unit '{unit}', which ssd:Units does not define",
                         "add the FMU's definition of it to ssd:Units")
        return Connector(name=name, kind=kind, type=type_name, unit=unit)

    # -- parameters ------------------------------------------------------------
    def binding(self, element, component):
        where = self.at(element, f"ssd:ParameterBinding of '{component.name}'")
        ok = True
        if element.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            self.problem(where, f"has type '{element.get('type')}'; only SSP parameter sets are supported",
                         f'use type="{PARAMETER_SET_TYPE}" (an .ssv file)')
            ok = False
        if element.get("sourceBase", "SSD") != "SSD":
            self.problem(where, 'has sourceBase="component", which is not supported',
                         "put the .ssv into the SSP and give its path relative to the SSD")
            ok = False
        if element.get("prefix"):
            self.problem(where, f"has prefix '{element.get('prefix')}', which is not supported",
                         "use the FMU's parameter names without a prefix")
            ok = False
        if element.find("ssd:ParameterMapping", NS) is not None:
            self.problem(where, "has an ssd:ParameterMapping, which is not supported",
                         "name the parameters as the FMU does and drop the mapping")
            ok = False
        inline = element.find("ssd:ParameterValues", NS)
        source = element.get("source")
        if source is not None and inline is not None:
            self.problem(where, "has both a source and inline ssd:ParameterValues", "use one of them")
            return
        if source is None and inline is None:
            self.problem(where, "has neither a source nor ssd:ParameterValues", 'add source="resources/NAME.ssv"')
            return
        if not ok:
            return
        if source is not None:
            path, relative = self.resolve(source, where, "parameter file")
            if path is None:
                return
            display = self.label(relative)
            if not path.is_file():
                self.problem(where, f"its parameter file '{source}' is missing ({display})",
                             "add the .ssv file or fix the source attribute")
                return
            try:
                root = parse_xml(read_file_bounded(path, display, self.limits), display, self.limits)
            except InputError as error:
                self.problems.extend(error.problems)
                return
            problems = schema_problems(root, display, "SystemStructureParameterValues.xsd")
            if problems:
                self.problems.extend(problems)
                return
        else:
            display = self.file
            sets = element_children(inline)
            if len(sets) != 1 or sets[0].tag != q("ssv", "ParameterSet"):
                self.problem(self.at(inline, f"ssd:ParameterValues of '{component.name}'"),
                             "must contain exactly one ssv:ParameterSet", "put one ssv:ParameterSet inside")
                return
            root = sets[0]
            problems = schema_problems(etree.ElementTree(deepcopy(root)).getroot(), display,
                                       "SystemStructureParameterValues.xsd")
            if problems:
                self.problems.extend(problems)
                return
        if root.tag != q("ssv", "ParameterSet"):
            self.problem(self.at(root, prefixed_tag(root.tag)), "is not an ssv:ParameterSet",
                         "give an SSP 1.0 parameter set", file=display)
            return
        self.parameter_set(root, component, display)

    def parameter_set(self, root, component, display):
        units = set(self.info.units)
        units.update(unit.get("name") for unit in root.findall("ssv:Units/ssc:Unit", NS))
        for parameter in root.findall("ssv:Parameters/ssv:Parameter", NS):
            name = parameter.get("name")
            where = self.at(parameter, f"ssv:Parameter '{component.name}.{name}'")
            values = element_children(parameter)
            value_element = next((v for v in values if v.tag != q("ssv", "Annotations")), None)
            if value_element is None:
                self.problem(where, "has no value", 'add e.g. <ssv:Real value="1.0"/>', file=display)
                continue
            type_name = prefixed_tag(value_element.tag)
            text = value_element.get("value")
            value = None
            if value_element.tag == q("ssv", "Real"):
                value = parse_finite(text)
                if value is None:
                    self.problem(where, f"value {text!r} is not a finite number", "give a finite number",
                                 file=display)
                    continue
                unit = value_element.get("unit")
                if unit is not None:
                    if unit not in units:
                        self.problem(where, f"uses unit '{unit}', which neither the .ssv nor the SSD defines",
                                     "define it in ssv:Units", file=display)
                    self.info.parameter_units[(component.name, name)] = unit
            elif value_element.tag == q("ssv", "Integer"):
                if text is None or not INTEGER_PATTERN.match(text):
                    self.problem(where, f"value {text!r} is not a whole number", "give a whole number", file=display)
                    continue
                value = int(text)
            elif value_element.tag == q("ssv", "Boolean"):
                value = BOOLEAN_WORDS.get((text or "").strip())
                if value is None:
                    self.problem(where, f"value {text!r} is not a boolean", "give true or false", file=display)
                    continue
            elif value_element.tag == q("ssv", "String"):
                value = text if text is not None else ""
            else:
                self.problem(where, f"has a {type_name} value, which is not supported",
                             "use ssv:Real, ssv:Integer, ssv:Boolean or ssv:String", file=display)
                continue
            if name in component.parameters:
                self.problem(where, "is bound more than once", "bind each parameter once", file=display)
                continue
            component.parameters[name] = value
            self.info.parameter_files[(component.name, name)] = display
            self.info.lines[("parameter", component.name, name)] = parameter.sourceline


def read_system(path, *, work_dir=None, fmu_dir=None, limits=DEFAULT_LIMITS, validate=True) -> System:
    """Read an SSP into a :class:`~orchestrator.model.system.System`.

    Parameters
    ----------
    path : str or Path
        An ``.ssp`` archive, an unpacked SSP folder (with ``SystemStructure.ssd``)
        or an ``.ssd`` file. Any other file is treated as an archive (and
        refused if it is not a zip).
    work_dir : str or Path, optional
        Folder below which an archive is extracted (into a new sub-folder); by
        default a new temporary folder. The components' ``fmu`` paths point into
        it, so it must live as long as the system is used; the caller removes it
        (``source_info(system).folder`` is the extraction folder). It is removed
        here if reading fails.
    fmu_dir : str or Path, optional
        For folders and ``.ssd`` files: where to look (by file name) for FMUs
        that are not at their ``source`` path, e.g. ``fmus/`` for the
        human-readable sources in ``ssp/<name>/``.
    limits : Limits
        Archive and XML limits (:class:`~.archive.Limits`).
    validate : bool
        Also run :func:`~.validate.validate_system` (opens the FMUs).

    Raises
    ------
    InputError
        With every problem found.
    """
    path = Path(path)
    shown = str(path)
    if not path.exists():
        raise InputError.single(shown, "file", "does not exist", "give an .ssp archive, an SSP folder or an .ssd file")
    created = None
    try:
        if path.is_dir():
            base, ssd = path, path / SSD_NAME
            label, contained, ssd_display = (lambda rel: str(path / rel)), False, str(path / SSD_NAME)
        elif path.suffix.lower() == ".ssd":
            base, ssd = path.parent, path
            label, contained, ssd_display = (lambda rel: str(path.parent / rel)), False, shown
        else:
            if work_dir is not None:
                Path(work_dir).mkdir(parents=True, exist_ok=True)
            created = Path(tempfile.mkdtemp(prefix="ssp_" if work_dir else "orchestrator_ssp_",
                                            dir=str(work_dir) if work_dir is not None else None))
            extract_archive(path, created, shown, limits)
            if work_dir is None:  # the caller owns no folder: the FMUs must stay until the process ends
                atexit.register(shutil.rmtree, str(created), True)
            base, ssd = created, created / SSD_NAME
            label, contained, ssd_display = (lambda rel: f"{shown} ({rel})"), True, f"{shown} ({SSD_NAME})"
            fmu_dir = None
        if not ssd.is_file():
            raise InputError.single(ssd_display, "file", "does not exist",
                                    f"an SSP must have {SSD_NAME} at its top level")
        root = parse_xml(read_file_bounded(ssd, ssd_display, limits), ssd_display, limits)
        problems = schema_problems(root, ssd_display)
        if problems:
            raise InputError(problems)
        reader = _Reader(base, label, contained, fmu_dir, limits, ssd_display)
        reader.info.folder = base
        system = reader.read(root)
        problems = list(reader.problems)
        if system is not None:
            system.origin = path
            attach_source_info(system, reader.info)
            if validate:
                problems += validate_system(system, limits)
        if problems:
            raise InputError(problems)
        return system
    except BaseException:
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise
