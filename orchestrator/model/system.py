"""The in-memory description of a co-simulation system.

This is what the SSP reader (:mod:`orchestrator.ssp.reader`) produces, what the
SSP writer (:mod:`orchestrator.ssp.writer`) consumes, and what the master
(:mod:`orchestrator.run.execution`) runs. It is deliberately small: plain
dataclasses, SI units, no XML.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple, Union

ParameterValue = Union[float, int, bool, str]


@dataclass
class Connector:
    """A component's connector as the SSD declares it.

    Attributes
    ----------
    name : str
        Connector name (the FMU variable name).
    kind : str
        ``"input"``, ``"output"`` or ``"parameter"``.
    type : str
        ``"Real"``, ``"Integer"``, ``"Boolean"`` or ``"String"``.
    unit : str or None
        SI unit name as in the FMU's ``UnitDefinitions``.
    """

    name: str
    kind: str
    type: str = "Real"
    unit: Optional[str] = None


@dataclass
class Component:
    """One FMU instance of the system.

    Attributes
    ----------
    name : str
        Instance name, unique in the system.
    fmu : Path
        Path of the FMU file on disk (resolved by the reader; the source
        string inside the SSD is kept in ``source``).
    source : str
        The SSD's ``source`` attribute, e.g. ``resources/ROTV.fmu``.
    step_size : float or None
        The ``osp:StepSizeHint`` in seconds; ``None`` steps at the base step.
    parameters : dict
        Parameter name -> value from the SSP's parameter bindings.
    connectors : list of Connector
    """

    name: str
    fmu: Path
    source: str = ""
    step_size: Optional[float] = None
    parameters: Dict[str, ParameterValue] = field(default_factory=dict)
    connectors: List[Connector] = field(default_factory=list)


@dataclass
class Connection:
    """A signal from one component's output to another's input."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    @property
    def source(self):
        """``instance.connector`` of the output."""
        return f"{self.start_element}.{self.start_connector}"

    @property
    def target(self):
        """``instance.connector`` of the input."""
        return f"{self.end_element}.{self.end_connector}"


@dataclass
class System:
    """A complete co-simulation system (one SSD).

    Attributes
    ----------
    name : str
        System name; also the default report folder name.
    components : list of Component
    connections : list of Connection
    base_step : float
        The ``osp:FixedStepAlgorithm`` base step [s].
    start_time, stop_time : float
        From the SSD's ``DefaultExperiment`` [s].
    description : str
        Free text for reports.
    origin : Path or None
        The file or folder the system was read from.
    step_order : tuple of str
        Empty: the usual Jacobi exchange (every input of tick ``k`` is an
        output as it was at ``t_k``). Otherwise every instance name once, in
        the order the master steps them each base tick, each one's inputs taken
        from the outputs as they are at that moment (Gauss-Seidel; our own
        SSD annotation, which other masters ignore: docs/MASTER.md).
    """

    name: str
    components: List[Component]
    connections: List[Connection]
    base_step: float = 0.005
    start_time: float = 0.0
    stop_time: float = 21.0
    description: str = ""
    origin: Optional[Path] = None
    step_order: Tuple[str, ...] = ()

    def component(self, name):
        """The component called ``name`` (``KeyError`` if there is none)."""
        for component in self.components:
            if component.name == name:
                return component
        raise KeyError(name)
