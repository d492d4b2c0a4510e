"""The tick loop in C (``orchestrator/tickloop.c``): the same FMI calls as the compiled Python step.

:class:`~orchestrator.algorithm.FixedStepAlgorithm` advances a block of base
ticks with one call into :class:`NativeTicks` when the extension is built
(``pip install -e .`` compiles it; the Makefile's set-up does). Inside, per
tick, the C loop makes exactly the calls of the Python step function, in the
same order and with the same arguments: connected inputs copied from the
packed output buffers, ``fmi2SetReal`` and ``fmi2DoStep(t_k, t_{k+n} − t_k)``
for every due slave, then ``fmi2GetReal`` and a NaN/infinity check of every
due slave's outputs. The time points come from
:meth:`~orchestrator.algorithm.FixedStepAlgorithm.time_at`, computed in Python
as before, so every value passed to an FMU is the same double:
``tests/test_native_loop.py`` checks results bit for bit against the Python
loop and the plain reference loop.

The FMUs are called through their exported ``fmi2*`` functions (the pointers
ctypes resolved), so nothing bypasses the FMI C interface; the loop holds the
GIL, as ``ctypes.PyDLL`` calls do (pythonfmu FMUs run Python inside each call).
"""

import ctypes
import os
from array import array

from .errors import RunError

try:
    from . import tickloop
except ImportError:  # not compiled (a source tree without `pip install -e .`): the Python loop runs
    tickloop = None

#: Environment variable that, set to ``python``, makes every run use the Python tick loop.
LOOP_VARIABLE = "ORCHESTRATOR_STEP_LOOP"

#: What ``run.json`` calls each loop.
NATIVE, PYTHON = "native", "python"


def available():
    """Whether the C loop is built and not switched off by :data:`LOOP_VARIABLE`."""
    return tickloop is not None and os.environ.get(LOOP_VARIABLE, NATIVE) != PYTHON


def _address(function):
    return ctypes.cast(function, ctypes.c_void_p).value


def _pointer(buffer):
    return ctypes.addressof(buffer) if buffer is not None and len(buffer) else None


class NativeTicks:
    """A block of base ticks at a time through the C loop.

    Parameters
    ----------
    slaves : list of FmuSlave
        With their buffers packed (``FixedStepAlgorithm`` does this first).
    decimations : list of int
    exchange : list of list of tuple
        As for :class:`~orchestrator.algorithm.FixedStepAlgorithm`.
    outputs : ctypes array of double or None
        All slaves' outputs side by side.
    stop : ctypes.c_char
        A flag: once set (non-zero), :meth:`run` returns after the tick in progress.
    """

    def __init__(self, slaves, decimations, exchange, outputs, stop):
        starts = [0]
        for slave in slaves:
            starts.append(starts[-1] + slave._n_outputs)
        specs = []
        for slave, decimation, feeds in zip(slaves, decimations, exchange):
            specs.append((
                _address(slave._set_real), _address(slave._do_step), _address(slave._get_real),
                slave._component, _pointer(slave._input_refs), _pointer(slave.input_values), slave._n_inputs,
                _pointer(slave._output_refs), _pointer(slave.output_values), slave._n_outputs, decimation,
                [(starts[source] + output, input_index) for source, output, input_index in feeds]))
        self.slaves = slaves
        self.max_decimation = max(decimations, default=1)
        # The loop points into these: it keeps them (and the slaves' libraries) alive as long as it lives.
        keep = (slaves, outputs, stop, [(s.fmu, s._input_refs, s.input_values, s._output_refs, s.output_values)
                                  for s in slaves])
        self._loop = tickloop.StepLoop(specs, _pointer(outputs), starts[-1], ctypes.addressof(stop), keep)

    def run(self, first_tick, ticks, time_at, rows):
        """Advance ``ticks`` base ticks from ``first_tick``; return ``(ticks done, RunError or None)``.

        ``rows`` (C-contiguous, ``ticks × (1 + outputs)`` doubles, or None)
        gets one row per completed tick: its end time, then every output.
        Fewer ticks are done when a failure ends the block (it is returned) or
        when the stop flag is set.
        """
        times = array("d", map(time_at, range(first_tick, first_tick + ticks + self.max_decimation + 1)))
        done, failed, call, status = self._loop.run(first_tick, ticks, times, rows)
        if failed < 0:
            return done, None
        slave = self.slaves[failed]
        try:
            if call == 4:
                slave._raise_non_finite()
            name = {1: "fmi2SetReal", 2: "fmi2DoStep", 3: "fmi2GetReal"}[call]
            slave._fail(name, status, times[done] if call == 2 else None)
        except RunError as error:
            return done, error
        raise AssertionError(f"the C loop stopped at {slave.name} without a failure to report")  # pragma: no cover

    @property
    def ticks_done(self):
        """Ticks completed by the last :meth:`run`, also when it raised."""
        return self._loop.ticks_done


def format_rows(rows):
    """CSV bytes of a 2-D block of floats, ``repr`` text: :func:`orchestrator.observers.format_rows`, in C."""
    rows = rows if rows.flags.c_contiguous else rows.copy()
    n_rows, width = rows.shape
    return tickloop.format_rows(rows, n_rows, width)
