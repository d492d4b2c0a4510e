"""Test FMU ``Lag``: a first-order lag y' = (u − y)/tau, discretised exactly per step.

Used by tests (a replaceable, independent component) and by the benchmarks
(the standard chain of trivial FMUs). Written directly against pythonfmu's API,
independent of the project's slave kit.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class Lag(Fmi2Slave):
    description = "First-order lag y' = (u - y)/tau"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.tau = 0.1
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.continuous, description="output"))
        self.register_variable(Real("tau", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    initial=Fmi2Initial.exact, description="time constant [s]"))

    def do_step(self, current_time, step_size):
        self.y = self.u + (self.y - self.u) * math.exp(-step_size / self.tau)
        return True
