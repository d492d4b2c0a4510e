"""The fixed-step multi-rate algorithm in plain Python: the specification, and the loop where the C one is not.

It says what the C loop (:mod:`.native_loop`) does, one base step at a time
(libcosim's ``fixed_step_algorithm::do_step``); both give bit-identical results
(``tests/test_reference_algorithm.py``, ``tests/test_native_loop.py``).
:class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm` runs this step
where the C loop is not built or is switched off. The tick times are here:
``t0 + k·h`` as ``(N0 + k·D) / 10^p`` in integers when ``t0`` and ``h`` have at
most 12 decimals (the exact decimal ``t0 + k·h``, correctly rounded: the same
values as ``round(t0 + k·h, 12)`` below 4096 s, and still exact beyond, where
``round`` can no longer round to 1e-12 s); otherwise ``round(t0 + k·h, 12)``.
"""

from decimal import Decimal

from ..model.experiment import TIME_DECIMALS


def decimal_ticks(start_time, base_step):
    """``(N0, D, 10**p)`` with ``t0 = N0/10**p`` and ``h = D/10**p`` exactly as written (``repr``), or None.

    None when either has more than :data:`TIME_DECIMALS` decimals or is not finite.
    """
    scaled = []
    try:
        values = [Decimal(repr(float(start_time))), Decimal(repr(float(base_step)))]
    except (TypeError, ValueError):
        return None
    if not all(v.is_finite() for v in values):
        return None
    places = max(0, *(-v.as_tuple().exponent for v in values))
    if places > TIME_DECIMALS:
        return None
    for value in values:
        scaled.append(int(value.scaleb(places)))
    return scaled[0], scaled[1], 10 ** places


def tick_time(ticks, start_time, base_step, tick):
    """``t0 + tick·h`` [s]: exact decimal arithmetic with ``ticks`` (:func:`decimal_ticks`), else rounded to 1e-12 s."""
    if ticks is not None:
        n0, d, p = ticks
        return (n0 + tick * d) / p
    return round(start_time + tick * base_step, TIME_DECIMALS)


class ReferenceAlgorithm:
    """Steps ``slaves`` at their own rates on a common base step (the interface FixedStepAlgorithm extends).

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

    #: What ``run.json`` records as the tick loop (``master.step_loop``).
    step_loop = "python"

    def __init__(self, slaves, decimations, exchange, base_step, start_time):
        self.slaves, self.decimations, self.exchange = slaves, decimations, exchange
        self.base_step, self.start_time = base_step, start_time
        self.ticks = decimal_ticks(start_time, base_step)
        self.tick = 0

    def time_at(self, tick):
        """``t0 + tick·h`` [s] (:func:`tick_time`)."""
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
