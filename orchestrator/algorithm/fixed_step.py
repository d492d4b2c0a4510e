"""The fixed-step, multi-rate co-simulation algorithm (libcosim's model).

Time advances in base steps ``h`` (the SSD's ``osp:FixedStepAlgorithm``).
Each slave has a decimation factor ``n = step_size / h`` (its
``osp:StepSizeHint``, a whole multiple of ``h``) and steps at base ticks
``k`` with ``k % n == 0``, over ``t_{k+n} − t_k`` (about ``n·h``; the
difference of the rounded time points, so that ``t_k + dt`` is exactly the
next point, as libcosim does). Between its steps a slave's outputs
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

Speed
-----
The per-tick work is compiled once, in the constructor, into one plain Python
function (:attr:`FixedStepAlgorithm.source` shows its text): for each group of
ticks with the same due slaves, straight-line code that copies every connected
value between the ctypes buffers, calls ``fmi2SetReal``/``fmi2DoStep``/
``fmi2GetReal`` of every due slave directly on its preallocated arrays (one
call per slave, all value references at once), and checks each status and the
outputs for NaN/infinity. No loops, dictionary look-ups, method calls or
allocations remain per tick besides the FMI calls themselves (see
docs/PERFORMANCE.md). A slave that exchanges Integer or Boolean values is
set and read through its own ``set_inputs``/``get_outputs`` instead (one
``fmi2Set*``/``fmi2Get*`` per FMI type, converting between doubles and C ints).
Times are ``(N0 + k·D) / 10^p`` in integers when ``t0``
and ``h`` have at most 12 decimals (the exact decimal ``t0 + k·h``,
correctly rounded: the same values as ``round(t0 + k·h, 12)`` below 4096 s,
and still exact beyond, where ``round`` can no longer round to 1e-12 s);
otherwise ``round(t0 + k·h, 12)``.
"""

import ctypes
import math
from decimal import Decimal

from . import native_loop
from ..errors import InputError, Problem
from ..model.experiment import TIME_DECIMALS

#: Relative tolerance when checking that a step size is a multiple of the base step.
MULTIPLE_TOLERANCE = 1e-9

#: From this many connections on, a tick copies all inputs with one ``numpy.take`` (about 0.8 µs,
#: against 80 ns per connection copied one by one).
GATHER_MIN_CONNECTIONS = 12

#: Up to this many distinct groups of due slaves are dispatched with an if-chain, more by a table.
_MAX_INLINE_GROUPS = 4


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


