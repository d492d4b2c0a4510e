"""The established masters on the chain's ``.ssp``: fmpy's ``simulate_ssp`` and libcosim (libcosimpy).

Run as a script, one master per process (each extracts the FMUs its own way;
fmpy's ``freeInstance`` unloads pythonfmu's library and libcosim deletes its
extracted FMUs when an execution ends, which must not affect the other runs)::

    python benchmarks/external_masters.py fmpy     CHAIN.ssp --steps 4000 --repeat 5
    python benchmarks/external_masters.py libcosim CHAIN.ssp --steps 4000 --repeat 5 [--observer file|last|none]

Prints one JSON object on its last line: the stepping time of every run
(warm-up excluded), steps, and the final ``lag3.y`` for the cross-check.

What is timed
-------------
* fmpy: ``simulate_ssp`` from the end of the last FMU's initialisation to the
  first ``free_fmu`` (its stepping loop, which records every connector of every
  step in a Python list); the SSD's parameter bindings are not applied by
  ``simulate_ssp``, so the same values are passed as its ``parameter_set``.
* libcosim: ``execution.step(steps)`` on a fresh execution loaded from the
  ``.ssp`` (base step from its ``osp:FixedStepAlgorithm``), with a file
  observer (CSV of every variable, libcosim's recording), the last-value
  observer, or none.
"""

import argparse
import json
import shutil
import sys
import tempfile
import time


def run_fmpy(ssp, steps, h, parameters):
    from fmpy.ssp import simulation
    from fmpy.ssp.ssd import Parameter, ParameterSet

    marks = {}
    instantiate, free = simulation.instantiate_fmu, simulation.free_fmu

    def timed_instantiate(*args, **kwargs):
        result = instantiate(*args, **kwargs)
        marks["start"] = time.perf_counter()
        return result

    def timed_free(component):
        marks.setdefault("stop", time.perf_counter())
        return free(component)

    parameter_set = ParameterSet(name="chain")
    for name, value in parameters.items():
        parameter = Parameter(name=name)
        parameter.type, parameter.value = "Real", value
        parameter_set.parameters.append(parameter)
    simulation.instantiate_fmu, simulation.free_fmu = timed_instantiate, timed_free
    try:
        # simulate_ssp accumulates time (t += h) while t < stop: stop half a step early for exactly `steps`.
        rows = simulation.simulate_ssp(ssp, start_time=0.0, stop_time=(steps - 0.5) * h, step_size=h,
                                       parameter_set=parameter_set)
    finally:
        simulation.instantiate_fmu, simulation.free_fmu = instantiate, free
    assert len(rows) == steps, (len(rows), steps)
    return marks["stop"] - marks["start"], float(rows["lag3.y"][-1])


def run_libcosim(ssp, steps, observer):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    execution = CosimExecution.from_ssp_file(ssp)
    folder = None
    last = CosimObserver.create_last_value()
    execution.add_observer(last)  # to read lag3.y at the end (cheap: last values only)
    if observer == "file":
        folder = tempfile.mkdtemp(prefix="libcosim_obs_")
        execution.add_observer(CosimObserver.create_to_dir(folder))
    began = time.perf_counter()
    ok = execution.step(steps)
    elapsed = time.perf_counter() - began
    assert ok, "libcosim step failed"
    lag3 = execution.slave_index_from_instance_name("lag3")
    y = [v.reference for v in execution.slave_variables(lag3) if v.name == b"y"][0]
    value = last.last_real_values(lag3, [y])[0]
    del execution
    if folder:
        shutil.rmtree(folder, ignore_errors=True)
    return elapsed, value


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("master", choices=("fmpy", "libcosim"))
    parser.add_argument("ssp")
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--step-size", type=float, default=0.005)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--observer", choices=("file", "last", "none"), default="file")
    parser.add_argument("--parameters", default="{}", help="JSON {instance.name: value} for fmpy")
    args = parser.parse_args(argv)
    if args.master == "libcosim":
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

        log_output_level(CosimLogLevel.ERROR)
    parameters = json.loads(args.parameters)
    times, value = [], None
    for i in range(args.repeat + 1):  # the first run is the warm-up
        if args.master == "fmpy":
            elapsed, value = run_fmpy(args.ssp, args.steps, args.step_size, parameters)
        else:
            elapsed, value = run_libcosim(args.ssp, args.steps, args.observer)
        if i:
            times.append(elapsed)
    sys.stdout.flush()
    print(json.dumps({"master": args.master, "observer": args.observer if args.master == "libcosim" else "rows",
                      "steps": args.steps, "times": times, "lag3_y": value}))


if __name__ == "__main__":
    main()
