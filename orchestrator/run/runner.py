"""One complete run: system in, results folder out.

:func:`run_system` wires an :class:`~orchestrator.run.execution.Execution` to the
observer of the results format (:mod:`orchestrator.observer.result_formats`; every
``--output-interval`` and only the ``--output-variables`` through
:mod:`orchestrator.observer.recording`), runs it, and writes into the output folder:

* ``run.json`` — first with status ``"running"`` and the process id, then
  rewritten in place with the outcome (see :mod:`orchestrator.results.folder`);
* ``results.csv``, ``results.parquet`` or ``results.mat`` — as the run goes
  (complete up to the last finished block whatever happens);
* ``run.json`` (final) — system, FMU GUIDs and versions, parameters, seeds, step
  sizes, what was recorded (``results_file``, ``output_interval``,
  ``output_variables`` and the recorded ``columns``), wall time, real-time
  factor, and how and where the run ended;
* ``metrics.json`` (when the system's application computes metrics) and
  ``report.html`` — from the results, also for a run that stopped early.

Which report and metrics a system gets is decided by
:func:`~orchestrator.run.application.application_for`: the generic ones, or
those of an installed application that knows the system; ``run.json`` says
which (``"application"``).
"""

import dataclasses
import json
import math
import os
import platform
from pathlib import Path
from typing import Optional, Sequence

from ..algorithm.fixed_step import FixedStepAlgorithm
from .application import GENERIC, application_for, application_named
from ..errors import InputError, MasterError, Problem
from .execution import Execution, RunOutcome
from ..model.experiment import MAX_BASE_STEPS, run_times
from ..fmi.values import variable_unit
from ..observer.observers import os_reason
from ..results.provenance import exchange_info, master_info
from ..observer.recording import Recording, format_problems, interval_steps, recording_observer, selected_columns
from ..observer.result_formats import RESULT_FILES, results_observer
from ..results.folder import ResultsFolder
from ..termination import SignalStop


def _fmu_info(execution):
    info = {}
    for component, slave in zip(execution.system.components, execution.slaves):
        md = slave.model_description
        info[component.name] = {
            "source": component.source or str(component.fmu),
            "model_name": md.modelName,
            "fmi_version": md.fmiVersion,
            "guid": md.guid,
            "version": getattr(md, "version", None),
            "generation_tool": md.generationTool,
        }
    return info


def column_info(execution):
    """``run.json``'s ``columns``: every result column with its unit, description and FMU."""
    columns = [{"name": "time", "unit": "s", "description": "simulation time", "fmu": None}]
    for component, slave in zip(execution.system.components, execution.slaves):
        for name in slave.output_names:
            variable = slave.variables[name]
            columns.append({"name": f"{slave.name}.{name}", "unit": variable_unit(variable),
                            "description": variable.description or "", "fmu": component.source or str(component.fmu)})
    return columns


def _seeds(parameters):
    return {instance: values["seed"] for instance, values in parameters.items() if "seed" in values}


def run_info(execution, outcome, stop_time, application=GENERIC, recording=None):
    """The content of ``run.json``.

    ``recording`` (a :class:`~orchestrator.observer.recording.Recording`; default:
    ``results.csv``, every base step, every output) says what was recorded:
    ``columns`` lists the recorded columns only.
    """
    import fmpy

    system = execution.system
    recording = recording or Recording()
    simulated = outcome.end_time - system.start_time
    columns = column_info(execution)
    if recording.variables is not None:
        kept = {"time", *recording.variables}
        columns = [column for column in columns if column["name"] in kept]
    return {
        "system": system.name,
        "application": application.name,
        "origin": str(system.origin) if system.origin else None,
        "description": system.description,
        "status": outcome.status,
        "error": outcome.error,
        "failed_instance": outcome.instance,
        "failed_variable": outcome.variable,
        "start_time": system.start_time,
        "stop_time": stop_time,
        "end_time": outcome.end_time,
        "base_steps": outcome.steps,
        "base_step": system.base_step,
        "step_sizes": {name: n * system.base_step for name, n in execution.decimations.items()},
        "exchange": exchange_info(system.step_order),
        **recording.run_record(system.base_step),
        "wall_time_s": round(outcome.wall_time, 4),
        "init_wall_time_s": round(outcome.init_wall_time, 4),
        "real_time_factor": round(simulated / outcome.wall_time, 2) if outcome.wall_time > 0 else None,
        "seeds": _seeds(execution.parameters),
        "fmus": _fmu_info(execution),
        "parameters": execution.parameters,
        "columns": columns,
        "python": platform.python_version(),
        "fmpy": fmpy.__version__,
        "master": master_info(getattr(execution.algorithm, "step_loop", "python"), _instances_by_process(execution)),
        "started_at": execution.started_at,
    }


