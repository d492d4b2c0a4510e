"""Scenario manipulators: changes applied to a running system (libcosim's concept).

A manipulator is given the execution once (:meth:`start`) and is then called
after every base step with the new time (:meth:`apply`), before the step's
row is recorded and before the next exchange, so what it changes is what the
next consumers see and what the results show.

:class:`Manipulator` is what an execution asks of one (a structural type: anything with these methods).
"""

from typing import Protocol


class Manipulator(Protocol):
    """Changes a running system between two base steps."""

    def start(self, execution) -> None:
        """Given the :class:`~orchestrator.run.execution.Execution` once, before the first step."""

    def apply(self, time: float) -> None:
        """Called after every base step with the new time [s], before its row is recorded."""


class OutputOverride:
    """From ``start_time`` on (until ``stop_time``), force an output to ``value``.

    Useful to inject a fault or a step without touching a model, e.g. hold
    a set-point output at 1.5 from t = 10 s.

    Parameters
    ----------
    instance, output : str
        Which output (``instance.output``).
    value : float
        The forced value, in the output's SI unit.
    start_time, stop_time : float
        Window in seconds; ``stop_time=None`` keeps it to the end.
    """

    def __init__(self, instance, output, value, start_time=0.0, stop_time=None):
        self.instance, self.output = instance, output
        self.value = float(value)
        self.start_time, self.stop_time = start_time, stop_time
        self._buffer = None

    def start(self, execution):
        from ..errors import InputError, Problem

        for slave in execution.slaves:
            if slave.name == self.instance and self.output in slave.output_names:
                self._buffer = slave.output_values
                self._index = slave.output_names.index(self.output)
                return
        raise InputError([Problem("manipulator", f"{self.instance}.{self.output}",
                                  "no such output in the system; name an instance.output of the results")])

    def apply(self, time):
        if time >= self.start_time and (self.stop_time is None or time < self.stop_time):
            self._buffer[self._index] = self.value
