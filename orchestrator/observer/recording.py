"""What a run records: the format, every how many base steps (``--output-interval``) and which columns
(``--output-variables``), checked before anything runs.

The algorithm is never changed by these: every base step is computed as
always, and :class:`SelectedRows` hands the results observer only the rows
and columns asked for. So a row of a run recorded every ``n`` base steps is
the same row, bit for bit, as in the full run, and a column of a run that
records a few columns is the same column.
"""

import ctypes
import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ..errors import InputError, Problem
from ..model.experiment import WHOLE_STEPS_TOLERANCE
from ..fmi.values import did_you_mean, with_article
from .result_formats import FORMATS, RESULT_FILES


@dataclass(frozen=True)
class Recording:
    """What a run records.

    Attributes
    ----------
    results_format : {"csv", "parquet", "mat"}
    every : int
        Record every ``every``-th base step (from the start time on).
    interval : float or None
        ``every`` × the base step [s], when ``--output-interval`` gave it.
    variables : tuple of str or None
        The recorded ``instance.variable`` columns (after ``time``), in the
        system's column order; None: every output.
    """

    results_format: str = "csv"
    every: int = 1
    interval: Optional[float] = None
    variables: Optional[Tuple[str, ...]] = None

    @property
    def file_name(self):
        """``results.csv``, ``results.parquet`` or ``results.mat``."""
        return RESULT_FILES[self.results_format]

    def run_record(self, base_step):
        """What ``run.json`` says about the recording."""
        return {"results_file": self.file_name, "output_interval": self.every * base_step,
                "output_variables": list(self.variables) if self.variables is not None else None}


def format_problems(results_format):
    """A problem when ``results_format`` is not one of :data:`~orchestrator.observer.result_formats.FORMATS`."""
    if results_format in FORMATS:
        return []
    hint = did_you_mean(str(results_format), FORMATS)
    return [Problem("--format", repr(results_format), f"is not a results format{hint}",
                    f"give one of {', '.join(FORMATS)}")]


def interval_steps(interval, base_step, origin):
    """How many base steps ``interval`` [s] is, with the problems when it is not a whole number of them.

    Returns
    -------
    int or None, list of Problem
    """
    if interval is None:
        return 1, []
    text = repr(interval)
    if not isinstance(interval, (int, float)) or isinstance(interval, bool) or not math.isfinite(interval) \
            or interval <= 0:
        return None, [Problem("--output-interval", text, "is not a positive number of seconds",
                              f"give a whole multiple of the base step {base_step!r} s")]
    ratio = interval / base_step
    whole = round(ratio)
    if whole < 1 or abs(ratio - whole) > WHOLE_STEPS_TOLERANCE * ratio:
        choices = [n * base_step for n in sorted({max(1, math.floor(ratio)), max(1, math.ceil(ratio))})]
        return None, [Problem("--output-interval", text, f"is {ratio:.6g} base steps of "
                              f"{base_step!r} s ({origin}), not a whole number",
                              f"give {' or '.join(f'{choice:.12g}' for choice in choices)}")]
    return whole, []


def _outputs_hint(instance, outputs):
    if not outputs:
        return f"{instance} has no Real, Integer or Boolean output"
    shown = ", ".join(outputs[:12]) + (f" and {len(outputs) - 12} more" if len(outputs) > 12 else "")
    return f"outputs of {instance}: {shown}"


