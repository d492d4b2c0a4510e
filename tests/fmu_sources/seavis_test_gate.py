"""Test FMU ``Gate``: reads an Integer, a Boolean and a Real input, answers with each type.

Every step: ``overflow`` = ``count_in >= limit`` (a Boolean output, e.g. fed
back into ``Counter.reset``), ``doubled`` = ``2 * count_in`` (Integer),
``signed`` = ``level_in`` when ``flag_in`` (negated when ``invert``) else
``-level_in``, and the Reals ``seen_count`` and ``seen_flag`` repeat the
Integer and Boolean inputs, so that a master that records only Reals
(libcosim through interop) shows what it exchanged. ``label_in`` is
a String input.
Written directly against pythonfmu's API, independent of the project's slave kit.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String


class Gate(Fmi2Slave):
    description = "overflow = count_in >= limit; doubled = 2 count_in; signed = +-level_in by flag_in"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.limit = 5
        self.invert = False
        self.count_in = 0
        self.flag_in = False
        self.level_in = 0.0
        self.label_in = ""
        self.overflow = False
        self.doubled = 0
        self.signed = 0.0
        self.seen_count = 0.0
        self.seen_flag = 0.0
        self.register_variable(Integer("limit", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                       initial=Fmi2Initial.exact, description="overflow from this count on"))
        self.register_variable(Boolean("invert", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                       initial=Fmi2Initial.exact, description="negate flag_in"))
        self.register_variable(Integer("count_in", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete,
                                       description="a count"))
        self.register_variable(Boolean("flag_in", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete,
                                       description="a flag"))
        self.register_variable(Real("level_in", causality=Fmi2Causality.input, description="a level"))
        self.register_variable(String("label_in", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete,
                                      description="a name"))
        self.register_variable(Boolean("overflow", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete, initial=Fmi2Initial.exact,
                                       description="count_in >= limit"))
        self.register_variable(Integer("doubled", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description="2 count_in"))
        for name, text in (("signed", "level_in if the flag is true, else -level_in"),
                           ("seen_count", "count_in as a Real"), ("seen_flag", "the flag as a Real (1 or 0)")):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                        initial=Fmi2Initial.exact, description=text))

    def do_step(self, current_time, step_size):
        flag = self.flag_in != self.invert
        self.overflow = self.count_in >= self.limit
        self.doubled = 2 * self.count_in
        self.signed = self.level_in if flag else -self.level_in
        self.seen_count = float(self.count_in)
        self.seen_flag = 1.0 if flag else 0.0
        return True
