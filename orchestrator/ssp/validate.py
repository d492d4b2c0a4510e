"""Semantic checks of a system: every problem found in one pass.

:func:`validate_system` checks a :class:`~orchestrator.model.system.System` (read
from SSP files by :mod:`.reader`, or built in Python by
:mod:`orchestrator.scenarios`) and returns a list of
:class:`~orchestrator.errors.Problem`; :func:`check_system` raises them as one
:class:`~orchestrator.errors.InputError`. The SSD's schema validity
(:func:`schema_problems`, against fmpy's copy of the SSP 1.0 XSD, with line
numbers) is checked by the reader, since it is a property of the file.

Checks
------
* start and stop time finite with stop > start; base step finite and > 0;
* unique instance names, unique connector names per instance;
* each connection joins known instances and declared connectors, runs from an
  ``output`` to an ``input`` (no output-to-output, input-to-input or parameter
  ends), with equal types and equal units at both ends; no input is fed twice;
* each ``osp:StepSizeHint`` is a positive whole multiple of the base step
  (relative tolerance 1e-9);
* each FMU exists and passes :func:`~orchestrator.archive.check_fmu_archive`; its
  ``modelDescription.xml`` is safe XML, valid FMI 2.0 co-simulation;
* every connector the SSD declares exists in the FMU with the matching
  causality (``input``/``output``/``parameter``), type and unit, and the SSD's
  unit definition has the FMU's base-unit exponents;
* every bound parameter exists in the FMU as a ``parameter`` (or, as SSP
  allows for start values, an ``input``) of the same type (ssv:Real for a
  Real -- libcosim skips values of another type with only a warning), and its
  ssv unit, if given, is the FMU's;
* a declared sequential order of exchange lists every component once
  (:mod:`.exchange_order`);
* no algebraic loop (below).

Algebraic loops are found by :mod:`.loops`.
"""

import math
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from lxml import etree

from ..errors import InputError, Problem
from ..model.experiment import time_problems
from ..fmi.values import value_problem, variable_unit
from ..archive import DEFAULT_LIMITS
from ..fmi.model_description import load_model_description
from .exchange_order import EXCHANGE_NS, EXCHANGE_PREFIX, SEQUENTIAL_NAME, step_order_problems
from .loops import algebraic_loops
from .names import connector_name_problem, instance_name_problem

# -- the SSP vocabulary ---------------------------------------------------------
SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSB_NS = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
#: Prefixes as libcosim expects them literally (it matches "ssd:Component" etc. as text).
NS = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "ssm": SSM_NS, "ssb": SSB_NS, "osp": OSP_NS,
      EXCHANGE_PREFIX: EXCHANGE_NS}  # this master's own annotation of the order of exchange (.exchange_order)
OSP_ANNOTATION = "com.opensimulationplatform"
SSD_NAME = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
KINDS = ("input", "output", "parameter")
TYPES = ("Real", "Integer", "Boolean", "String")
STEP_TOLERANCE = 1e-9

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class UnitDefinition:
    """A unit as FMI 2.0 and SSP 1.0 define it: SI base-unit exponents, factor and offset."""

    name: str
    exponents: Tuple[int, ...] = (0,) * 8  # in the order of BASE_UNITS
    factor: float = 1.0
    offset: float = 0.0

    @classmethod
    def from_fmpy(cls, unit):
        """From an ``fmpy.model_description.Unit``."""
        base = unit.baseUnit
        if base is None:
            return cls(unit.name)
        return cls(unit.name, tuple(int(getattr(base, name, 0) or 0) for name in BASE_UNITS),
                   float(base.factor), float(base.offset))

    def same_as(self, other):
        """Whether both define the same quantity and scale."""
        return (self.exponents == other.exponents
                and math.isclose(self.factor, other.factor, rel_tol=1e-12)
                and math.isclose(self.offset, other.offset, rel_tol=1e-12, abs_tol=1e-12))

    def describe(self):
        """``kg=1 m=2 s=-2`` style text."""
        text = " ".join(f"{name}={value}" for name, value in zip(BASE_UNITS, self.exponents) if value)
        text = text or "no base units"
        if self.factor != 1.0:
            text += f" factor={self.factor!r}"
        if self.offset != 0.0:
            text += f" offset={self.offset!r}"
        return text


