"""The FMI floor: the same FMUs stepped with nothing but the FMI calls.

* :class:`ChainFloor` — the 3-Lag chain (:mod:`chain`) driven by bare fmpy:
  per macro step exactly the calls every master makes (two ``fmi2SetReal``,
  three ``fmi2DoStep``, three ``fmi2GetReal``, one value each), as raw ctypes
  calls (``fmu.dll.fmi2SetReal`` ...) on preallocated arrays, in a loop with
  nothing else in it. Also fmpy's high-level ``setReal``/``doStep``/``getReal``
  loop for reference, and the cost of each single call.
* :func:`ledges_floor` — the same for a SeaVis system: the FMI calls and value
  copies of our master's schedule, as straight-line code with no status or
  NaN checks, on slaves set up by :class:`orchestrator.run.execution.Execution`.
"""

import math
import time

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

import chain


class ChainFloor:
    """Three Lag instances, instantiated and initialised by fmpy, for the floor loops."""

    def __init__(self, lag_fmu):
        from orchestrator.fmi.slave import _extract_once  # one extraction per process, as our master does

        description = read_model_description(str(lag_fmu))
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        folder = _extract_once(str(lag_fmu))
        self.fmus = []
        for name, tau in chain.TAUS.items():
            fmu = FMU2Slave(guid=description.guid, unzipDirectory=folder,
                            modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
            fmu.instantiate()
            self.fmus.append(fmu)
        self.reset()

    def reset(self):
        """Fresh instances' state: y = 0, parameters set, initialised."""
        for fmu, (name, tau) in zip(self.fmus, chain.TAUS.items()):
            fmu.reset()
            fmu.setupExperiment(startTime=0.0)
            fmu.setReal([self.vr["tau"]], [tau])
            if name == "lag1":
                fmu.setReal([self.vr["u"]], [1.0])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()

    def raw(self, steps, h=chain.BASE_STEP):
        """Bare ctypes loop; returns (seconds, final lag3.y)."""
        self.reset()
        f1, f2, f3 = self.fmus
        c1, c2, c3 = f1.component, f2.component, f3.component
        set2, set3 = f2.dll.fmi2SetReal, f3.dll.fmi2SetReal
        do1, do2, do3 = f1.dll.fmi2DoStep, f2.dll.fmi2DoStep, f3.dll.fmi2DoStep
        get1, get2, get3 = f1.dll.fmi2GetReal, f2.dll.fmi2GetReal, f3.dll.fmi2GetReal
        u = (fmi2ValueReference * 1)(self.vr["u"])
        y = (fmi2ValueReference * 1)(self.vr["y"])
        y1, y2, y3 = (fmi2Real * 1)(), (fmi2Real * 1)(), (fmi2Real * 1)()
        began = time.perf_counter()
        for k in range(steps):
            t = k * h
            set2(c2, u, 1, y1)  # Jacobi: lag2 and lag3 get the outputs of the previous step
            set3(c3, u, 1, y2)
            do1(c1, t, h, 1)
            do2(c2, t, h, 1)
            do3(c3, t, h, 1)
            get1(c1, y, 1, y1)
            get2(c2, y, 1, y2)
            get3(c3, y, 1, y3)
        return time.perf_counter() - began, y3[0]

    def high_level(self, steps, h=chain.BASE_STEP):
        """fmpy's setReal/doStep/getReal (lists in, lists out); returns (seconds, final lag3.y)."""
        self.reset()
        f1, f2, f3 = self.fmus
        u, y = [self.vr["u"]], [self.vr["y"]]
        y1 = y2 = y3 = [0.0]
        began = time.perf_counter()
        for k in range(steps):
            t = k * h
            f2.setReal(u, y1)
            f3.setReal(u, y2)
            f1.doStep(t, h)
            f2.doStep(t, h)
            f3.doStep(t, h)
            y1, y2, y3 = f1.getReal(y), f2.getReal(y), f3.getReal(y)
        return time.perf_counter() - began, y3[0]

    def call_costs(self, calls=20000):
        """Seconds per single raw call into one Lag instance: fmi2SetReal, fmi2DoStep, fmi2GetReal (one value)."""
        self.reset()
        fmu = self.fmus[1]
        c, dll = fmu.component, fmu.dll
        u = (fmi2ValueReference * 1)(self.vr["u"])
        y = (fmi2ValueReference * 1)(self.vr["y"])
        value = (fmi2Real * 1)(0.5)
        costs = {}
        for name, args in (("fmi2SetReal", (c, u, 1, value)), ("fmi2DoStep", (c, 0.0, 0.005, 1)),
                           ("fmi2GetReal", (c, y, 1, value))):
            function = getattr(dll, name)
            best = float("inf")
            for _ in range(3):
                began = time.perf_counter()
                for _ in range(calls):
                    function(*args)
                best = min(best, time.perf_counter() - began)
            costs[name] = best / calls
        return costs

    def close(self):
        for fmu in self.fmus:
            fmu.terminate()
            fmu.fmi2FreeInstance(fmu.component)  # not freeInstance(): keep pythonfmu's library loaded


def ledges_floor(system, stop_time=None):
    """Seconds for the FMI calls and value copies of ``system``'s schedule alone; returns (seconds, steps).

    The slaves are instantiated, parameterised and initialised by our
    :class:`~orchestrator.run.execution.Execution`; the loop is generated
    straight-line code with raw ctypes calls and no checks of any kind.
    """
    import numpy as np

    from orchestrator.run.execution import Execution

    execution = Execution(system)
    stop_time = system.stop_time if stop_time is None else stop_time
    steps = int(round((stop_time - system.start_time) / system.base_step))
    try:
        execution.initialize(stop_time)
        algorithm = execution.algorithm
        slaves = execution.slaves
        namespace = {}
        index = {s.name: i for i, s in enumerate(slaves)}
        feeds = [[] for _ in slaves]
        for component in system.components:
            for source, output, input_name in execution.plan.feeds[component.name]:
                i, src = index[component.name], index[source]
                feeds[i].append((slaves[src].output_names.index(output), src, slaves[i].input_names.index(input_name)))
        for i, s in enumerate(slaves):  # ledges exchanges Reals only: one group each way (FmuSlave.calls)
            calls = s.calls
            namespace.update({f"c{i}": calls.component, f"do{i}": calls.do_step, f"iv{i}": s.input_values,
                              f"ov{i}": s.output_values,
                              **({f"set{i}": calls.inputs[0].function, f"ir{i}": calls.inputs[0].refs}
                                 if calls.inputs else {}),
                              **({f"get{i}": calls.outputs[0].function, f"or{i}": calls.outputs[0].refs}
                                 if calls.outputs else {}),
                              f"ivm{i}": memoryview(np.frombuffer(s.input_values)) if len(s.input_values) else None,
                              f"ovm{i}": memoryview(np.frombuffer(s.output_values)) if len(s.output_values) else None,
                              f"h{i}": algorithm.decimations[i] * system.base_step})
        period = math.lcm(*algorithm.decimations)  # the rate pattern repeats after this many base ticks
        lines = ["def loop(steps, h, t0):", "    for k in range(steps):", "        t = t0 + k * h"]
        if period > 1:
            lines.append(f"        phase = k % {period}")
        for phase in range(period):
            due = [i for i, n in enumerate(algorithm.decimations) if phase % n == 0]
            pad = " " * (12 if period > 1 else 8)
            if period > 1:
                lines.append(f"        {'if' if phase == 0 else 'elif'} phase == {phase}:")
            for i in due:
                lines += [f"{pad}ivm{i}[{d}] = ovm{src}[{o}]" for o, src, d in feeds[i]]
            for i in due:
                if len(slaves[i].input_values):
                    lines.append(f"{pad}set{i}(c{i}, ir{i}, {len(slaves[i].input_values)}, iv{i})")
                lines.append(f"{pad}do{i}(c{i}, t, h{i}, 1)")
            for i in due:
                if len(slaves[i].output_values):
                    lines.append(f"{pad}get{i}(c{i}, or{i}, {len(slaves[i].output_values)}, ov{i})")
        exec(compile("\n".join(lines) + "\n", "<ledges floor>", "exec"), namespace)
        began = time.perf_counter()
        namespace["loop"](steps, system.base_step, system.start_time)
        return time.perf_counter() - began, steps
    finally:
        execution.close()