def _pack_buffers(slaves):
    """Move every slave's output and input buffers into two contiguous arrays; return them.

    Each slave's ``output_values``/``input_values`` becomes a view of its part
    (same length and type, current values kept).
    """
    packed = []
    for kind in ("output_values", "input_values"):
        buffers = [getattr(slave, kind) for slave in slaves]
        total = sum(len(buffer) for buffer in buffers)
        element = buffers[0]._type_ if buffers else None
        if element is None or total == 0:
            packed.append(None)
            continue
        arena = (element * total)()
        offset = 0
        for slave, buffer in zip(slaves, buffers):
            n = len(buffer)
            if n:
                view = (element * n).from_buffer(arena, offset * ctypes.sizeof(element))
                view[:] = buffer
                setattr(slave, kind, view)
            offset += n
        packed.append(arena)
    return packed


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

    Attributes
    ----------
    tick : int
        Base steps completed.
    outputs, inputs : ctypes arrays of double
        All slaves' output (input) buffers side by side, in slave order: each
        slave's ``output_values`` (``input_values``) is set to its part of
        these arrays, so that a whole row of outputs is one contiguous block
        (observers copy it at once) and the inputs can be gathered in one call.
    source : str
        The text of the compiled per-tick function (for inspection).
    step_loop : str
        Which loop :meth:`advance` runs: ``"native"`` (the C loop of
        :mod:`orchestrator.algorithm.native_loop`) or ``"python"`` (the compiled step,
        tick by tick; also what :meth:`step` always runs).
    processes : int
        How many processes step the slaves in :meth:`advance` (the C loop only;
        :mod:`orchestrator.algorithm.process_split`). :meth:`step` always steps them here.
    """

    def __init__(self, slaves, decimations, exchange, base_step, start_time, step_loop=None, processes=1):
        self.slaves = slaves
        self.decimations = decimations
        self.base_step = base_step
        self.start_time = start_time
        self.outputs, self.inputs = _pack_buffers(slaves)
        # Precomputed plan: per slave, (slave, decimation, input buffer,
        # [(source buffer, source index, input index)]).
        self._plan = [
            (slave, decimation, slave.input_values,
             tuple((slaves[src].output_values, src_index, dst_index) for src, src_index, dst_index in feeds))
            for slave, decimation, feeds in zip(slaves, decimations, exchange)
        ]
        # Which slaves are due, for each phase of the rate pattern (no per-step tests).
        period = 1
        for decimation in decimations:
            period = period * decimation // math.gcd(period, decimation)
        self._schedule = [tuple(entry for entry in self._plan if phase % entry[1] == 0) for phase in range(period)]
        self._period = period
        self._ticks = decimal_ticks(start_time, base_step)
        self.tick = 0
        # The compiled tick function shadows the method below (one call, no bound-method indirection).
        self.step = self._compile(exchange)
        if step_loop is None:
            step_loop = native_loop.NATIVE if native_loop.available() else native_loop.PYTHON
        self.step_loop = step_loop
        self._stop = ctypes.c_char(0)  # set by request_stop (e.g. from a signal handler)
        if processes != 1 and step_loop != native_loop.NATIVE:
            raise ValueError(f"stepping in {processes} processes needs the C tick loop (orchestrator.algorithm.tickloop), "
                             f"not the {step_loop} loop")
        self._native = native_loop.NativeTicks(slaves, decimations, exchange, self.outputs, self._stop, processes) \
            if step_loop == native_loop.NATIVE else None

    def time_at(self, tick):
        """Simulation time of base tick ``tick`` [s]."""
        return tick_time(self._ticks, self.start_time, self.base_step, tick)

    def initialize_outputs(self):
        """Read every slave's outputs once after initialisation."""
        for slave in self.slaves:
            slave.get_outputs()

    def feed_inputs(self, index):
        """Copy the current outputs into slave ``index``'s inputs and pass them to the FMU."""
        slave, _, inputs, feeds = self._plan[index]
        for source, source_index, input_index in feeds:
            inputs[input_index] = source[source_index]
        slave.set_inputs()

    def instances_by_process(self):
        """The slave names each stepping process steps, the master's process first."""
        if self._native is None:
            return [[s.name for s in self.slaves]]
        return self._native.instances_by_process()

    def close(self):
        """End the other stepping processes, if any (:meth:`NativeTicks.close`)."""
        if self._native is not None:
            self._native.close()

    def request_stop(self):
        """Make :meth:`advance` return after the base step in progress (safe in a signal handler)."""
        self._stop.value = b"\x01"

    def advance(self, ticks, rows=None):
        """Advance up to ``ticks`` base steps; return ``(steps done, exception or None)``.

        ``rows`` (a C-contiguous float64 array of at least ``ticks`` rows of
        ``1 + outputs`` values, or None) gets one row per completed step: the
        step's end time, then every output in slave order. A failure (an FMU
        status above warning, a non-finite output, an exception raised inside
        an FMU such as KeyboardInterrupt) ends the block early and is returned,
        not raised, so that the caller can first hand on the rows completed.
        After :meth:`request_stop`, the block ends after the step in progress.
        """
        first = self.tick
        if self._native is None:
            return self._advance_each(ticks, rows)
        try:
            done, failure = self._native.run(first, ticks, self.time_at, rows)
        except BaseException as error:  # raised inside an FMU's Python code
            done, failure = self._native.ticks_done, error
        self.tick = first + done
        if self._native.split is not None:  # this process now holds stale copies of the others' slaves
            self.step = self._step_after_split
        return done, failure

    def _step_after_split(self):
        raise RuntimeError("the slaves are stepped by several processes now: advance() only, not step()")

    def _advance_each(self, ticks, rows):
        """:meth:`advance` with the compiled Python step, tick by tick."""
        import numpy as np

        step = self.step
        outputs = np.frombuffer(self.outputs, dtype=np.float64) if self.outputs is not None else None
        stop = self._stop
        done = 0
        try:
            while done < ticks:
                t = step()
                if rows is not None:
                    rows[done, 0] = t
                    if outputs is not None:
                        rows[done, 1:] = outputs
                done += 1
                if stop.value != b"\x00":
                    break
        except BaseException as error:
            return done, error
        return done, None

    def step(self):
        """Advance one base step; return the new time."""
        # Only reached through the class (``FixedStepAlgorithm.step(algorithm)``): instances
        # carry the compiled function under this name.
        return self.__dict__["step"]()

    # -- compilation ------------------------------------------------------------
    def _gather_plan(self, exchange):
        """``(numpy.take, outputs, indices, inputs)`` to copy all connections in one call, or None.

        Used when there are at least :data:`GATHER_MIN_CONNECTIONS` connections;
        fewer are copied one by one.
        """
        connections = sum(len(feeds) for feeds in exchange)
        if connections < GATHER_MIN_CONNECTIONS or self.inputs is None or self.outputs is None:
            return None
        import numpy as np

        output_start = [0]
        input_start = [0]
        for slave in self.slaves:
            output_start.append(output_start[-1] + len(slave.output_values))
            input_start.append(input_start[-1] + len(slave.input_values))
        source = [-1] * len(self.inputs)
        for i, feeds in enumerate(exchange):
            for src, src_index, dst_index in feeds:
                source[input_start[i] + dst_index] = output_start[src] + src_index
        if min(source) < 0:  # an input nobody feeds (not made by plan_exchange): copy one by one
            return None
        return (np.take, np.frombuffer(self.outputs, dtype=np.float64), np.array(source, dtype=np.intp),
                np.frombuffer(self.inputs, dtype=np.float64))

    def _compile(self, exchange):
        """Build the per-tick function (see the module docstring) and return it."""
        import numpy as np

        namespace = {"algorithm": self, "round": round}
        slaves = self.slaves

        def values(buffer):  # element access through a memoryview is ~2x faster than through ctypes
            return memoryview(np.frombuffer(buffer, dtype=np.float64)) if len(buffer) else None

        for i, slave in enumerate(slaves):
            calls = slave.calls
            namespace.update({
                f"c{i}": calls.component, f"do{i}": calls.do_step, f"iv{i}": slave.input_values,
                f"ov{i}": slave.output_values, f"fail{i}": slave.fail, f"nonfinite{i}": slave.raise_non_finite,
                f"ivm{i}": values(slave.input_values), f"ovm{i}": values(slave.output_values),
                # A slave with Integer or Boolean values converts them in its own set_inputs/get_outputs.
                f"setall{i}": slave.set_inputs, f"getall{i}": slave.get_outputs,
            })
            if calls.real_only and calls.inputs:
                namespace.update({f"set{i}": calls.inputs[0].function, f"ir{i}": calls.inputs[0].refs})
            if calls.real_only and calls.outputs:
                namespace.update({f"get{i}": calls.outputs[0].function, f"or{i}": calls.outputs[0].refs})

        gather = self._gather_plan(exchange)
        if gather is not None:
            namespace.update(take=gather[0], OUT=gather[1], GATHER=gather[2], IN=gather[3])

        if self._ticks is not None:
            namespace["N0"], namespace["D"], namespace["P"] = self._ticks
            time_of = "(N0 + {k} * D) / P"
        else:
            namespace["T0"], namespace["H"] = self.start_time, self.base_step
            time_of = f"round(T0 + {{k}} * H, {TIME_DECIMALS})"

        def body(due, indent):
            pad = " " * indent
            lines = []
            # Step sizes t_{k+n} - t_k (libcosim's convention): t + dt is exactly the next point of the slave.
            for n in sorted({self.decimations[i] for i in due}):
                end = "t1" if n == 1 else time_of.format(k=f"(k + {n})")
                lines.append(f"{pad}dt{n} = {end} - t")
            if gather is not None:
                # Every input of every slave at once (those not due are set again before their next step).
                lines.append(f'{pad}take(OUT, GATHER, out=IN, mode="clip")')
            else:
                for i in due:
                    for src, src_index, dst_index in exchange[i]:
                        lines.append(f"{pad}ivm{i}[{dst_index}] = ovm{src}[{src_index}]")
            for i in due:
                n_in = slaves[i].n_inputs
                if n_in and not slaves[i].calls.real_only:
                    lines.append(f"{pad}setall{i}()")
                elif n_in:
                    lines.append(f"{pad}if (s := set{i}(c{i}, ir{i}, {n_in}, iv{i})) > 1: "
                                 f"fail{i}('fmi2SetReal', s, None)")
                lines.append(f"{pad}if (s := do{i}(c{i}, t, dt{self.decimations[i]}, 1)) > 1: "
                             f"fail{i}('fmi2DoStep', s, t)")
            for i in due:
                n_out = slaves[i].n_outputs
                if not n_out:
                    continue
                if not slaves[i].calls.real_only:
                    lines.append(f"{pad}getall{i}()  # every type, with its non-finite check")
                    continue
                lines.append(f"{pad}if (s := get{i}(c{i}, or{i}, {n_out}, ov{i})) > 1: "
                             f"fail{i}('fmi2GetReal', s, None)")
                value = f"ovm{i}[0]" if n_out == 1 else f"sum(ovm{i})"
                lines.append(f"{pad}v = {value}")
                lines.append(f"{pad}if v - v != 0.0: nonfinite{i}()  # NaN or ±inf somewhere")
            return lines or [f"{pad}pass"]

        lines = ["def step():",
                 '    """Advance one base step; return the new time."""',
                 "    k = algorithm.tick",
                 f"    t = {time_of.format(k='k')}",
                 f"    t1 = {time_of.format(k='(k + 1)')}"]
        # Group the phases of the rate pattern by the slaves due in them.
        groups = {}
        for phase, entries in enumerate(self._schedule):
            due = tuple(i for i, entry in enumerate(self._plan) if any(entry is e for e in entries))
            groups.setdefault(due, []).append(phase)
        ordered = sorted(groups.items(), key=lambda item: len(item[1]))  # the most frequent group last
        prelude = []
        if len(ordered) == 1:
            lines += body(ordered[0][0], 4)
        elif len(ordered) <= _MAX_INLINE_GROUPS:
            namespace["PERIOD"] = self._period
            lines.append("    phase = k % PERIOD")
            for j, (due, phases) in enumerate(ordered):
                if j == len(ordered) - 1:
                    lines.append("    else:")
                else:
                    members = ", ".join(map(str, phases))  # a set literal: compiled as a constant
                    condition = f"phase == {phases[0]}" if len(phases) == 1 else f"phase in {{{members}}}"
                    lines.append(f"    {'if' if j == 0 else 'elif'} {condition}:")
                lines += body(due, 8)
        else:
            namespace["PERIOD"] = self._period
            dispatch = [None] * self._period
            for j, (due, phases) in enumerate(ordered):
                group = [f"def group{j}(t, t1, k):"] + body(due, 4)
                prelude.append("\n".join(group) + "\n")
                exec(compile(prelude[-1], f"<FixedStepAlgorithm tick group {j}>", "exec"), namespace)
                for phase in phases:
                    dispatch[phase] = namespace[f"group{j}"]
            namespace["GROUPS"] = tuple(dispatch)
            lines.append("    GROUPS[k % PERIOD](t, t1, k)")
        lines += ["    algorithm.tick = k + 1",
                  "    return t1"]
        text = "\n".join(lines) + "\n"
        exec(compile(text, "<FixedStepAlgorithm.step>", "exec"), namespace)
        self.source = "".join(prelude) + text
        return namespace["step"]
