"""Test FMU ``Feedthrough``: y = 2 u read straight from the input (direct feedthrough); z = u as of the last step."""

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class Feedthrough(Fmi2Slave):
    description = "y = 2 u at any time (direct feedthrough); z = the input during the last step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.z = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="any input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.continuous, getter=lambda: 2.0 * self.u,
                                    description="twice the input, without a step"))
        self.register_variable(Real("z", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.discrete, description="the input of the last step"))

    def do_step(self, current_time, step_size):
        self.z = self.u
        return True