def variable_problem(name, slaves, system_name):
    """Why ``name`` is not a recorded column of the run of ``slaves`` (a :class:`Problem`), or None."""
    by_name = {slave.name: slave for slave in slaves}
    columns = [f"{slave.name}.{output}" for slave in slaves for output in slave.output_names]
    instance, dot, variable = name.partition(".")
    if name == "time" or name in columns:
        return None
    if not dot or not instance or not variable:
        return Problem("--output-variables", repr(name), f"is not INSTANCE.VARIABLE{did_you_mean(name, columns)}",
                       f"give a column such as {columns[0] if columns else 'instance.output'}")
    slave = by_name.get(instance)
    if slave is None:
        hint = did_you_mean(name, columns) or did_you_mean(instance, by_name)
        return Problem("--output-variables", name, f"no instance '{instance}' in system '{system_name}'{hint}",
                       f"instances: {', '.join(sorted(by_name))}")
    outputs = list(slave.output_names)
    declared = slave.variables.get(variable)
    if declared is not None:
        what = f"{with_article(declared.causality)} {declared.type} variable"
        return Problem("--output-variables", name, f"'{variable}' is {what} of {instance}, not a recorded output "
                       f"(Real, Integer and Boolean outputs are recorded){did_you_mean(variable, outputs)}",
                       _outputs_hint(instance, outputs))
    return Problem("--output-variables", name,
                   f"{instance} has no output '{variable}'{did_you_mean(variable, outputs)}",
                   _outputs_hint(instance, outputs))


def selected_columns(names, execution):
    """The recorded columns ``names`` ask for, in the system's column order; :class:`InputError` for unknown ones.

    ``time`` is always recorded (first); a name given twice is recorded once.
    Every unknown name is one problem, with the closest columns.

    Returns
    -------
    tuple of str or None
        None when ``names`` is None (every output is recorded).
    """
    if names is None:
        return None
    problems = [problem for problem in (variable_problem(name, execution.slaves, execution.system.name)
                                        for name in dict.fromkeys(names)) if problem is not None]
    if problems:
        raise InputError(problems)
    wanted = set(names)
    return tuple(column for column in execution.columns[1:] if column in wanted)


class SelectedRows:
    """An observer that hands ``inner`` every ``every``-th row and only ``columns`` (``time`` first).

    ``inner`` is a :class:`~orchestrator.observer.observers.BlockObserver`; it is
    started with the selected column names and, for a column subset, one
    buffer that this observer fills from the slaves' buffers before each row
    it hands on.
    """

    def __init__(self, inner, every=1, columns=None):
        self.inner = inner
        self.every = every
        self.selected = None if columns is None else list(columns)
        self._count = 0
        self._gather = []

    @property
    def failed(self):
        """Whether the results file behind failed (:class:`~orchestrator.observer.interface.ResultsObserver`)."""
        return self.inner.failed

    @property
    def rows_written(self):
        """Rows the results file behind holds."""
        return self.inner.rows_written

    def start(self, columns, buffers, kinds=None):
        if self.selected is None:
            self._positions = None
            self.inner.start(columns, buffers, kinds)
            return
        position = {name: index for index, name in enumerate(columns)}
        kinds = list(kinds) if kinds is not None else ["Real"] * len(columns)
        self._positions = np.array([0] + [position[name] for name in self.selected])
        self._buffer = (ctypes.c_double * len(self.selected))()
        target = np.frombuffer(self._buffer, dtype=np.float64)
        first = 1  # columns[0] is time; then the buffers' values, in order
        for buffer in buffers:
            size = len(buffer)
            wanted = [(k, p - first) for k, p in enumerate(self._positions[1:]) if first <= p < first + size]
            if wanted:
                into, take = (np.array(part) for part in zip(*wanted))
                self._gather.append((target, into, np.frombuffer(buffer, dtype=np.float64), take))
            first += size
        self.inner.start(["time"] + self.selected, [self._buffer], [kinds[p] for p in self._positions])

    def observe(self, time):
        count = self._count
        self._count = count + 1
        if count % self.every:
            return
        for target, into, source, take in self._gather:
            target[into] = source[take]
        self.inner.observe(time)

    def observe_rows(self, rows):
        """Several rows at once (columns as given to :meth:`start`): the ones due, with the selected columns."""
        first = -self._count % self.every
        self._count += len(rows)
        due = rows[first::self.every]
        if len(due):
            self.inner.observe_rows(due if self._positions is None else due[:, self._positions])

    def flush(self):
        self.inner.flush()

    def finish(self):
        self.inner.finish()


def recording_observer(observer, recording):
    """``observer`` itself when every row and column is recorded, else wrapped in :class:`SelectedRows`."""
    if recording.every == 1 and recording.variables is None:
        return observer
    return SelectedRows(observer, recording.every, recording.variables)
