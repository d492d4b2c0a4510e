"""Executions kept between the cases a worker runs: built once per system, reset for every further case.

Building an :class:`~orchestrator.run.execution.Execution` checks every FMU
archive, reads its model description (twice), probes the FMUs and
instantiates them; for a pythonfmu FMU instantiating also runs its slave
script again, which may import its modules anew. For a 25 s case of the
project's ledges system that was about 0.2 s of the 0.8–1 s a case took in a
worker (``benchmarks/profiles/campaign_case_before.pyinstrument.txt``). A
worker runs many cases of the same few systems, so :class:`ExecutionPool`
keeps each system's execution after its run, and the next case of that system
resets it (:meth:`ReusableExecution.restart`) instead of building a new one.

Identical results: :meth:`~orchestrator.fmi.slave.FmuSlave.reset` puts every
instance back into its state right after instantiation (``fmi2Reset``) with
its exchange buffers zeroed; the algorithm is made anew by the very call the
execution's construction made (so no state of a run survives in it, e.g. the
C loop's record of the inputs it last gave, :mod:`orchestrator.algorithm.native_loop`);
the case's parameters are set over the SSP's bindings exactly as a new
execution sets them, and the instances are initialised again. ``tests/test_campaign_reuse.py``
runs different cases (systems, parameters, seeds, failures) in shuffled order
through the pool and compares every recorded column bit for bit with fresh
single runs.
"""

from collections import OrderedDict

from ..algorithm.fixed_step import FixedStepAlgorithm
from ..errors import RunError
from ..run.execution import Execution, exchange_algorithm

#: Idle executions a pool keeps (the least recently used is freed first): a campaign has a few systems.
IDLE_LIMIT = 4


class ReusableExecution(Execution):
    """An :class:`~orchestrator.run.execution.Execution` whose instances survive its run, for :meth:`restart`.

    At the end of a run (:meth:`close`, which ``run`` calls) the instances
    are kept instead of freed; :meth:`dispose` frees them for good. An
    instance that ended in ``fmi2Error``/``fmi2Fatal`` cannot be reset: it is
    closed as usual, and the execution is no longer :attr:`reusable`.
    Parameters are those of :class:`~orchestrator.run.execution.Execution`.
    """

    def __init__(self, system, overrides=None, algorithm=FixedStepAlgorithm, **options):
        self._keep = False  # while building, a failure frees what was instantiated (Execution._build)
        self._make_algorithm = None
        algorithm = exchange_algorithm(system, algorithm)  # the closure below hides it from Execution's choice

        def make_algorithm(*args, **kwargs):  # remembers how the construction made it: restart() makes it anew
            self._make_algorithm = lambda: algorithm(*args, **kwargs)
            return self._make_algorithm()

        super().__init__(system, overrides, make_algorithm, **options)
        self.algorithm_class = algorithm
        self._keep = True

    @property
    def reusable(self):
        """Whether :meth:`restart` can reuse every instance."""
        return self._keep and all(slave.alive and slave.worst_status < 3 for slave in self.slaves)

    def close(self):
        """End of a run: keep the instances for :meth:`restart`; close those that failed beyond reset."""
        if not self._keep:
            super().close()
            return
        for slave in self.slaves:
            if slave.worst_status >= 3:  # FMI 2.0: after fmi2Error only freeing, after fmi2Fatal nothing
                slave.close()

    def dispose(self):
        """Terminate and free every instance (the execution cannot run again)."""
        self._keep = False
        super().close()

    def restart(self, overrides, stop_time):
        """Make this execution what ``Execution(system, overrides)`` and ``prepare(stop_time)`` would make.

        Every instance is reset (``fmi2Reset``), given the SSP's bindings
        with ``overrides`` over them, and initialised; observers and
        manipulators are dropped (add the new run's, then call ``run``).

        Parameters
        ----------
        overrides : dict
            ``{(instance, name): value}``, checked as a new execution checks them.
        stop_time : float
            [s], for ``fmi2SetupExperiment``.

        Raises
        ------
        InputError
            An override names no parameter or has a value of the wrong type
            (nothing was reset), or an FMU refuses its parameters.
        RunError
            An instance cannot be reset.
        """
        if not self.reusable:
            raise RunError(f"system '{self.system.name}': this execution's instances cannot be reused")
        self.overrides = dict(overrides or {})
        self._check_parameters({slave.name: slave.model_description for slave in self.slaves})
        self.observers, self.manipulators = [], []
        self.stop_signal, self.stop_reason = None, None
        self.parameters = {}
        for component, slave in zip(self.system.components, self.slaves):
            slave.reset()
            # The bindings, then the overrides of this instance: as Execution._build sets them.
            parameters = dict(component.parameters)
            parameters.update({name: value for (instance, name), value in self.overrides.items()
                               if instance == component.name})
            slave.set_parameters(parameters)
            self.parameters[component.name] = parameters
        self.algorithm = self._make_algorithm()  # packs the (zeroed) buffers anew; tick 0
        self.prepare(stop_time)


class ExecutionPool:
    """Idle :class:`ReusableExecution` objects by key (e.g. campaign and system), reused run after run.

    Not thread-safe: a worker process runs one case at a time
    (:attr:`~.worker.WorkerProcess.lock`).
    """

    def __init__(self, limit=IDLE_LIMIT):
        self.limit = limit
        self._idle = OrderedDict()
        #: Executions built and reused (how often :meth:`acquire` did each), for tests and benchmarks.
        self.built = self.reused = 0

    def acquire(self, key, system, overrides, stop_time):
        """An execution of ``system`` with ``overrides``: the idle one under ``key`` restarted, or a new one.

        Returns
        -------
        ReusableExecution
            Prepared when reused; a new one is prepared by its ``run``.
            Give it back with :meth:`release` whatever happens.
        """
        execution = self._idle.pop(key, None)
        if execution is None:
            self.built += 1
            return ReusableExecution(system, overrides)
        try:
            execution.restart(overrides, stop_time)
        except BaseException:
            execution.dispose()
            raise
        self.reused += 1
        return execution

    def release(self, key, execution, keep=True):
        """Keep ``execution`` under ``key`` for the next run if it can be reused (and ``keep``), else free it."""
        if not (keep and execution.reusable):
            execution.dispose()
            return
        previous = self._idle.pop(key, None)
        if previous is not None and previous is not execution:
            previous.dispose()
        self._idle[key] = execution
        while len(self._idle) > self.limit:
            _, oldest = self._idle.popitem(last=False)
            oldest.dispose()

    def clear(self):
        """Free every idle execution."""
        while self._idle:
            _, execution = self._idle.popitem(last=False)
            execution.dispose()
