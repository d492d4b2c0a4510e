"""Test FMU ``Stamp``: outputs the time its last step ended, the input it stepped with, and the step's times.

Chained fast -> slow -> fast, it shows exactly when a master hands a value
from one component to the next, and which ``currentCommunicationPoint`` and
``communicationStepSize`` it passes (tests/test_interop_libcosim.py). Written
directly against pythonfmu's API, independent of the project's slave kit.
"""

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class Stamp(Fmi2Slave):
    description = "y = end time of the last step; u_seen = the input during that step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.u_seen = 0.0
        self.t = 0.0
        self.dt = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="any input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.discrete,
                                    description="current_time + step_size of the last step (0 before the first)"))
        self.register_variable(Real("u_seen", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.discrete,
                                    description="the value of u during the last step"))
        self.register_variable(Real("t", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.discrete,
                                    description="currentCommunicationPoint of the last step"))
        self.register_variable(Real("dt", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.discrete,
                                    description="communicationStepSize of the last step"))

    def do_step(self, current_time, step_size):
        self.u_seen = self.u
        self.y = current_time + step_size
        self.t = current_time
        self.dt = step_size
        return True