def _instances_by_process(execution):
    """The instance names each stepping process stepped, the master's first (one list in one process)."""
    split = getattr(execution.algorithm, "instances_by_process", None)
    return split() if split is not None else [[s.name for s in execution.slaves]]


def _progress_bar(system, stop, enabled):
    """The run's progress on stderr (:mod:`orchestrator.observer.progress`): a bar on a terminal, else a line every 5 s."""
    from ..observer.progress import SimulationMeter, reporter

    return reporter(SimulationMeter(system.name, system.start_time, stop), enabled)


#: What a run's results folder holds (what ``overwrite`` replaces; see :mod:`orchestrator.results.folder`):
#: the results file of any format, so a run in one format never leaves another's results beside its own.
RUN_FILES = (*RESULT_FILES.values(), "run.json", "metrics.json", "report.html")


@dataclasses.dataclass(frozen=True)
class RunTimes:
    """The start and stop time of a run [s], overriding the system's DefaultExperiment; None keeps it.

    Checked as :func:`orchestrator.model.experiment.run_times` says.
    """

    start_time: Optional[float] = None
    stop_time: Optional[float] = None


@dataclasses.dataclass(frozen=True)
class RecordingOptions:
    """What a run records (checked by :mod:`orchestrator.observer.recording` before anything runs).

    Attributes
    ----------
    results_format : {"csv", "parquet", "mat"}
        The results file: ``results.csv``, ``results.parquet`` or ``results.mat``
        (:mod:`orchestrator.observer.result_formats`).
    output_interval : float, optional
        Record every ``output_interval`` seconds, a whole multiple of the base step (default: every base step).
    output_variables : sequence of str, optional
        Record only these ``instance.variable`` columns (and ``time``); default: every output.
    """

    results_format: str = "csv"
    output_interval: Optional[float] = None
    output_variables: Optional[Sequence[str]] = None


@dataclasses.dataclass(frozen=True)
class SteppingOptions:
    """How the instances are stepped (same results either way).

    Attributes
    ----------
    algorithm : type, optional
        The algorithm class (default: the compiled :class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm`).
    processes : int
        Step the instances in this many processes (:mod:`orchestrator.algorithm.process_split`).
    """

    algorithm: Optional[type] = None
    processes: int = 1


@dataclasses.dataclass(frozen=True)
class FolderOptions:
    """How the results folder is taken (see :class:`~orchestrator.results.folder.ResultsFolder`).

    Attributes
    ----------
    overwrite : bool
        Replace an earlier run's files in the folder (the default here, whose callers choose their folders);
        without it a used folder is an :class:`InputError`.
    named_as : str
        How problems name where the folder came from (the command line's ``--out``).
    """

    overwrite: bool = True
    named_as: str = "--out"