@dataclass
class SourceInfo:
    """Where a system read from files came from, so that problems can name files and lines.

    The reader attaches one to the :class:`~orchestrator.model.system.System` it returns
    (see :func:`source_info`); it is not part of the system's value (equality).
    """

    ssd: str
    lines: Dict[tuple, int] = field(default_factory=dict)
    fmu_display: Dict[str, str] = field(default_factory=dict)
    units: Dict[str, UnitDefinition] = field(default_factory=dict)
    parameter_units: Dict[Tuple[str, str], str] = field(default_factory=dict)
    parameter_files: Dict[Tuple[str, str], str] = field(default_factory=dict)
    #: The folder the files were read from: for an archive, the extraction folder (the caller removes it).
    folder: Optional[Path] = None
    #: Experiment problems the reader already reported ("experiment", "stop_time", "base_step").
    reported: set = field(default_factory=set)


def source_info(system) -> Optional[SourceInfo]:
    """The :class:`SourceInfo` the reader attached to ``system``, if any."""
    return getattr(system, "_ssp_source", None)


def attach_source_info(system, info):
    """Attach ``info`` to ``system`` (outside its dataclass fields)."""
    object.__setattr__(system, "_ssp_source", info)
    return system


# -- schema ---------------------------------------------------------------------
_SCHEMA_DIR = None
_SCHEMAS = threading.local()  # lxml schema objects are not shared between threads (dask workers)
_READABLE = {"{%s}" % uri: f"{prefix}:" for prefix, uri in NS.items()}
MAX_SCHEMA_PROBLEMS = 50


def schema_dir() -> Path:
    """fmpy's folder of SSP 1.0 XML schemas."""
    global _SCHEMA_DIR
    if _SCHEMA_DIR is None:
        import fmpy.ssp

        _SCHEMA_DIR = Path(fmpy.ssp.__file__).resolve().parent / "schema"
    return _SCHEMA_DIR


def schema(name="SystemStructureDescription.xsd") -> etree.XMLSchema:
    """The lxml schema ``name`` from :func:`schema_dir` (cached per thread)."""
    cache = _SCHEMAS.__dict__
    if name not in cache:
        cache[name] = etree.XMLSchema(etree.parse(str(schema_dir() / name)))
    return cache[name]


def readable(text):
    """``text`` with ``{namespace-uri}`` replaced by the usual prefixes."""
    for uri, prefix in _READABLE.items():
        text = text.replace(uri, prefix)
    return text


def schema_problems(root, display, xsd="SystemStructureDescription.xsd") -> List[Problem]:
    """Problems of the parsed document ``root`` against the SSP 1.0 schema ``xsd``, with lines."""
    checker = schema(xsd)
    if checker.validate(root.getroottree()):
        return []
    problems = []
    entries = list(checker.error_log)
    for entry in entries[:MAX_SCHEMA_PROBLEMS]:
        path = readable(entry.path or "") or "document"
        problems.append(Problem(display, f"{path} (line {entry.line})",
                                f"schema violation: {readable(entry.message).rstrip('.')}",
                                f"make the file valid SSP 1.0 ({xsd})"))
    if len(entries) > MAX_SCHEMA_PROBLEMS:
        problems.append(Problem(display, "document", f"{len(entries) - MAX_SCHEMA_PROBLEMS} more schema violations",
                                "fix the ones above first"))
    return problems


# -- the checks -----------------------------------------------------------------

class _Names:
    """How problems name the files and elements of one system."""

    def __init__(self, system):
        self.info = source_info(system)
        if self.info is not None:
            self.file = self.info.ssd
        elif system.origin is not None:
            self.file = str(system.origin)
        else:
            self.file = f"system '{system.name}'"

    def _line(self, key):
        if self.info is None or key not in self.info.lines:
            return ""
        return f" (line {self.info.lines[key]})"

    def component(self, name):
        return f"ssd:Component '{name}'{self._line(('component', name))}"

    def connector(self, component, name):
        return f"ssd:Connector '{component}.{name}'{self._line(('connector', component, name))}"

    def connection(self, index, connection):
        return (f"ssd:Connection {connection.source} -> {connection.target}"
                f"{self._line(('connection', index))}")

    def step_hint(self, component):
        return f"osp:StepSizeHint of '{component}'{self._line(('hint', component))}"

    def experiment(self):
        return f"ssd:DefaultExperiment{self._line(('experiment',))}"

    def fmu(self, component):
        if self.info is not None and component.name in self.info.fmu_display:
            return self.info.fmu_display[component.name]
        return str(component.fmu)

    def parameter_file(self, component, name):
        if self.info is not None and (component, name) in self.info.parameter_files:
            return self.info.parameter_files[(component, name)]
        return self.file

    def parameter(self, component, name):
        return f"ssv:Parameter '{component}.{name}'{self._line(('parameter', component, name))}"


