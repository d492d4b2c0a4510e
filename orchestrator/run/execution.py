"""Execution: a system's slaves, the algorithm, observers and manipulators, run together.

:class:`Execution` turns a :class:`~orchestrator.model.system.System` into running
FMU instances (:class:`~orchestrator.fmi.slave.FmuSlave`), applies the SSP's
parameter bindings and any overrides, initialises the instances, and steps
them with :class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm` while observers
record every output at every base step; a system that declares a sequential
order of exchange is stepped by
:class:`~orchestrator.algorithm.sequential.SequentialAlgorithm` instead.

Initialisation is one pass in the SSD's component order: before each
instance leaves initialisation mode its inputs are set from the outputs of the
instances already initialised, so a feed-forward chain (a → b → c in SSD
order) starts consistent; a value fed backwards (from c into a) is seen
from the first step on.

However a run ends — stop time, an FMU error, a NaN output, Ctrl-C or
SIGTERM — every observer is finished (the CSV keeps every completed row) and
every instance is terminated and freed; :meth:`Execution.run` returns a
:class:`RunOutcome` saying where and why it stopped.
"""

import functools
import signal
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from ..algorithm.fixed_step import FixedStepAlgorithm, decimation_factor
from ..algorithm.interface import BlockStepping
from ..errors import InputError, Problem, RunError
from ..fmi.values import EXPECTED, did_you_mean, exchange_kind, value_problem, with_article
from ..fmi.probe import probe_fmus
from ..results.provenance import now_utc
from ..algorithm.reference import ReferenceAlgorithm
from ..algorithm.sequential import SequentialAlgorithm
from ..manipulator.manipulators import Manipulator
from ..observer.interface import Observer
from ..fmi.model_description import as_exchanged_types
from ..fmi.fmi3_slave import open_slave
from ..archive import check_fmu_archive
from ..ssp.exchange_order import step_order_problems


class TerminationRequested(BaseException):
    """Raised by the run loop when :attr:`Execution.stop_reason` has been set."""


@dataclass
class RunOutcome:
    """How a run ended.

    Attributes
    ----------
    status : str
        ``"completed"``, ``"failed"`` or ``"interrupted"``.
    end_time : float
        Simulation time of the last completed base step [s].
    steps : int
        Base steps completed.
    wall_time : float
        Seconds spent stepping (initialisation excluded).
    error : str or None
        Why the run stopped early.
    instance, variable : str or None
        Where it failed, when known.
    signal : int or None
        The signal (``signal.SIGINT`` or ``signal.SIGTERM``) that stopped the run, or its report after it
        (:attr:`report_error`); None when none did.
    """

    status: str
    end_time: float
    steps: int
    wall_time: float
    error: Optional[str] = None
    instance: Optional[str] = None
    variable: Optional[str] = None
    init_wall_time: float = 0.0
    #: Why the report and metrics could not be written after the run (the results are kept), if so.
    report_error: Optional[str] = None
    signal: Optional[int] = None

    @property
    def ok(self):
        return self.status == "completed"


def parse_override(text):
    """Parse ``instance.name=value`` into ``(instance, name, value)``; values stay strings."""
    target, sep, value = text.partition("=")
    instance, dot, name = target.strip().partition(".")
    if not sep or not dot or not instance or not name:
        raise InputError([Problem("--param", text, "expected instance.name=value, e.g. lag.tau=0.5")])
    return instance, name.strip(), value.strip()


@dataclass
class ExchangePlan:
    """Which variables each slave sets and reads, and where each input comes from."""

    inputs: dict = field(default_factory=dict)    # instance -> [input names]
    outputs: dict = field(default_factory=dict)   # instance -> [output names]
    feeds: dict = field(default_factory=dict)     # instance -> [(source instance, output, input)]


