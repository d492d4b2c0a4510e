"""The fixed-step multi-rate algorithm in plain Python: the specification the compiled one is tested against.

:class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm` compiles the same
schedule into straight-line code for speed; this one says what that code
does, one base step at a time (libcosim's ``fixed_step_algorithm::do_step``).
Both produce bit-identical results (``tests/test_reference_algorithm.py``).
"""

from .fixed_step import decimal_ticks, tick_time


class ReferenceAlgorithm:
    """Steps ``slaves`` at their own rates on a common base step (same interface as FixedStepAlgorithm).

    Parameters
    ----------
    slaves : list of FmuSlave
        In the SSD's order.
    decimations : list of int
        Each slave's step in base steps (``n``): it steps at ticks ``k`` with ``k % n == 0``.
    exchange : list of list of tuple
        For slave ``i``, the ``(source slave, source output index, input index)`` that feed its inputs.
    base_step, start_time : float
        Seconds.
    """

    def __init__(self, slaves, decimations, exchange, base_step, start_time):
        self.slaves, self.decimations, self.exchange = slaves, decimations, exchange
        self.base_step, self.start_time = base_step, start_time
        self.ticks = decimal_ticks(start_time, base_step)
        self.tick = 0

    def time_at(self, tick):
        """``t0 + tick·h`` [s], as the compiled algorithm computes it."""
        return tick_time(self.ticks, self.start_time, self.base_step, tick)

    def initialize_outputs(self):
        for slave in self.slaves:
            slave.get_outputs()

    def feed_inputs(self, index):
        """Copy the current outputs into slave ``index``'s inputs and pass them to the FMU."""
        slave = self.slaves[index]
        for source, output, input_index in self.exchange[index]:
            slave.input_values[input_index] = self.slaves[source].output_values[output]
        slave.set_inputs()

    def step(self):
        """Advance one base step; return the new time."""
        k = self.tick
        t = self.time_at(k)
        due = [i for i, n in enumerate(self.decimations) if k % n == 0]
        for i in due:  # 1. inputs from the outputs as they are at t_k (Jacobi)
            self.feed_inputs(i)
        for i in due:  # 2. step from t_k to the slave's next point t_{k+n}
            n = self.decimations[i]
            self.slaves[i].do_step(t, self.time_at(k + n) - t)
        for i in due:  # 3. outputs into the buffers the next tick reads
            self.slaves[i].get_outputs()
        self.tick = k + 1
        return self.time_at(k + 1)