def _finite(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_whole_multiple(step, base, tolerance=STEP_TOLERANCE):
    """Whether ``step`` is ``n * base`` for a whole ``n >= 1`` (relative tolerance)."""
    if not (_finite(step) and _finite(base)) or step <= 0 or base <= 0:
        return False
    ratio = step / base
    if not math.isfinite(ratio):  # e.g. a 1e308 s hint over a 0.005 s base step: no whole number of steps
        return False
    whole = round(ratio)
    return whole >= 1 and abs(ratio - whole) <= tolerance * ratio


def nearest_multiple(step, base):
    """The whole multiple ``n * base`` (``n >= 1``) nearest ``step``; ``None`` if there is no such number.

    ``None`` when ``step / base`` overflows to infinity (e.g. a 1e308 s hint over a
    5e-324 s base step), where ``round`` would raise ``OverflowError``.
    """
    if not (_finite(step) and _finite(base)) or step <= 0 or base <= 0:
        return None
    ratio = step / base
    if not math.isfinite(ratio):
        return None
    nearest = max(1, round(ratio)) * base
    return nearest if math.isfinite(nearest) else None


def _experiment_problems(system, names):
    problems = []
    where = names.experiment()
    reported = names.info.reported if names.info is not None else set()
    if "experiment" in reported:
        return problems
    if not _finite(system.start_time):
        problems.append(Problem(names.file, where, f"startTime {system.start_time!r} is not a finite number",
                                "give startTime in seconds, e.g. 0"))
    if "stop_time" in reported:
        pass
    elif not _finite(system.stop_time):
        problems.append(Problem(names.file, where, f"stopTime {system.stop_time!r} is not a finite number",
                                "give stopTime in seconds"))
    elif _finite(system.start_time) and system.stop_time <= system.start_time:
        problems.append(Problem(names.file, where,
                                f"stopTime {system.stop_time!r} is not after startTime {system.start_time!r}",
                                "make stopTime larger than startTime"))
    if "base_step" not in reported and (not _finite(system.base_step) or system.base_step <= 0):
        problems.append(Problem(names.file, f"osp:FixedStepAlgorithm{names._line(('base_step',))}",
                                f"baseStepSize {system.base_step!r} is not a positive finite number",
                                'declare e.g. <osp:FixedStepAlgorithm baseStepSize="0.005"/>'))
    if not problems and not reported & {"stop_time", "base_step"}:
        problems += time_problems(system.start_time, system.stop_time, system.base_step, names.file,
                                  f"{where} stopTime", f"osp:FixedStepAlgorithm{names._line(('base_step',))}")
    return problems


def _structure_problems(system, names):
    problems = []
    components = {}
    for component in system.components:
        if component.name in components:
            problems.append(Problem(names.file, names.component(component.name), "the instance name is used twice",
                                    "give every component a unique name"))
            continue
        components[component.name] = component
        wrong = instance_name_problem(component.name)
        if wrong:
            problems.append(Problem(names.file, names.component(component.name), wrong, "rename the component"))
        seen = set()
        for connector in component.connectors:
            where = names.connector(component.name, connector.name)
            wrong = connector_name_problem(connector.name)
            if wrong:
                problems.append(Problem(names.file, where, wrong, "rename the connector"))
            if connector.name in seen:
                problems.append(Problem(names.file, where, "is declared twice", "declare each connector once"))
            seen.add(connector.name)
            if connector.kind not in KINDS:
                problems.append(Problem(names.file, where, f"has kind '{connector.kind}'",
                                        f"use one of {', '.join(KINDS)}"))
            if connector.type not in TYPES:
                problems.append(Problem(names.file, where, f"has type '{connector.type}'",
                                        f"use one of {', '.join(TYPES)}"))
        if component.step_size is not None and _finite(system.base_step) and system.base_step > 0:
            if not is_whole_multiple(component.step_size, system.base_step):
                nearest = nearest_multiple(component.step_size, system.base_step)
                problems.append(Problem(names.file, names.step_hint(component.name),
                                        f"step size {component.step_size!r} s is not a positive whole multiple of "
                                        f"the base step {system.base_step!r} s",
                                        f"use a multiple such as {nearest:g}" if nearest is not None else
                                        "use a positive multiple of the base step"))
    fed = {}
    for index, connection in enumerate(system.connections):
        where = names.connection(index, connection)
        ends = []
        for role, element, connector_name in (("start", connection.start_element, connection.start_connector),
                                              ("end", connection.end_element, connection.end_connector)):
            component = components.get(element)
            if component is None:
                problems.append(Problem(names.file, where, f"the {role} instance '{element}' does not exist",
                                        f"use one of: {', '.join(sorted(components)) or '(none)'}"))
                ends.append(None)
                continue
            connector = next((c for c in component.connectors if c.name == connector_name), None)
            if connector is None:
                problems.append(Problem(names.file, where,
                                        f"'{element}' has no connector '{connector_name}'",
                                        f"declare it in the ssd:Connectors of '{element}' or fix the name"))
            ends.append(connector)
        start, end = ends
        if start is not None and end is not None:
            if start.kind == "output" and end.kind == "output":
                problems.append(Problem(names.file, where, "connects an output to an output",
                                        "a connection runs from an output (start) to an input (end)"))
            elif start.kind == "input" and end.kind == "input":
                problems.append(Problem(names.file, where, "connects an input to an input",
                                        "a connection runs from an output (start) to an input (end)"))
            elif start.kind == "input" and end.kind == "output":
                problems.append(Problem(names.file, where, "runs from an input to an output",
                                        "swap startElement/startConnector and endElement/endConnector"))
            elif start.kind != "output" or end.kind != "input":
                problems.append(Problem(names.file, where,
                                        f"connects a {start.kind} to a {end.kind}",
                                        "only outputs can feed inputs; set parameters with a parameter binding"))
            if start.type != end.type:
                problems.append(Problem(names.file, where, f"connects a {start.type} to a {end.type}",
                                        "connect connectors of the same type"))
            elif start.type == "String":
                problems.append(Problem(names.file, where, "connects String connectors, which this master does "
                                        "not exchange", "remove the connection or set the value as a parameter"))
            elif start.unit != end.unit:
                problems.append(Problem(names.file, where,
                                        f"connects unit '{start.unit or 'none'}' to unit '{end.unit or 'none'}'",
                                        "unit conversion is not supported: connect equal units"))
        if end is not None and end.kind == "input":
            fed.setdefault(connection.target, []).append((index, connection))
    for target, feeds in fed.items():
        if len(feeds) > 1:
            index, connection = feeds[1]
            sources = ", ".join(c.source for _, c in feeds)
            problems.append(Problem(names.file, names.connection(index, connection),
                                    f"the input {target} is fed {len(feeds)} times (from {sources})",
                                    "connect each input to exactly one output"))
    return problems, components


def _fmu_problems(system, names, components, limits, descriptions):
    """Problems of each component against its FMU; fills ``descriptions`` (instance -> ModelDescription)."""
    problems = []
    cache = {}
    info = names.info
    for component in components.values():
        shown = names.fmu(component)
        key = str(Path(component.fmu).resolve()) if component.fmu else ""
        if component.name in descriptions:
            description = descriptions[component.name]
        elif key in cache:
            description = cache[key]
        else:
            if not component.fmu or not Path(component.fmu).exists():
                problems.append(Problem(names.file, names.component(component.name),
                                        f"its FMU '{component.source or component.fmu}' is missing ({shown})",
                                        "put the FMU into the SSP's resources/ (rebuild with "
                                        "`python -m orchestrator build-ssp`), fix the source attribute, or for "
                                        "the sources in ssp/<name>/ read them with fmu_dir='fmus'"))
                cache[key] = None
                continue
            try:
                description = load_model_description(component.fmu, shown, limits)
            except InputError as error:
                problems.extend(error.problems)
                description = None
            cache[key] = description
        if description is None:
            continue
        descriptions[component.name] = description
        variables = {variable.name: variable for variable in description.modelVariables}
        unit_definitions = {unit.name: UnitDefinition.from_fmpy(unit) for unit in description.unitDefinitions}
        for connector in component.connectors:
            where = names.connector(component.name, connector.name)
            variable = variables.get(connector.name)
            if variable is None:
                problems.append(Problem(names.file, where, f"the FMU {shown} has no variable '{connector.name}'",
                                        "fix the connector name or rebuild the FMU"))
                continue
            if variable.causality != connector.kind:
                problems.append(Problem(names.file, where,
                                        f"is declared {connector.kind} but is a {variable.causality} "
                                        f"in the FMU {shown}",
                                        f"declare it with kind=\"{variable.causality}\"" if variable.causality in KINDS
                                        else "connect only inputs, outputs and parameters"))
            if variable.type != connector.type:
                problems.append(Problem(names.file, where,
                                        f"is declared {connector.type} but is a {variable.type} in the FMU {shown}",
                                        f"declare it as ssc:{variable.type}"))
            elif connector.type == "Real":
                fmu_unit = variable_unit(variable)
                if (connector.unit or None) != (fmu_unit or None):
                    problems.append(Problem(names.file, where,
                                            f"has unit '{connector.unit or 'none'}' but the FMU {shown} says "
                                            f"'{fmu_unit or 'none'}'",
                                            f"declare unit=\"{fmu_unit}\"" if fmu_unit else "remove the unit"))
                elif info is not None and connector.unit in info.units and connector.unit in unit_definitions:
                    ours, theirs = info.units[connector.unit], unit_definitions[connector.unit]
                    if not ours.same_as(theirs):
                        problems.append(Problem(names.file, f"ssc:Unit '{connector.unit}'",
                                                f"is defined as {ours.describe()} but the FMU {shown} defines it as "
                                                f"{theirs.describe()}",
                                                "copy the FMU's unit definition into ssd:Units"))
        for name, value in component.parameters.items():
            where = names.parameter(component.name, name)
            file = names.parameter_file(component.name, name)
            variable = variables.get(name)
            if variable is None:
                problems.append(Problem(file, where, f"the FMU {shown} has no variable '{name}'",
                                        "fix the parameter name (the FMU's parameters are listed in its "
                                        "modelDescription.xml)"))
                continue
            if variable.causality not in ("parameter", "input"):
                problems.append(Problem(file, where, f"is a {variable.causality} of the FMU {shown}, not a parameter",
                                        "bind only parameters"))
                continue
            if variable.variability == "constant":
                problems.append(Problem(file, where, f"is a constant of the FMU {shown}", "it cannot be set"))
                continue
            expected = {"Real": (float,), "Integer": (int,), "Enumeration": (int,), "Boolean": (bool,),
                        "String": (str,)}.get(variable.type, ())
            if isinstance(value, bool) != (variable.type == "Boolean") or not isinstance(value, expected):
                problems.append(Problem(file, where,
                                        f"has a {type(value).__name__} value {value!r} but is a {variable.type} "
                                        f"in the FMU {shown}",
                                        "bind it as ssv:"
                                        f"{'Integer' if variable.type == 'Enumeration' else variable.type}"))
                continue
            why = value_problem(variable.type, value)  # the rules every other value goes by (fmi_values)
            if why:
                problems.append(Problem(file, where, f"value {value!r} {why}", "give a whole number in that range"
                                        if variable.type in ("Integer", "Enumeration") else
                                        f"give a {variable.type} value"))
                continue
            unit = info.parameter_units.get((component.name, name)) if info is not None else None
            if unit is not None and unit != variable_unit(variable):
                problems.append(Problem(file, where,
                                        f"is given in '{unit}' but the FMU {shown} expects "
                                        f"'{variable_unit(variable) or 'none'}'",
                                        "give the value in the FMU's unit (no conversion is done)"))
    return problems


def validate_system(system, limits=DEFAULT_LIMITS, descriptions=None) -> List[Problem]:
    """Every problem of ``system`` (see the module docstring); an empty list if it is fine.

    ``descriptions`` optionally maps instance names to already read fmpy
    ``ModelDescription`` objects (``None``: unreadable, already reported, skip
    its FMU checks); it is filled with the ones read here.
    """
    names = _Names(system)
    problems = _experiment_problems(system, names)
    structure, components = _structure_problems(system, names)
    problems += structure
    problems += step_order_problems(system, names.file, f"{SEQUENTIAL_NAME}{names._line(('step_order',))}"
                                    if names.info is not None else "step_order")
    descriptions = {} if descriptions is None else descriptions
    problems += _fmu_problems(system, names, components, limits, descriptions)
    for cycle in algebraic_loops(system, {k: v for k, v in descriptions.items() if k in components and v is not None}):
        problems.append(Problem(names.file, "algebraic loop",
                                f"{' -> '.join(cycle)}: every component on this cycle declares direct "
                                f"feedthrough (ModelStructure dependencies), which a co-simulation master "
                                f"cannot solve",
                                "break the cycle, e.g. remove a connection or use an FMU without direct feedthrough"))
    return problems


def check_system(system, limits=DEFAULT_LIMITS, descriptions=None):
    """Raise :class:`InputError` with every problem of ``system``; return ``system`` if there is none."""
    problems = validate_system(system, limits, descriptions)
    if problems:
        raise InputError(problems)
    return system
