"""Test FMU ``SetCount``: passes ``u`` through to ``y`` and counts the ``fmi2SetReal`` calls it receives.

Shows which inputs a master actually sets (tests/test_native_loop.py: the C
loop leaves out a set whose values are bit for bit those last given).
Written directly against pythonfmu's API, independent of the project's slave kit.
"""

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class SetCount(Fmi2Slave):
    description = "y = u; sets = number of fmi2SetReal calls so far"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.sets = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="any input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.discrete, description="u during the last step"))
        self.register_variable(Real("sets", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.discrete,
                                    description="fmi2SetReal calls received so far"))

    def set_real(self, vrs, values):
        self.sets += 1.0
        return super().set_real(vrs, values)

    def do_step(self, current_time, step_size):
        self.y = self.u
        return True