def run_system(system, out_dir, overrides=None, *, times=RunTimes(), recording=RecordingOptions(),
               stepping=SteppingOptions(), folder=FolderOptions(), progress=None, report=True):
    """Run ``system`` and write its results folder.

    Parameters
    ----------
    system : System
    out_dir : str or Path
        Created if needed; locked while the run writes it (see
        :class:`~orchestrator.results.folder.ResultsFolder`).
    overrides : dict, optional
        ``{(instance, name): value}``.
    times : RunTimes
        Start and stop time overriding the DefaultExperiment's.
    recording : RecordingOptions
        The results format, the output interval and the recorded variables.
    stepping : SteppingOptions
        The algorithm class and the number of stepping processes.
    folder : FolderOptions
        Whether an earlier run's files are replaced, and how problems name the folder.
    progress : bool, optional
        False: no progress; otherwise progress on stderr, a bar on a terminal
        and a plain line every few seconds elsewhere (:mod:`orchestrator.observer.progress`).
    report : bool
        Also write ``metrics.json`` (if the application has metrics) and ``report.html``.

    Returns
    -------
    RunOutcome, Path

    Raises
    ------
    InputError
        Bad input or a place results cannot go; nothing is written then and
        no folder is left behind.
    """
    out_dir = Path(out_dir)
    stop_time, output_interval = times.stop_time, recording.output_interval
    start, stop = run_times(system, times.start_time, None if stop_time is None else float(stop_time))
    if start != system.start_time:
        system = dataclasses.replace(system, start_time=start)
    every, problems = interval_steps(output_interval, system.base_step,
                                     f"baseStepSize of {system.origin or system.name}") \
        if not _too_many_steps(output_interval, system.base_step) else (None, [Problem(
            "--output-interval", repr(output_interval), f"is more than the {MAX_BASE_STEPS:.0e} base steps of "
            f"{system.base_step!r} s one run may take", "give at most the length of the run")])
    problems = format_problems(recording.results_format) + problems
    if problems:
        raise InputError(problems)
    results_folder = ResultsFolder(out_dir, RUN_FILES, folder.named_as, folder.overwrite)
    results_folder.check()
    # From here a signal is noted (termination.SignalStop): the FMUs' own code is running. One that comes
    # before the folder is written stops the command with nothing written; after, the run stops after its step.
    with SignalStop() as signals:
        execution = Execution(system, overrides, stepping.algorithm or FixedStepAlgorithm, processes=stepping.processes)
        try:
            recorded = Recording(recording.results_format, every, output_interval,
                                 selected_columns(recording.output_variables, execution))
            execution.prepare(stop)  # an FMU refusing its parameters is bad input: before anything is written
            signals.check()
            results_folder.open()
        except BaseException:
            execution.close()
            raise
        try:
            return _run_into(results_folder, execution, stop, progress, report, recorded, signals), out_dir
        finally:
            results_folder.close()


def _too_many_steps(interval, base_step):
    """Whether ``interval`` [s] is a finite positive number of more base steps than a run may take (1e308 s)."""
    if not isinstance(interval, float) or not math.isfinite(interval) or interval <= 0:
        return False  # interval_steps says what is wrong with it
    ratio = interval / base_step
    return not math.isfinite(ratio) or ratio > MAX_BASE_STEPS


def _start_record(folder, execution, stop, application, recording):
    """``run.json`` with status "running" (and this process's id) before any result is written; its content."""
    system = execution.system
    info = run_info(execution, RunOutcome("running", system.start_time, 0, 0.0), stop, application, recording)
    info["pid"] = os.getpid()
    try:
        folder.write_record(info)
        return info
    except OSError as error:
        try:
            (folder.path / "run.json").unlink(missing_ok=True)
        except OSError:  # a read-only place: nothing was written there either
            pass
        folder.close()
        folder.abandon()
        execution.close()
        raise InputError([Problem(folder.option, str(folder.path / "run.json"),
                                  f"cannot be written: {os_reason(error)}",
                                  "choose a folder you can write to")]) from None


def _results_observer(system, out_dir, recording, columns):
    """The observer that writes the results file: the format's, given only the rows and columns recorded."""
    observer = results_observer(recording.results_format, out_dir / recording.file_name, columns, system.name,
                                system.start_time)
    return recording_observer(observer, recording)


def _run_into(folder, execution, stop, progress, report, recording, signals):
    system = execution.system
    out_dir = folder.path
    application = application_for(system)
    record = _start_record(folder, execution, stop, application, recording)
    results = _results_observer(system, out_dir, recording, record["columns"])
    execution.add_observer(results)
    memory = _memory_observer(execution, stop, recording) if report else None
    shown = _progress_bar(system, stop, progress)
    outcome = None
    # Ctrl-C and SIGTERM (``signals``) stop the run after its current base step (not inside an FMU's code),
    # and are only noted while a record is written: run.json is whole and says what happened.
    try:
        with signals.stopping(execution):
            outcome = execution.run(stop, progress=None if progress is False else shown.update)
    finally:
        # A final line for a completed run; cmd_run says in one line where and why another one stopped.
        with signals.holding():
            shown.close(outcome.end_time if outcome is not None and outcome.ok else None)
    with signals.holding():
        if results.failed:
            kept_to_the_file(outcome, execution, results, recording)
        info = run_info(execution, outcome, stop, application, recording)
        try:
            folder.write_record(info)
        except OSError as error:
            raise MasterError(f"{out_dir / 'run.json'}: cannot record how the run ended ({outcome.status} at "
                              f"t = {outcome.end_time:g} s): {os_reason(error)}; {recording.file_name} is "
                              f"kept") from None
    if report and outcome.steps > 1:
        # The rows just recorded, unless the results file could not keep them all (then it is the record).
        series = memory.series() if memory is not None and not results.failed else None
        _report_into(folder, info, series, outcome, signals)
    return outcome


