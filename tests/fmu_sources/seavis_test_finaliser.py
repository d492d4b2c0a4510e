"""Test FMU ``Finaliser``: a first-order lag whose instantiation, like a binary that corrupts the process on its
way out, makes the C library abort the process (SIGABRT, exit 134) when it exits normally.

It stands for an FMU of another tool that breaks the process's teardown after every result has been written:
``tests/test_hardening_exit.py`` shows that the command line and the FMU probe still end with their own exit
status (they end with ``os._exit``, which skips the C library's exit handlers and the interpreter's
finalisation; docs/ARCHITECTURE.md, "Where the master ends a process with os._exit"), while a host that exits
normally is aborted. pythonfmu's builder instantiates the class to describe it as ``dummyInstance``: that
instance leaves the process alone.
"""

import ctypes
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


def abort_at_exit():
    """Register ``abort`` with the C library's exit handlers (run by ``exit``, not by ``_exit``)."""
    libc = ctypes.CDLL("libc.so.6")
    libc.__cxa_atexit(ctypes.cast(libc.abort, ctypes.c_void_p), None, None)


class Finaliser(Fmi2Slave):
    description = "First-order lag y' = (u - y)/tau whose instances abort their host when it exits normally"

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
        if kwargs.get("instance_name") != "dummyInstance":
            abort_at_exit()

    def do_step(self, current_time, step_size):
        self.y = self.u + (self.y - self.u) * math.exp(-step_size / self.tau)
        return True
