"""The run's time axis: which start time, stop time and base step a run accepts, and how many steps it makes.

The master steps from ``t0`` in ``n`` base steps of ``h`` (time at tick ``k``
is ``t0 + k·h`` rounded to 1e-12 s). What is done with each value:

* NaN, ±inf, a stop time at or before the start time, a base step that is
  not positive: refused.
* A stop time that is not a whole number of base steps after the start time
  (beyond a relative tolerance of 1e-9 step, which absorbs decimal
  rounding such as ``60 * 0.1``): refused, naming the two nearest stop
  times that are; it is never rounded silently.
* More than :data:`MAX_BASE_STEPS` base steps (a base step so small that the
  run would take days): refused.
* A base step that does not advance time in double precision at the start
  or stop time (``t + h == t``), or is below the 1e-12 s the tick times are
  rounded to: refused.

``--start-time`` and ``--stop-time`` override the SSD's values
(:func:`run_times`) under the same rules: the grid starts at the start time
and must reach the stop time in whole base steps.

Every refusal is a :class:`~orchestrator.errors.Problem` naming the file and
element (or command-line option) the value came from.
"""

import math
import sys

from ..errors import InputError, Problem

#: Times are rounded to this many decimals (1e-12 s): the resolution of every time the master computes.
TIME_DECIMALS = 12
#: The most base steps one run may take (a day at 1 kHz is 8.64e7).
MAX_BASE_STEPS = 100_000_000
#: How far from a whole number of base steps a stop time may be (in steps, relative).
WHOLE_STEPS_TOLERANCE = 1e-9


def _finite(value):
    """A finite int or float (an int beyond the float range, e.g. 10**400, is not: float() would overflow)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return abs(value) <= sys.float_info.max if isinstance(value, int) else math.isfinite(value)


def is_whole_number_of_steps(steps):
    """Whether ``steps`` is a whole number, within :data:`WHOLE_STEPS_TOLERANCE` (relative; absolute below 1).

    Parameters
    ----------
    steps : float
        A run's length divided by its base step.

    Returns
    -------
    bool
        True when ``|steps − round(steps)| ≤ WHOLE_STEPS_TOLERANCE · max(1, steps)``.
    """
    return abs(steps - round(steps)) <= WHOLE_STEPS_TOLERANCE * max(1.0, steps)


def time_problems(start, stop, base_step, file, stop_element, step_element, chosen="stop"):
    """Every problem of a start time, stop time and base step (empty if they make a run).

    Parameters
    ----------
    start, stop, base_step : float
        [s].
    file : str
        Where the values came from (the SSD, ``--stop-time`` or ``--start-time``).
    stop_element, step_element : str
        The elements to name for the chosen time and for the base step.
    chosen : {"stop", "start"}
        Which time ``file`` gave, so which one the messages blame and for
        which one they suggest values on the grid (``"start"``: the start
        time moved by ``--start-time``, the stop time from the SSD).

    Returns
    -------
    list of Problem
    """
    problems = []
    if not _finite(start) or not _finite(stop) or not _finite(base_step) or base_step <= 0:
        if not _finite(stop):
            problems.append(Problem(file, stop_element, f"stop time {stop!r} is not a finite number",
                                    "give the stop time in seconds"))
        return problems  # the reader reports a bad start time and base step itself
    if stop <= start and chosen == "start":
        return [Problem(file, stop_element, f"start time {start!r} s is not before the stop time {stop!r} s",
                        "give a smaller start time, or a --stop-time after it")]
    if stop <= start:
        return [Problem(file, stop_element, f"stop time {stop!r} s is not after the start time {start!r} s",
                        "give a stop time larger than the start time")]
    if base_step < 10.0 ** -TIME_DECIMALS or start + base_step == start or stop + base_step == stop:
        at = start if start + base_step == start else stop
        return [Problem(file, step_element, f"base step {base_step!r} s does not advance time at t = {at!r} s "
                        f"(t + h == t in double precision, or below the 1e-{TIME_DECIMALS} s resolution of "
                        f"tick times)", "give a larger base step or a start time nearer 0")]
    steps = (stop - start) / base_step
    if steps > MAX_BASE_STEPS:
        return [Problem(file, step_element, f"{stop - start:g} s in steps of {base_step!r} s is {steps:.3g} base "
                        f"steps, more than the {MAX_BASE_STEPS:.0e} one run may take",
                        "give a larger base step or a shorter run")]
    whole = round(steps)
    if whole < 1:  # e.g. a 1e308 s base step over a 1 s run: zero steps would round to a run of nothing
        return [Problem(file, step_element, f"base step {base_step!r} s is longer than the run from {start!r} s "
                        f"to {stop!r} s ({steps:.3g} base steps)", "give a base step no longer than the run")]
    off_the_grid = not is_whole_number_of_steps(steps)
    if off_the_grid and chosen == "start":
        earlier = stop - math.ceil(steps) * base_step
        later = stop - math.floor(steps) * base_step
        problems.append(Problem(file, stop_element, f"start time {start!r} s is {steps:.6g} base steps of "
                                f"{base_step!r} s before the stop time {stop!r} s, not a whole number (it is not "
                                f"rounded)", f"give {earlier:.12g} or {later:.12g}"))
    elif off_the_grid:
        below = start + math.floor(steps) * base_step
        above = start + math.ceil(steps) * base_step
        problems.append(Problem(file, stop_element, f"stop time {stop!r} s is {steps:.6g} base steps of "
                                f"{base_step!r} s after the start time, not a whole number (it is not rounded)",
                                f"give {below:.12g} or {above:.12g}"))
    return problems


def base_steps(start, stop, base_step, file="--stop-time", stop_element="value", step_element="baseStepSize"):
    """The number of base steps from ``start`` to ``stop``; :class:`InputError` if they make no run.

    Returns
    -------
    int
    """
    problems = time_problems(start, stop, base_step, file, stop_element, step_element)
    # time_problems leaves a bad start time and base step to the SSD reader; a System built in code was not read
    if not _finite(start):
        problems.append(Problem(file, "start time", f"start time {start!r} is not a finite number",
                                "give the start time in seconds"))
    if not _finite(base_step) or base_step <= 0:
        problems.append(Problem(file, step_element, f"base step {base_step!r} is not a positive finite number",
                                "give the base step in seconds, e.g. 0.005"))
    if problems:
        raise InputError(problems)
    return int(round((stop - start) / base_step))


def run_times(system, start_time=None, stop_time=None):
    """The start and stop time [s] of a run of ``system`` with ``--start-time``/``--stop-time`` applied.

    A time given overrides the SSD's ``DefaultExperiment``; the run's grid is
    then ``start + k·h`` and must reach the stop time in whole base steps
    (the rules above). A problem names the option given: ``--stop-time``
    when a stop time was given (also with a start time: the grid starts at
    the start), else ``--start-time``, with the values on the grid nearest to it.

    Returns
    -------
    float, float

    Raises
    ------
    InputError
    """
    start = system.start_time if start_time is None else start_time
    stop = system.stop_time if stop_time is None else stop_time
    step_element = f"baseStepSize of {system.origin or system.name}"
    if start_time is not None and not _finite(start):
        raise InputError([Problem("--start-time", repr(start), f"start time {start!r} is not a finite number",
                                  "give the start time in seconds")])
    if stop_time is not None:
        base_steps(start, stop, system.base_step, "--stop-time", repr(stop), step_element)
    elif start_time is not None:
        problems = time_problems(start, stop, system.base_step, "--start-time", repr(start), step_element,
                                 chosen="start")
        if problems:
            raise InputError(problems)
    return start, stop
