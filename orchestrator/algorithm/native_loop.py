"""The tick loop in C (``orchestrator/algorithm/tickloop.c``): the same FMI calls as the reference step.

:class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm` advances a block of base
ticks with one call into :class:`NativeTicks` when the extension is built
(``pip install -e .`` compiles it; the Makefile's set-up does). Inside, per
tick, the C loop makes exactly the calls of
:meth:`ReferenceAlgorithm.step <orchestrator.algorithm.reference.ReferenceAlgorithm.step>`, in the
same order and with the same arguments (leaving out an ``fmi2Set*`` whose values were all given
before): connected inputs copied from the packed output buffers, ``fmi2SetReal`` and ``fmi2DoStep(t_k, t_{k+n} − t_k)``
for every due slave, then ``fmi2GetReal`` and a NaN/infinity check of every
due slave's outputs (and ``fmi2Set/GetInteger``, ``fmi2Set/GetBoolean`` for
a slave's Integer and Boolean values, one call per :class:`~orchestrator.fmi.slave.ValueGroup`
of :attr:`FmuSlave.calls <orchestrator.fmi.slave.FmuSlave.calls>`). The numbers the loop and
Python share (``MAX_PROCESSES``, the ``KIND_*`` of a group, the ``CALL_*`` of
a failed call and their FMI names, ``CALL_NAMES``) come from the C module. The time points come from
:meth:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm.time_at`, computed in Python
as before, so every value passed to an FMU is the same double:
``tests/test_native_loop.py`` checks results bit for bit against the plain reference loop,
a block of base steps per call and one.

The FMUs are called through their exported ``fmi2*`` functions (the pointers
ctypes resolved), so nothing bypasses the FMI C interface; the loop holds the
GIL, as ``ctypes.PyDLL`` calls do (pythonfmu FMUs run Python inside each call).
"""

import ctypes
import math
import os
from array import array

from . import process_split
from ..errors import InputError, Problem, RunError

try:
    from . import tickloop
except ImportError:  # not compiled (a source tree without `pip install -e .`): the Python loop runs
    tickloop = None

#: Environment variable that, set to ``python``, makes every run use the Python tick loop.
LOOP_VARIABLE = "ORCHESTRATOR_STEP_LOOP"

#: What ``run.json`` calls each loop.
NATIVE, PYTHON = "native", "python"

#: Slices the first block is stepped in while the instances are timed for the split (see ``_timed_run``).
TIMED_SLICES = 4


def built():
    """Whether the extension ``orchestrator.algorithm.tickloop`` is compiled (``pip install -e .``)."""
    return tickloop is not None


def available():
    """Whether the C loop is built and not switched off by :data:`LOOP_VARIABLE`.

    Raises
    ------
    InputError
        :data:`LOOP_VARIABLE` is set to something other than ``native`` or ``python``.
    """
    chosen = os.environ.get(LOOP_VARIABLE, "")
    if chosen not in ("", NATIVE, PYTHON):
        raise InputError([Problem("os.environ", LOOP_VARIABLE, f"{chosen!r} is neither {NATIVE!r} nor {PYTHON!r}",
                                  f"unset it, or set it to {PYTHON!r} for the Python loop")])
    return built() and chosen != PYTHON


def _address(function):
    return ctypes.cast(function, ctypes.c_void_p).value


def _pointer(buffer):
    return ctypes.addressof(buffer) if buffer is not None and len(buffer) else None


#: The C loop's number for each kind of value group (``KIND_*`` of ``orchestrator/algorithm/tickloop.c``).
_KINDS = {"Real": "KIND_REAL", "Integer": "KIND_INTEGER", "Boolean": "KIND_BOOLEAN"}


def _groups(groups):
    """A slave's :class:`~orchestrator.fmi.slave.ValueGroup` s as the C loop reads them."""
    return [(_address(g.function), ctypes.addressof(g.refs), g.start, g.count, getattr(tickloop, _KINDS[g.kind]))
            for g in groups]


