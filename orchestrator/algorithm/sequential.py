"""The fixed-step multi-rate algorithm with a sequential (Gauss-Seidel) exchange, in a declared order.

:class:`~orchestrator.algorithm.reference.ReferenceAlgorithm` exchanges
Jacobi: every slave due at tick ``k`` reads the outputs as they were at
``t_k``, so a value reaches its consumer one base step after it was computed.
A system that declares a step order (``System.step_order``; in an SSP, this
master's annotation, :mod:`orchestrator.ssp.exchange_order`) is stepped one
slave at a time in that order instead, each one's inputs taken from the
outputs as they are at that moment: a slave reads the outputs its
predecessors in the order produced in this very tick, and its successors'
from the tick before. That is how a script that simulates a feedback loop in
sequence within each tick does it (read the plant's state, compute the
command, move the actuators, integrate the plant with their new positions).

It runs in Python only, one base step per call: the systems that declare an
order are short runs that reproduce such a script, so the C tick loop is not
needed for them (docs/MASTER.md, "Order of exchange").
"""

from .reference import ReferenceAlgorithm


class SequentialAlgorithm(ReferenceAlgorithm):
    """Steps ``slaves`` one after another in ``order`` at their own rates (the interface of ReferenceAlgorithm).

    Parameters
    ----------
    slaves, decimations, exchange, base_step, start_time
        As for :class:`~orchestrator.algorithm.reference.ReferenceAlgorithm`.
    order : sequence of int
        The slaves' indices in the order they step each base tick, every slave once.
    step_loop : {None, "python"}
        Accepted for the interface of :class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm`: there is no other loop.
    """

    def __init__(self, slaves, decimations, exchange, base_step, start_time, order, step_loop=None):
        if sorted(order) != list(range(len(slaves))):
            raise ValueError(f"the step order {list(order)} does not name each of the {len(slaves)} slaves once")
        if step_loop not in (None, self.step_loop):
            raise ValueError(f"the sequential exchange runs in the Python loop only, not the {step_loop} loop")
        super().__init__(slaves, decimations, exchange, base_step, start_time)
        self.order = tuple(order)

    def step(self):
        """Advance one base step; return the new time."""
        k = self.tick
        t = self.time_at(k)
        for i in self.order:
            n = self.decimations[i]
            if k % n:
                continue  # a slow slave's outputs hold between its steps
            self.feed_inputs(i)  # 1. inputs from the outputs as they are now (Gauss-Seidel)
            self.slaves[i].do_step(t, self.time_at(k + n) - t)  # 2. from t_k to its next point t_{k+n}
            self.slaves[i].get_outputs()  # 3. at once: the slaves after it in the order read them this tick
        self.tick = k + 1
        return self.time_at(k + 1)
