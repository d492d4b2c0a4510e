"""Test FMU ``OddNames``: an input and outputs whose names hold what breaks careless files.

Output ``k`` (1, 2, ...) is ``k`` times the input ``u, v`` plus the time, so
a results table read back can be checked column by column. The names hold a
comma, quotes, HTML, a dollar (matplotlib mathtext), dots, non-ASCII letters,
a line break and a leading underscore.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

NAMES = ["a,b", 'say "hi"', "<b>bold</b>&amp;", "cost$1$", "a.b.c", "Größe_µ", "two\nlines", "_hidden"]


class OddNames(Fmi2Slave):
    description = "Outputs with hostile names"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.u = 0.0
        self.register_variable(Real("u, v", causality=Fmi2Causality.input, description="input",
                                    getter=lambda: self.u, setter=self._set_u), nested=False)
        for index, name in enumerate(NAMES, start=1):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        description=f"{index} u + t <{index}>",
                                        getter=lambda k=index: k * self.u + self.time), nested=False)

    def _set_u(self, value):
        self.u = value

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        return True
