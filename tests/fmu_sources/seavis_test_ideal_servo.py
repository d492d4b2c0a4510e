"""Test FMU ``IdealServo``: an independent stand-in for the ICD ``servos`` instance.

Three ideal rate-limited flap servos: each deflection moves towards its
(saturated) command at no more than ``max_rate``, with no dead zone, no inner
loop and no sampling -- the command is used at every step. It has exactly the
ICD connectors of ``servos`` (inputs ``u_port``, ``u_stbd``, ``u_tail`` in rad;
outputs ``delta_*`` in rad and ``pwm_*`` in %), with the units declared in the
model description, so it can replace ``Servos.fmu`` in any SeaVis system
(tests/test_replace_component.py, docs/INTEROP.md).

Written directly against pythonfmu's API (no SeaVis code): pythonfmu 0.7 cannot
declare units, so :meth:`IdealServo.to_xml` adds ``UnitDefinitions`` and the
``unit``/``displayUnit`` attributes itself.
"""

import math
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real

FLAPS = ("port", "stbd", "tail")
DEG = math.pi / 180.0

#: FMI 2.0 unit definitions: name -> (BaseUnit attributes, display units [(name, factor)]).
#: They must equal the other FMUs' definitions of the same names (the SSD declares each unit once).
UNITS = {
    "rad": ({"rad": "1"}, [("deg", repr(180.0 / math.pi))]),
    "rad/s": ({"rad": "1", "s": "-1"}, [("deg/s", repr(180.0 / math.pi))]),
    "%": ({"factor": "0.01"}, []),
}
DISPLAY = {"rad": "deg", "rad/s": "deg/s"}


class IdealServo(Fmi2Slave):
    description = "Ideal rate-limited flap servos (ICD 'servos' connectors), command used at every step"
    author = "SeaVis test suite"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._units = {}
        self.max_rate = 12.0 * DEG
        self.limit = 20.0 * DEG
        self._declare("max_rate", "rad/s", Fmi2Causality.parameter, "largest flap rate")
        self._declare("limit", "rad", Fmi2Causality.parameter, "command and travel limit (symmetric)")
        for flap in FLAPS:
            setattr(self, f"u_{flap}", 0.0)
            self._declare(f"u_{flap}", "rad", Fmi2Causality.input, f"commanded {flap} deflection")
        for flap in FLAPS:
            setattr(self, f"delta_{flap}", 0.0)
            self._declare(f"delta_{flap}", "rad", Fmi2Causality.output, f"actual {flap} deflection")
        for flap in FLAPS:
            setattr(self, f"pwm_{flap}", 0.0)
            self._declare(f"pwm_{flap}", "%", Fmi2Causality.output,
                          f"{flap} rate as a signed percentage of max_rate (0 when holding)")

    def _declare(self, name, unit, causality, description):
        self._units[name] = unit
        if causality == Fmi2Causality.parameter:
            variable = Real(name, causality=causality, variability=Fmi2Variability.fixed,
                            initial=Fmi2Initial.exact, description=description)
        elif causality == Fmi2Causality.output:
            variable = Real(name, causality=causality, variability=Fmi2Variability.continuous,
                            initial=Fmi2Initial.exact, description=description)
        else:
            variable = Real(name, causality=causality, description=description)
        self.register_variable(variable)

    def do_step(self, current_time, step_size):
        largest = self.max_rate * step_size
        for flap in FLAPS:
            target = min(max(getattr(self, f"u_{flap}"), -self.limit), self.limit)
            angle = getattr(self, f"delta_{flap}")
            move = min(max(target - angle, -largest), largest)
            setattr(self, f"delta_{flap}", angle + move)
            setattr(self, f"pwm_{flap}", 100.0 * move / largest if largest > 0 else 0.0)
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        definitions = Element("UnitDefinitions")
        for name in sorted(set(self._units.values())):
            base, displays = UNITS[name]
            unit = SubElement(definitions, "Unit", name=name)
            SubElement(unit, "BaseUnit", base)
            for display, factor in displays:
                SubElement(unit, "DisplayUnit", name=display, factor=factor)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
        for variable in root.find("ModelVariables"):
            unit = self._units.get(variable.get("name"))
            real = variable.find("Real")
            if unit is not None and real is not None:
                real.set("unit", unit)
                if unit in DISPLAY:
                    real.set("displayUnit", DISPLAY[unit])
        return root
