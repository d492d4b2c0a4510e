"""Test FMU ``Counter``: an Integer counter with a Boolean flag, reset by a Boolean input.

Every step adds ``increment`` to ``count``, or sets it to 0 when the input
``reset`` is true; ``odd`` says whether ``count`` is odd and ``level`` is
``0.5 * count``; once ``count`` has reached ``fail_reading_at`` (when it is
not negative), reading its Integers fails (``fmi2GetInteger`` returns an
error); ``label`` is a String output (which a master that exchanges
no String must refuse to connect). With ``Gate`` (seavis_test_gate.py) it makes a system whose
Integer and Boolean connections change its results (tests/test_integer_boolean.py).
Written directly against pythonfmu's API, independent of the project's slave kit.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String


class Counter(Fmi2Slave):
    description = "count += increment each step (0 after a reset); odd = count is odd; level = count / 2"
    #: Instances alive in this interpreter (pythonfmu runs the slave in the master's process): a test
    #: reads it to see that a master freed every instance it made (fmi2FreeInstance drops the object).
    live = 0

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        Counter.live += 1
        self.increment = 1
        self.fail_reading_at = -1
        self.reset = False
        self.count = 0
        self.odd = False
        self.level = 0.0
        self.label = "counter"
        self.register_variable(Integer("increment", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                                       description="added to count every step"))
        self.register_variable(Integer("fail_reading_at", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                                       description="fmi2GetInteger fails from this count on (negative: never)"))
        self.register_variable(Boolean("reset", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete,
                                       description="count becomes 0 in a step that starts with this true"))
        self.register_variable(Integer("count", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description="the counter"))
        self.register_variable(Boolean("odd", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description="whether count is odd"))
        self.register_variable(Real("level", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                    initial=Fmi2Initial.exact, description="count / 2"))
        self.register_variable(String("label", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                      initial=Fmi2Initial.exact, description="a name"))

    def __del__(self):
        Counter.live -= 1

    def get_integer(self, vrs):
        if 0 <= self.fail_reading_at <= self.count:
            raise RuntimeError(f"deliberate failure reading the count {self.count}")
        return super().get_integer(vrs)

    def do_step(self, current_time, step_size):
        self.count = 0 if self.reset else self.count + self.increment
        self.odd = self.count % 2 == 1
        self.level = 0.5 * self.count
        return True