def kept_to_the_file(outcome, execution, results, recording):
    """After the results file failed (a full disk): ``outcome`` says where its rows end, not where stepping did.

    The file was cut back to its last complete block, so its last row is
    that of base step ``(rows - 1) * every``; ``end_time`` and ``steps``
    become that step's, and run.json claims no more than the file holds.
    """
    rows = results.rows_written
    steps = max(rows - 1, 0) * recording.every
    if steps < outcome.steps:
        outcome.steps = steps
        outcome.end_time = execution.algorithm.time_at(steps)


def _report_into(folder, info, series, outcome, signals):
    """``metrics.json`` and ``report.html``; a full disk or a signal leaves neither and says why in run.json.

    The signal that stopped the run (if one did) leaves them to be written
    for the rows kept; another one, before or while they are written, stops
    them at once: they are only pages made from the files, which
    ``write_metrics_and_report`` makes again.
    """
    out_dir = folder.path
    why = None
    expected = 1 if outcome.status == "interrupted" and signals.count else 0
    if signals.count > expected:
        why = f"not written: {signals.reason} after the run"
        outcome.signal = signals.signum
    else:
        try:
            with signals.raising(earlier=False):
                write_metrics_and_report(out_dir, info, series)
        except OSError as error:  # e.g. the disk filled up: the results stay, the report does not
            why = f"cannot write the report into {out_dir}: {os_reason(error)}"
        except KeyboardInterrupt:
            if signals.reason is None:
                raise
            why = f"not written: {signals.reason} while it was being written"
            outcome.signal = signals.signum
    if why is None:
        return
    with signals.holding():
        for name in ("metrics.json", "report.html"):
            (out_dir / name).unlink(missing_ok=True)
        outcome.report_error = why
        info["report_error"] = why
        folder.write_record(info)


def _memory_observer(execution, stop, recording):
    """A :class:`MemoryObserver` of the same rows and columns as the results file, for the report; None for a
    run of more than :data:`~orchestrator.results.read.LAZY_ROWS` rows (the report reads those from the file)."""
    from ..observer.observers import MemoryObserver
    from ..results.read import LAZY_ROWS

    system = execution.system
    rows = round((stop - system.start_time) / system.base_step) // recording.every + 1
    if rows > LAZY_ROWS:
        return None
    memory = MemoryObserver()
    execution.add_observer(recording_observer(memory, recording))
    return memory


def write_metrics_and_report(out_dir, info=None, series=None):
    """(Re)compute ``metrics.json`` and ``report.html`` from a results folder; return the metrics (or None).

    The application named in ``run.json`` makes them; a results table without
    the columns that application needs gets the generic report. The report
    gets every row (its figures keep every extreme, see :mod:`orchestrator.report.svgplot`)
    and the folder, for its links to the result files.

    Parameters
    ----------
    out_dir : str or Path
        The results folder.
    info : dict, optional
        Its ``run.json`` (default: read from the folder).
    series : dict of ndarray, optional
        Its results table, when the caller holds it (the same values as the file's); default: read
        from the folder's results file.
    """
    from ..results.read import RunData, load_series

    out_dir = Path(out_dir)
    info = info or json.loads((out_dir / "run.json").read_text())
    series = load_series(out_dir / "results.csv") if series is None else series
    application = application_named(info.get("application", GENERIC.name))
    if not application.applies_to_columns(series):
        application = GENERIC
    metrics = application.metrics(series)
    if metrics is not None:
        (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    run = RunData(info.get("system", out_dir.name), series, info, metrics or {})
    run.folder = out_dir  # RunData has no field for it; the report links to the files beside it
    application.write_report(out_dir / "report.html", [run])
    return metrics