class NativeTicks:
    """A block of base ticks at a time through the C loop.

    Parameters
    ----------
    slaves : list of FmuSlave
        With their buffers packed (``FixedStepAlgorithm`` does this first).
    decimations : list of int
    exchange : list of list of tuple
        As for :class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm`.
    outputs : ctypes array of double or None
        All slaves' outputs side by side.
    stop : ctypes.c_char
        A flag: once set (non-zero), :meth:`run` returns after the tick in progress.
    processes : int
        How many processes step the instances (:mod:`orchestrator.algorithm.process_split`): with more than
        one, the first block runs here alone, timed, and the others are split after it.
    """

    def __init__(self, slaves, decimations, exchange, outputs, stop, processes=1):
        starts = [0]
        for slave in slaves:
            starts.append(starts[-1] + slave.n_outputs)
        specs = []
        for slave, decimation, feeds in zip(slaves, decimations, exchange):
            calls = slave.calls
            specs.append((
                _address(calls.do_step), calls.component, _pointer(slave.input_values), slave.n_inputs,
                _pointer(slave.output_values), slave.n_outputs, decimation,
                [(starts[source] + output, input_index) for source, output, input_index in feeds],
                _groups(calls.inputs), _groups(calls.outputs)))
        self.slaves = slaves
        self.max_decimation = max(decimations, default=1)
        self._period = math.lcm(*decimations) if decimations else 1  # ticks after which the rate pattern repeats
        self._stop = stop
        # The loop points into these: it keeps them (and the slaves' libraries) alive as long as it lives.
        keep = (slaves, outputs, stop, [(s.fmu, s.calls, s.input_values, s.output_values) for s in slaves])
        self._loop = tickloop.StepLoop(specs, _pointer(outputs), starts[-1], ctypes.addressof(stop), keep)
        self._n_outputs = starts[-1]
        if not 1 <= processes <= tickloop.MAX_PROCESSES:
            raise ValueError(f"the instances can be stepped by 1 to {tickloop.MAX_PROCESSES} processes, "
                             f"not {processes}")
        self.processes = min(int(processes), max(1, len(slaves)))
        self.split = None  # the ProcessSplit, once the first block has been timed

    def run(self, first_tick, ticks, time_at, rows):
        """Advance ``ticks`` base ticks from ``first_tick``; return ``(ticks done, RunError or None)``.

        ``rows`` (C-contiguous, ``ticks × (1 + outputs)`` doubles, or None)
        gets one row per completed tick: its end time, then every output.
        Fewer ticks are done when a failure ends the block (it is returned) or
        when the stop flag is set.
        """
        times = array("d", map(time_at, range(first_tick, first_tick + ticks + self.max_decimation + 1)))
        errors = {}
        if self.split is not None:
            (done, failed, call, status), errors = self.split.run(first_tick, ticks, times, rows)
        elif self.processes > 1:
            (done, failed, call, status), costs = self._timed_run(first_tick, ticks, times, rows)
            if costs is not None:  # not after a failure or a stop: the run ends there
                self._split(process_split.balance(costs, self.processes), first_tick + done, time_at)
        else:
            done, failed, call, status = self._loop.run(first_tick, ticks, times, rows)
        if -1 in errors:  # an exception raised inside an FMU's Python code in another process
            return done, RunError(errors[-1][0])
        if call == tickloop.CALL_PARTNER:
            return done, process_split.partner_error(self.split.processes, status)
        if failed < 0:
            return done, None
        if failed in errors:
            message, instance, variable = errors[failed]
            return done, RunError(message, instance=instance, variable=variable)
        return done, process_split.loop_failure(self.slaves[failed], call, status, times[done])

    def _timed_run(self, first_tick, ticks, times, rows):
        """The block in slices of whole rate periods, here, timing each instance's FMI calls.

        Returns the loop's result for the whole block and each instance's cost: its least
        time a tick over the slices of full length (a burst of the host's noise in one slice
        does not decide the split), or None when a failure or the stop flag ended the block.
        """
        length = max(self._period, ticks // TIMED_SLICES // self._period * self._period)
        done, costs = 0, None
        while done < ticks:
            n = min(length, ticks - done)
            self._loop.timing(True)
            part, failed, call, status = self._loop.run(first_tick + done, n, times[done:],
                                                        None if rows is None else rows[done:done + n])
            seconds = self._loop.timing(False)
            done += part
            if part < n or failed >= 0 or call or self._stop.value != b"\x00":
                return (done, failed, call, status), None
            per_tick = [s / n for s in seconds]
            if costs is None:
                costs = per_tick
            elif n == length:  # a shorter last slice may hold fewer of the slower instances' steps
                costs = [min(a, b) for a, b in zip(costs, per_tick)]
        return (done, -1, 0, 0), costs

    def _split(self, owners, next_tick, time_at):
        """Fork the other processes and give each its instances (all instances on one process: no split)."""
        if max(owners) == 0:
            self.processes = 1
            return
        self.split = process_split.ProcessSplit(self._loop, self.slaves, owners, next_tick, self._n_outputs,
                                                time_at, self.max_decimation)

    def instances_by_process(self):
        """The instance names each process stepped, the master's first (one list without a split)."""
        return self.split.instances() if self.split is not None else [[s.name for s in self.slaves]]

    def close(self):
        """End the other processes, if any (each terminates and frees the instances it stepped)."""
        if self.split is not None:
            self.split.close()

    @property
    def ticks_done(self):
        """Ticks completed by the last :meth:`run`, also when it raised."""
        return self._loop.ticks_done

