"""Shared base class for the SeaVis FMU slaves (pythonfmu 0.7).

pythonfmu 0.7 cannot declare units, so :class:`SeaVisSlave` adds them: every
``Real`` is registered with an SI unit, and :meth:`SeaVisSlave.to_xml` writes the
FMI 2.0 ``UnitDefinitions`` plus ``unit``/``displayUnit`` attributes into the
model description at build time. Outputs and parameters are declared
``initial="exact"`` so that ``fmpy validate`` passes.

The slave classes stay thin: they declare variables, build an FMI-agnostic core
from ``seavis_core`` when initialisation ends (where bad parameters are
reported by name), and forward ``do_step`` to the core.
"""

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real, String

from seavis_core.errors import ParameterError
from seavis_core.units import DEFAULT_DISPLAY_UNIT, UNIT_DEFINITIONS


class SeaVisSlave(Fmi2Slave):
    """pythonfmu slave with unit declarations and named parameter errors."""

    author = "SeaVis co-simulation team"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._unit_of = {}
        # pythonfmu turns an exception escaping do_step into fmi2Fatal without its message;
        # report it through the FMU logger and return fmi2Error instead (shadowing the method).
        step = self.do_step

        def guarded_do_step(current_time, step_size):
            try:
                return step(current_time, step_size)
            except Exception as error:  # noqa: BLE001 - every failure must reach the master's log
                self.log(f"{self.__class__.__name__} '{self.instance_name}': do_step at t={current_time:g} s "
                         f"failed: {type(error).__name__}: {error}", status=3, category="logStatusError")
                return False

        self.do_step = guarded_do_step

    # -- declaration helpers -------------------------------------------------
    def _real(self, name, unit, description, start, causality, variability, initial):
        if unit not in UNIT_DEFINITIONS:
            raise ValueError(f"variable {name!r}: unit {unit!r} is not in seavis_core.units")
        setattr(self, name, float(start))
        self._unit_of[name] = unit
        self.register_variable(
            Real(name, causality=causality, variability=variability, initial=initial, description=description)
        )

    def add_input(self, name, unit, description, start=0.0):
        """Declare a continuous ``Real`` input (SI ``unit``)."""
        self._real(name, unit, description, start, Fmi2Causality.input, Fmi2Variability.continuous, None)

    def add_output(self, name, unit, description, start=0.0, discrete=False):
        """Declare a ``Real`` output with ``initial="exact"``."""
        variability = Fmi2Variability.discrete if discrete else Fmi2Variability.continuous
        self._real(name, unit, description, start, Fmi2Causality.output, variability, Fmi2Initial.exact)

    def add_parameter(self, name, unit, description, start):
        """Declare a fixed ``Real`` parameter (set before initialisation)."""
        self._real(name, unit, description, start, Fmi2Causality.parameter, Fmi2Variability.fixed, Fmi2Initial.exact)

    def add_string_parameter(self, name, description, start):
        """Declare a fixed ``String`` parameter."""
        setattr(self, name, str(start))
        self.register_variable(
            String(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                   initial=Fmi2Initial.exact, description=description)
        )

    # -- lifecycle -----------------------------------------------------------
    def build_core(self):
        """Create the FMI-agnostic core from the parameter values (subclass)."""
        raise NotImplementedError

    def exit_initialization_mode(self):
        # Build here, not in __init__, so that parameters set by the master are used;
        # a bad value fails initialisation with a message that names the parameter.
        try:
            self.build_core()
        except ParameterError as error:
            self.log(f"{self.__class__.__name__} '{self.instance_name}': {error}", status=3, category="logStatusError")
            raise

    # -- model description ---------------------------------------------------
    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        used_units = sorted(set(self._unit_of.values()))
        if used_units:
            definitions = Element("UnitDefinitions")
            for unit in used_units:
                exponents, display_units = UNIT_DEFINITIONS[unit]
                unit_node = SubElement(definitions, "Unit", name=unit)
                SubElement(unit_node, "BaseUnit", {k: repr(v) if isinstance(v, float) else str(v)
                                                   for k, v in exponents.items()})
                for display_name, factor, offset in display_units:
                    attributes = {"name": display_name, "factor": repr(factor)}
                    if offset:
                        attributes["offset"] = repr(offset)
                    SubElement(unit_node, "DisplayUnit", attributes)
            position = list(root).index(root.find("CoSimulation")) + 1
            root.insert(position, definitions)
        for variable in root.find("ModelVariables"):
            unit = self._unit_of.get(variable.get("name"))
            real = variable.find("Real")
            if unit is None or real is None:
                continue
            real.set("unit", unit)
            if unit in DEFAULT_DISPLAY_UNIT:
                real.set("displayUnit", DEFAULT_DISPLAY_UNIT[unit])
        return root
