"""The fixed-step, multi-rate co-simulation algorithm (libcosim's model).

Time advances in base steps ``h`` (the SSD's ``osp:FixedStepAlgorithm``).
Each slave has a decimation factor ``n = step_size / h`` (its
``osp:StepSizeHint``, a whole multiple of ``h``) and steps at base ticks
``k`` with ``k % n == 0``, over ``n·h``. Between its steps a slave's outputs
hold. Order of exchange at every base tick ``k`` (time ``t_k = t0 + k·h``):

1. every slave due at ``k`` receives its inputs from the output buffers as
   they are at ``t_k`` (outputs of the previous exchange: a Jacobi scheme);
2. every due slave steps from ``t_k``;
3. the outputs of the slaves that stepped are read into the buffers, which
   the next tick's inputs see.

So a value computed in step ``k`` reaches its consumers at tick ``k + 1``.
The order in which slaves are visited is the SSD's component order; with the
Jacobi scheme it does not change the results. Times are computed as
``t0 + k·h`` (rounded to 1e-12 s), never accumulated, so they do not drift.
"""

import math

from .errors import InputError, Problem

#: Relative tolerance when checking that a step size is a multiple of the base step.
MULTIPLE_TOLERANCE = 1e-9


def decimation_factor(step_size, base_step, where="", element=""):
    """``step_size / base_step`` as a whole number ≥ 1, or an :class:`InputError`."""
    if step_size is None:
        return 1
    ratio = step_size / base_step
    factor = round(ratio)
    if factor < 1 or abs(ratio - factor) > MULTIPLE_TOLERANCE * max(1.0, ratio):
        raise InputError([Problem(where, element,
                                  f"step size {step_size!r} s is not a whole multiple of the base step "
                                  f"{base_step!r} s; use a multiple such as {max(1, factor) * base_step:g}")])
    return factor


class FixedStepAlgorithm:
    """Steps a list of slaves at their own rates on a common base step.

    Parameters
    ----------
    slaves : list of FmuSlave
        In a fixed order (the SSD's).
    decimations : list of int
        Steps per slave, in base steps.
    exchange : list of list of tuple
        For slave ``i``, the ``(source_slave_index, source_output_index,
        input_index)`` triples that feed its inputs.
    base_step, start_time : float
        Seconds.
    """

    def __init__(self, slaves, decimations, exchange, base_step, start_time):
        self.slaves = slaves
        self.decimations = decimations
        self.base_step = base_step
        self.start_time = start_time
        # Precomputed plan: per slave, (input buffer, [(source buffer, source index, input index)]).
        self._plan = [
            (slave, decimation, decimation * base_step, slave.input_values,
             tuple((slaves[src].output_values, src_index, dst_index) for src, src_index, dst_index in feeds))
            for slave, decimation, feeds in zip(slaves, decimations, exchange)
        ]
        # Which slaves are due, for each phase of the rate pattern (no per-step tests).
        period = 1
        for decimation in decimations:
            period = period * decimation // math.gcd(period, decimation)
        self._schedule = [tuple(entry for entry in self._plan if phase % entry[1] == 0) for phase in range(period)]
        self._period = period
        self.tick = 0

    def time_at(self, tick):
        """Simulation time of base tick ``tick`` [s]."""
        return round(self.start_time + tick * self.base_step, 12)

    def initialize_outputs(self):
        """Read every slave's outputs once after initialisation."""
        for slave in self.slaves:
            slave.get_outputs()

    def feed_inputs(self, index):
        """Copy the current outputs into slave ``index``'s inputs and pass them to the FMU."""
        slave, _, _, inputs, feeds = self._plan[index]
        for source, source_index, input_index in feeds:
            inputs[input_index] = source[source_index]
        slave.set_inputs()

    def step(self):
        """Advance one base step; return the new time."""
        k = self.tick
        t = round(self.start_time + k * self.base_step, 12)
        due = self._schedule[k % self._period]
        for _, _, _, inputs, feeds in due:
            for source, source_index, input_index in feeds:
                inputs[input_index] = source[source_index]
        for slave, _, step_size, _, _ in due:
            slave.set_inputs()
            slave.do_step(t, step_size)
        for entry in due:
            entry[0].get_outputs()
        self.tick = k + 1
        return self.time_at(k + 1)
