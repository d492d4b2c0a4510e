"""Test FMU ``Faulty``: a pass-through that fails on purpose at ``fail_at``.

``mode`` 1: ``do_step`` raises; 2: ``do_step`` returns False (fmi2Discard /
error status); 3: the output becomes NaN; 4: the output becomes +inf;
5: sleeps ``hang_seconds`` once (for interrupt tests). Before ``fail_at`` it
copies ``u`` to ``y``.
"""

import math
import time

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class Faulty(Fmi2Slave):
    description = "Pass-through that fails deliberately (test FMU)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.fail_at = 1.0
        self.mode = 1.0
        self.hang_seconds = 30.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    variability=Fmi2Variability.continuous, description="output"))
        for name, text in (("fail_at", "time of the failure [s]"), ("mode", "1 raise, 2 return False, 3 NaN, 4 inf, 5 hang"),
                           ("hang_seconds", "how long mode 5 sleeps [s]")):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.exact, description=text))

    def do_step(self, current_time, step_size):
        if current_time + 1e-12 < self.fail_at:
            self.y = self.u
            return True
        mode = int(self.mode)
        if mode == 1:
            raise RuntimeError(f"deliberate failure at t={current_time}")
        if mode == 2:
            return False
        if mode == 3:
            self.y = math.nan
        elif mode == 4:
            self.y = math.inf
        elif mode == 5:
            time.sleep(self.hang_seconds)
            self.mode = 0.0
        self.y = self.y if mode in (3, 4) else self.u
        return True