def plan_exchange(system, model_descriptions):
    """Build the exchange plan: every Real, Integer (and Enumeration) and Boolean output of every FMU is
    recorded; String outputs are not (the master exchanges no String, :func:`connection_type_problems`)."""
    plan = ExchangePlan()
    for component in system.components:
        description = model_descriptions[component.name]
        plan.outputs[component.name] = [v.name for v in description.modelVariables
                                        if v.causality == "output" and exchange_kind(v.type) is not None]
        plan.inputs[component.name] = []
        plan.feeds[component.name] = []
    for connection in system.connections:
        plan.inputs[connection.end_element].append(connection.end_connector)
        plan.feeds[connection.end_element].append(
            (connection.start_element, connection.start_connector, connection.end_connector))
    return plan


class Execution:
    """A system ready to run.

    Parameters
    ----------
    system : System
    overrides : dict, optional
        ``{(instance, name): value}`` applied over the SSP's bindings.
    algorithm : type, optional
        The algorithm class: :class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm` (compiled, the
        default) or :class:`~orchestrator.algorithm.reference.ReferenceAlgorithm` (plain; same results).
        For a system that declares a step order either becomes
        :class:`~orchestrator.algorithm.sequential.SequentialAlgorithm` (:func:`exchange_algorithm`).
    step_loop : {"native", "python"}, optional
        For :class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm`: the C tick loop (the default where it
        is built, see :mod:`orchestrator.algorithm.native_loop`) or the reference loop's Python step; same results.
    processes : int, optional
        For :class:`~orchestrator.algorithm.fixed_step.FixedStepAlgorithm` with the C loop: step the instances in
        this many processes (:mod:`orchestrator.algorithm.process_split`; same results). Default 1.
    """

    def __init__(self, system, overrides=None, algorithm=FixedStepAlgorithm, step_loop=None, processes=1):
        self.system = system
        self.algorithm_class = exchange_algorithm(system, algorithm)
        self.step_loop = step_loop
        self.processes = processes
        self.overrides = dict(overrides or {})
        self.observers = []
        self.manipulators = []
        self.slaves = []
        self.parameters = {}
        self._stop_reason = None
        #: The signal number behind :attr:`stop_reason`, when a signal asked the run to stop (set before it).
        self.stop_signal = None
        #: When :meth:`prepare` began initialising (ISO 8601, UTC), or None before.
        self.started_at = None
        self._prepared = None  # seconds :meth:`prepare` took, once it has run
        self._build()

    @property
    def stop_reason(self):
        """Why the run is to stop, or None; set it (e.g. in a signal handler) to stop after the current base step."""
        return self._stop_reason

    @stop_reason.setter
    def stop_reason(self, reason):
        self._stop_reason = reason
        algorithm = getattr(self, "algorithm", None)
        if reason is not None and isinstance(algorithm, BlockStepping):
            algorithm.request_stop()

    # -- construction -------------------------------------------------------
    def _build(self):
        from fmpy import read_model_description

        system = self.system
        if system.step_order and self.processes != 1:
            raise InputError([Problem(_system_file(system), f"processes = {self.processes}",
                                      "the system declares a sequential order of exchange, in which each component "
                                      "waits for the outputs of the one before it, so one process steps them all",
                                      "run it without --processes")])
        decimations = [decimation_factor(c.step_size, system.base_step, str(system.origin or system.name),
                                         f"Component '{c.name}' osp:StepSizeHint") for c in system.components]
        for fmu in sorted({str(c.fmu) for c in system.components}):
            check_fmu_archive(fmu)  # zip-slip, symlinks, zip bombs: before fmpy extracts anything
        descriptions = {c.name: as_exchanged_types(read_model_description(str(c.fmu))) for c in system.components}
        self._check_parameters(descriptions)
        problems = connection_type_problems(system, descriptions)
        if problems:
            raise InputError(problems)
        # A binary that crashes when loaded would take the master with it: load each FMU in a child first.
        probe_fmus((c.fmu, component_file(system, c), c.name, descriptions[c.name].coSimulation.modelIdentifier)
                   for c in system.components)
        self.plan = plan_exchange(system, descriptions)
        try:
            for component in system.components:
                slave = open_slave(component.name, component.fmu, self.plan.inputs[component.name],
                                   self.plan.outputs[component.name], display=component_file(system, component),
                                   model_description=descriptions[component.name])
                self.slaves.append(slave)
                parameters = dict(component.parameters)
                parameters.update({name: value for (instance, name), value in self.overrides.items()
                                   if instance == component.name})
                slave.set_parameters(parameters)
                self.parameters[component.name] = parameters
        except BaseException:
            self.close()
            raise
        options = {} if self.step_loop is None else {"step_loop": self.step_loop}
        if self.processes != 1:
            options["processes"] = self.processes
        try:
            exchange = self._exchange()
            self.algorithm = self.algorithm_class(self.slaves, decimations, exchange, system.base_step,
                                                  system.start_time, **options)
        except ValueError as error:  # several processes without the C loop
            self.close()
            if self.processes == 1:
                raise
            raise InputError([Problem(_system_file(system), f"processes = {self.processes}", str(error),
                                      "run it in one process")]) from None
        except BaseException:  # every instance is freed, whatever stopped the set-up
            self.close()
            raise
        self.decimations = dict(zip((c.name for c in system.components), decimations))

    def _exchange(self):
        """For every slave, the ``(source slave, source output index, input index)`` of each input it is fed."""
        index = {c.name: i for i, c in enumerate(self.system.components)}
        exchange = []
        for component, slave in zip(self.system.components, self.slaves):
            feeds = []
            for source, output, input_name in self.plan.feeds[component.name]:
                source_slave = self.slaves[index[source]]
                feeds.append((index[source], source_slave.output_names.index(output),
                              slave.input_names.index(input_name)))
            exchange.append(feeds)
        return exchange

    def _check_parameters(self, descriptions):
        """Every override names a parameter of a known instance, with a value of its type; all problems at once.

        Problems name the system's file and the FMU inside it (never a
        temporary extraction folder) and suggest the closest names.
        """
        problems = []
        for (instance, name), value in self.overrides.items():
            element = f"--param {instance}.{name}"
            if instance not in descriptions:
                problems.append(Problem(_system_file(self.system), element,
                                        f"no instance '{instance}' in system '{self.system.name}'"
                                        f"{did_you_mean(instance, descriptions)}; instances: "
                                        f"{', '.join(sorted(descriptions))}"))
                continue
            component = self.system.component(instance)
            file = component_file(self.system, component)
            variables = {v.name: v for v in descriptions[instance].modelVariables}
            parameters = [v for v, variable in variables.items() if variable.causality == "parameter"
                          and variable.variability != "constant"]
            variable = variables.get(name)
            if variable is None:
                problems.append(Problem(file, element, f"the FMU has no variable '{name}'"
                                        f"{did_you_mean(name, parameters)}",
                                        f"its parameters: {', '.join(sorted(parameters)) or 'none'}"))
            elif variable.causality != "parameter" or variable.variability == "constant":
                what = "a constant" if variable.variability == "constant" else f"of causality {variable.causality}"
                problems.append(Problem(file, element, f"'{name}' is {what} in the FMU, not a parameter"
                                        f"{did_you_mean(name, parameters)}",
                                        f"its parameters: {', '.join(sorted(parameters)) or 'none'}"))
            else:
                error = value_problem(variable.type, value)
                if error:
                    problems.append(Problem(file, element, f"{value!r} {error}",
                                            f"give {EXPECTED.get(variable.type, 'a value of its type')}"))
        if problems:
            raise InputError(problems)

    @property
    def columns(self):
        """Result column names: ``time``, then ``instance.connector`` for every output."""
        return ["time"] + [f"{s.name}.{o}" for s in self.slaves for o in s.output_names]

    @property
    def column_kinds(self):
        """The FMI type of every column of :attr:`columns` as exchanged: ``"Real"``, ``"Integer"`` or ``"Boolean"``."""
        return ["Real"] + [exchange_kind(s.variables[o].type) for s in self.slaves for o in s.output_names]

    def add_observer(self, observer: Observer):
        self.observers.append(observer)

    def add_manipulator(self, manipulator: Manipulator):
        self.manipulators.append(manipulator)

    # -- running ------------------------------------------------------------
    def initialize(self, stop_time):
        """Initialise every instance in SSD order (see module docstring)."""
        for i, slave in enumerate(self.slaves):
            self.algorithm.feed_inputs(i)
            slave.initialize(self.system.start_time, stop_time)
            slave.get_outputs()

    def prepare(self, stop_time=None):
        """Initialise the instances now (:meth:`run` then starts stepping); :class:`InputError` if one refuses.

        A runner calls this before it writes anything, so that an FMU that
        refuses its parameters (bad input, exit 2) leaves no results behind.
        Every instance is freed when this raises.
        """
        stop_time = self.system.stop_time if stop_time is None else stop_time
        self.started_at = now_utc()
        began = wallclock.perf_counter()
        try:
            self.initialize(stop_time)
        except RunError as error:  # the FMU refused its parameters: bad input, not a failed run
            self.close()
            component = self.system.component(error.instance) if error.instance else None
            message = str(error)
            if error.instance and message.startswith(f"{error.instance}: "):
                message = message[len(error.instance) + 2:]  # the element column names it already
            raise InputError([Problem(component_file(self.system, component), error.instance or "-",
                                      f"{message}; check its parameter values")]) from None
        except BaseException:
            self.close()
            raise
        self._prepared = wallclock.perf_counter() - began

    def run(self, stop_time=None, progress=None, progress_every=200):
        """Initialise (unless :meth:`prepare` did), step to ``stop_time`` and finish; return a :class:`RunOutcome`.

        Parameters
        ----------
        stop_time : float, optional
            Defaults to the system's DefaultExperiment stop time [s].
        progress : callable, optional
            Called as ``progress(time)`` every ``progress_every`` base steps.
        """
        stop_time = self.system.stop_time if stop_time is None else stop_time
        start = self.system.start_time
        n_steps = int(round((stop_time - start) / self.system.base_step))
        algorithm = self.algorithm
        t = start
        began = wallclock.perf_counter()
        init_wall = 0.0
        outcome = None
        try:
            earlier = self._prepared  # initialised by prepare() before this call, taking that long
            if earlier is None:
                self.prepare(stop_time)
            buffers = [s.output_values for s in self.slaves]
            for observer in self.observers:
                observer.start(self.columns, buffers, self.column_kinds)
            for manipulator in self.manipulators:
                manipulator.start(self)
            for observer in self.observers:
                observer.observe(t)
            init_wall = wallclock.perf_counter() - began + (earlier or 0.0)
            began = wallclock.perf_counter()
            if self._blockwise():
                t = self._step_blocks(n_steps, progress, progress_every)
            elif self.processes != 1:
                raise RunError(f"stepping in {self.processes} processes needs whole blocks of steps: "
                               "run without manipulators and with observers that take rows, or in one process")
            else:
                t = self._step_each(n_steps, progress, progress_every)
            outcome = RunOutcome("completed", t, n_steps, wallclock.perf_counter() - began)
        except RunError as error:
            done = algorithm.tick
            outcome = RunOutcome("failed", algorithm.time_at(done), done, wallclock.perf_counter() - began,
                                 error=str(error), instance=error.instance, variable=getattr(error, "variable", None))
        except (KeyboardInterrupt, TerminationRequested) as signal_:
            done = algorithm.tick
            requested = isinstance(signal_, TerminationRequested)
            why = str(signal_) if requested else "interrupted (Ctrl-C)"
            outcome = RunOutcome("interrupted", algorithm.time_at(done), done, wallclock.perf_counter() - began,
                                 error=why, signal=self.stop_signal if requested else signal.SIGINT)
        finally:
            for observer in self.observers:
                try:
                    observer.finish()
                except Exception:  # one broken observer must not cost the others their data
                    pass
            self.close()
        outcome.init_wall_time = init_wall
        return outcome

    def _blockwise(self):
        """Whether the run can go a block of steps at a time: an algorithm that advances blocks, no manipulator
        (every :class:`~orchestrator.observer.interface.Observer` takes rows)."""
        return isinstance(self.algorithm, BlockStepping) and not self.manipulators

    def _step_each(self, n_steps, progress, progress_every):
        """Step one base step at a time: manipulators act and observers look between any two steps."""
        step = self.algorithm.step
        observe = [o.observe for o in self.observers]
        manipulate = [m.apply for m in self.manipulators]
        t = self.algorithm.time_at(self.algorithm.tick)
        for steps in range(1, n_steps + 1):
            if self.stop_reason is not None:
                raise TerminationRequested(self.stop_reason)
            t = step()
            for apply in manipulate:
                apply(t)
            for observer in observe:
                observer(t)
            if progress is not None and steps % progress_every == 0:
                progress(t)
        return t

    def _step_blocks(self, n_steps, progress, progress_every):
        """Step ``progress_every`` base steps at a time (:meth:`FixedStepAlgorithm.advance`).

        The rows of a block reach the observers before a failure in it is
        raised, so every completed step is recorded. A stop request ends the
        block after the base step in progress (:meth:`FixedStepAlgorithm.request_stop`).
        """
        import numpy as np

        algorithm = self.algorithm
        block = max(1, min(progress_every, n_steps))
        rows = np.empty((block, len(self.columns))) if self.observers else None
        observe = [o.observe_rows for o in self.observers]
        steps = 0
        t = algorithm.time_at(algorithm.tick)
        while steps < n_steps:
            if self.stop_reason is not None:
                raise TerminationRequested(self.stop_reason)
            done, failure = algorithm.advance(min(block, n_steps - steps), rows)
            if done:
                steps += done
                t = algorithm.time_at(algorithm.tick)
                for observer in observe:
                    observer(rows[:done])
            if failure is not None:
                raise failure
            if progress is not None and steps % progress_every == 0:
                progress(t)
        return t

    def close(self):
        """End any other stepping processes, then terminate and free every instance."""
        close = getattr(getattr(self, "algorithm", None), "close", None)
        if close is not None:
            close()
        for slave in self.slaves:
            slave.close()


