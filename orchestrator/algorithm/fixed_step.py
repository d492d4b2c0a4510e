"""The fixed-step, multi-rate co-simulation algorithm (libcosim's model), stepped by the C loop.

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
Jacobi scheme it does not change the results. Times are ``t0 + k·h``, never
accumulated (:func:`~orchestrator.algorithm.reference.tick_time`), so they do not drift.

The two loops
-------------
Two loops make these calls, tested bit for bit against each other
(``tests/test_reference_algorithm.py``, ``tests/test_native_loop.py``):

* the C loop (:mod:`.native_loop`, ``tickloop.c``): a block of base steps per
  call (:meth:`FixedStepAlgorithm.advance`), or one (:meth:`FixedStepAlgorithm.step`,
  between whose calls a manipulator acts or an observer takes a single row);
* the plain Python step of :class:`~orchestrator.algorithm.reference.ReferenceAlgorithm`,
  the specification, one base step per call: what runs where the C loop is not
  built (a source tree without ``pip install -e .``) or is switched off
  (``ORCHESTRATOR_STEP_LOOP=python``, ``step_loop="python"``).

:class:`FixedStepAlgorithm` is the reference algorithm with the slaves' buffers
packed side by side (a row of outputs is one block to copy, and the C loop finds
every output by its index) and the C loop in place of its step where it is built.
"""

import ctypes

from . import native_loop
from .reference import ReferenceAlgorithm
from ..errors import InputError, Problem
from ..model.experiment import is_whole_number_of_steps


def decimation_factor(step_size, base_step, where="", element=""):
    """``step_size / base_step`` as a whole number ≥ 1, or an :class:`InputError`."""
    if step_size is None:
        return 1
    ratio = step_size / base_step
    factor = round(ratio)
    if factor < 1 or not is_whole_number_of_steps(ratio):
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


def c_loop_can_step(slaves):
    """Whether the C loop (:mod:`.native_loop`) can step ``slaves``: it calls ``fmi2`` functions, so FMI 2.0 only.

    A system with an FMI 3.0 instance is stepped by the reference loop's Python step, which makes the same calls in
    the same order with the same arguments (FMI 3.0's), so it computes the numbers the C loop computes for
    the same system of FMI 2.0 builds.
    """
    return all(slave.calls.fmi_version == "2.0" for slave in slaves)


class FixedStepAlgorithm(ReferenceAlgorithm):
    """Steps a list of slaves at their own rates on a common base step, by the C loop where it is built.

    Parameters
    ----------
    slaves, decimations, exchange, base_step, start_time
        As for :class:`~orchestrator.algorithm.reference.ReferenceAlgorithm`.
    step_loop : {None, "native", "python"}
        The C loop (``"native"``, the default where it is built) or the reference
        loop's plain Python step (``"python"``); the same results. Any other value is a ValueError.
    processes : int
        How many processes step the slaves in :meth:`advance` (the C loop only;
        :mod:`orchestrator.algorithm.process_split`). :meth:`step` always steps them here.

    Attributes
    ----------
    tick : int
        Base steps completed.
    outputs, inputs : ctypes arrays of double
        All slaves' output (input) buffers side by side, in slave order: each
        slave's ``output_values`` (``input_values``) is set to its part of
        these arrays, so that a whole row of outputs is one contiguous block
        (observers copy it at once).
    step_loop : str
        Which loop steps, in :meth:`advance` and :meth:`step` alike: ``"native"``
        or ``"python"`` (what ``run.json`` records).
    """

    def __init__(self, slaves, decimations, exchange, base_step, start_time, step_loop=None, processes=1):
        super().__init__(slaves, decimations, exchange, base_step, start_time)
        self.outputs, self.inputs = _pack_buffers(slaves)
        if step_loop is None:
            step_loop = native_loop.NATIVE if native_loop.available() and c_loop_can_step(slaves) \
                else native_loop.PYTHON
        elif step_loop not in (native_loop.NATIVE, native_loop.PYTHON):
            raise ValueError(f"step_loop {step_loop!r} is neither {native_loop.NATIVE!r} nor {native_loop.PYTHON!r}")
        elif step_loop == native_loop.NATIVE and not native_loop.built():
            raise ValueError("the C tick loop (orchestrator.algorithm.tickloop) is not built: pip install -e .")
        elif step_loop == native_loop.NATIVE and not c_loop_can_step(slaves):
            raise ValueError("the C tick loop steps FMI 2.0 instances only, and "
                             f"{', '.join(s.name for s in slaves if s.calls.fmi_version != '2.0')} are FMI 3.0: "
                             "run it with the python loop")
        self.step_loop = step_loop
        self._stop = ctypes.c_char(0)  # set by request_stop (e.g. from a signal handler)
        if processes != 1 and step_loop != native_loop.NATIVE:
            fmi3 = [s.name for s in slaves if s.calls.fmi_version != "2.0"]
            raise ValueError(f"stepping in {processes} processes needs the C tick loop (orchestrator.algorithm.tickloop), "
                             f"not the {step_loop} loop" + (f"; the C loop steps FMI 2.0 instances only, and "
                                                             f"{', '.join(fmi3)} are FMI 3.0" if fmi3 else ""))
        self._native = native_loop.NativeTicks(slaves, decimations, exchange, self.outputs, self._stop, processes) \
            if step_loop == native_loop.NATIVE else None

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

    def step(self):
        """Advance one base step; return the new time. A failure is raised (:meth:`advance` returns it)."""
        if self._native is None:
            return super().step()
        if self._native.split is not None:  # this process holds stale copies of the others' slaves
            raise RuntimeError("the slaves are stepped by several processes now: advance() only, not step()")
        _, failure = self.advance(1)
        if failure is not None:
            raise failure
        return self.time_at(self.tick)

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
        if self._native is None:
            return self._advance_each(ticks, rows)
        first = self.tick
        try:
            done, failure = self._native.run(first, ticks, self.time_at, rows)
        except BaseException as error:  # raised inside an FMU's Python code
            done, failure = self._native.ticks_done, error
        self.tick = first + done
        return done, failure

    def _advance_each(self, ticks, rows):
        """:meth:`advance` by the reference loop's step, one base step at a time."""
        import numpy as np

        outputs = np.frombuffer(self.outputs, dtype=np.float64) if self.outputs is not None else None
        done = 0
        try:
            while done < ticks:
                t = super().step()
                if rows is not None:
                    rows[done, 0] = t
                    if outputs is not None:
                        rows[done, 1:] = outputs
                done += 1
                if self._stop.value != b"\x00":
                    break
        except BaseException as error:
            return done, error
        return done, None
