"""Build a :class:`~orchestrator.model.system.System` from FMU files in Python, checked like an SSD."""

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional

from ..errors import InputError, Problem
from ..fmi.model_description import load_model_description
from .validate import validate_system
from ..model.system import Component, Connection, Connector, System


@dataclass
class _Planned:
    name: str
    fmu: Path
    step_size: Optional[float]
    parameters: Dict[str, object]


class SystemBuilder:
    """Build a :class:`~orchestrator.model.system.System` from FMUs in a few lines.

    >>> system = (SystemBuilder("demo", stop_time=1.0, base_step=0.01)
    ...           .add("source", "fmus/Source.fmu", parameters={"amplitude": 2.0})
    ...           .add("lag", "fmus/Lag.fmu", step_size=0.02)
    ...           .connect("source.y", "lag.u")
    ...           .build())                                   # doctest: +SKIP

    Connectors come from each FMU's model description: all inputs and outputs
    (with units) and the parameters that are bound. ``build()`` reports every
    problem at once (missing FMUs, unknown parameters, bad connections ...) as
    an :class:`InputError`.

    ``step_order`` (instance names, each once) makes the master step the
    instances one after another in that order each base tick, each taking its
    inputs from the outputs as they are at that moment (Gauss-Seidel); the
    default ``()`` is the usual Jacobi exchange (docs/MASTER.md, "Order of
    exchange").
    """

    def __init__(self, name, *, description="", start_time=0.0, stop_time=1.0, base_step=0.005, step_order=()):
        self.name = name
        self.step_order = tuple(step_order)  # checked by build(): every instance once
        self.description = description
        self.start_time = start_time
        self.stop_time = stop_time
        self.base_step = base_step
        self._components: List[_Planned] = []
        self._connections: List[Connection] = []

    def add(self, instance, fmu, *, step_size=None, parameters=None):
        """Add the instance ``instance`` of the FMU file ``fmu``."""
        self._components.append(_Planned(instance, Path(fmu), step_size, dict(parameters or {})))
        return self

    def connect(self, source, *targets):
        """Connect the output ``"instance.connector"`` to each input in ``targets``."""
        start_element, _, start_connector = source.partition(".")
        for target in targets:
            end_element, _, end_connector = target.partition(".")
            self._connections.append(Connection(start_element, start_connector, end_element, end_connector))
        return self

    def build(self, check=True) -> System:
        """The system; with ``check`` also every problem of :func:`~orchestrator.ssp.validate_system`."""
        problems, components, descriptions = [], [], {}
        where = f"system '{self.name}'"
        for planned in self._components:
            component = Component(name=planned.name, fmu=planned.fmu, source=f"resources/{planned.fmu.name}",
                                  step_size=planned.step_size)
            components.append(component)
            try:
                description = load_model_description(planned.fmu)
            except InputError as error:
                problems.extend(error.problems)
                descriptions[planned.name] = None  # reported; validate_system skips it
                continue
            descriptions[planned.name] = description
            variables = {v.name: v for v in description.modelVariables}
            for variable in description.modelVariables:
                if variable.causality in ("input", "output"):
                    component.connectors.append(Connector(variable.name, variable.causality, variable.type,
                                                          variable.unit if variable.type == "Real" else None))
            for name, value in planned.parameters.items():
                variable = variables.get(name)
                if variable is None or variable.causality != "parameter":
                    problems.append(Problem(where, f"{planned.name}.{name}",
                                            f"the FMU {planned.fmu} has no parameter '{name}'",
                                            "fix the name (see the FMU's modelDescription.xml)"))
                    continue
                component.parameters[name] = _coerce(value, variable.type)
                component.connectors.append(Connector(name, "parameter", variable.type,
                                                      variable.unit if variable.type == "Real" else None))
        system = System(name=self.name, components=components, connections=list(self._connections),
                        base_step=self.base_step, start_time=self.start_time, stop_time=self.stop_time,
                        description=self.description, step_order=self.step_order)
        if any(description is None for description in descriptions.values()):
            raise InputError(problems)  # without the FMU's connectors every connection to it would be reported
        if check:
            problems += validate_system(system, descriptions=descriptions)
        if problems:
            raise InputError(problems)
        return system


def _coerce(value, fmi_type):
    """A scenario value in the FMU variable's type (5 -> 5.0 for a Real)."""
    if fmi_type == "Real" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value