def exchange_algorithm(system, algorithm=FixedStepAlgorithm):
    """The algorithm class a run of ``system`` uses: ``algorithm``, or for a system that declares a step order
    (``System.step_order``) :class:`~orchestrator.algorithm.sequential.SequentialAlgorithm` in that order in place
    of either Jacobi one (docs/MASTER.md, "Order of exchange")."""
    if not system.step_order or algorithm not in (FixedStepAlgorithm, ReferenceAlgorithm):
        return algorithm
    problems = step_order_problems(system, _system_file(system), "step_order")  # a System built in code is unchecked
    if problems:
        raise InputError(problems)
    index = {component.name: i for i, component in enumerate(system.components)}
    return functools.partial(SequentialAlgorithm, order=[index[name] for name in system.step_order])


def connection_type_problems(system, model_descriptions):
    """One problem per connection this master cannot exchange: between String variables, or between two types
    (a Real output into an Integer input; ``check`` says so for an SSD, this also for a system built in Python)."""
    problems = []
    for connection in system.connections:
        ends = [{v.name: v for v in model_descriptions[element].modelVariables}.get(connector)
                for element, connector in ((connection.start_element, connection.start_connector),
                                           (connection.end_element, connection.end_connector))]
        if None in ends:  # a name the FMU does not have: FmuSlave says which
            continue
        where = f"connection {connection.source} -> {connection.target}"
        kinds = [exchange_kind(end.type) for end in ends]
        if None in kinds:
            what = ends[kinds.index(None)].type
            problems.append(Problem(_system_file(system), where, f"connects {what} variables, which this master "
                                    "does not exchange", "remove the connection or set the value as a parameter"))
        elif kinds[0] != kinds[1]:
            problems.append(Problem(_system_file(system), where,
                                    f"connects {with_article(ends[0].type)} to {with_article(ends[1].type)}",
                                    "connect variables of the same type"))
    return problems


def _system_file(system):
    return str(system.origin) if system.origin is not None else f"system '{system.name}'"


def component_file(system, component):
    """The file to name for a component's problem: ``ssp/ledges.ssp (resources/LQR.fmu)`` for an archive
    (not the temporary folder it was unpacked into), else the FMU's path; the system's name without one."""
    if component is None:
        return system.name
    if system.origin is not None and component.source and Path(system.origin).is_file():
        return f"{system.origin} ({component.source})"
    return component.fmu
