"""Interoperability: run our SSPs in libcosim, export systems built in Python, compare trajectories.

The project's FMUs and SSPs are meant to run unchanged in other masters
(``docs/INTEROP.md``). This module holds what the tests and users need for that:

* :func:`run_libcosim` -- run an ``.ssp`` archive, an unpacked SSP folder or
  its ``SystemStructure.ssd`` in the Open Simulation Platform's libcosim (the
  ``libcosimpy`` package) and return every recorded variable on the base-step
  grid, like our ``results.csv``;
* :func:`compare_series` -- the largest difference per variable between two
  such series (ours from :func:`orchestrator.results.read.load_series`);
* :func:`load_system_description` / :func:`export_system` -- what
  ``python -m orchestrator export`` does: a registered scenario's system, or a
  user's Python function returning one, written as an ``.ssp``.

How libcosim runs a system (libcosim 0.11, in libcosimpy 0.0.6)
---------------------------------------------------------------
libcosim reads the base step from
``osp:Algorithm/osp:FixedStepAlgorithm/@baseStepSize`` (the ``osp:Algorithm``
wrapper is required) and each component's ``osp:StepSizeHint``. Its
``fixed_step_algorithm`` steps a component with hint ``n·h`` at base steps
``k = 0, n, 2n, ...`` over ``t_{k+n} - t_k``, like ours, but it transfers an
output over a connection only when the *step counter after the step* is a
multiple of ``lcm(n_source, n_target)``, and its observer samples a component
when it finishes a step: the recorded outputs of a slow component are ours
delayed by ``n - 1`` base steps. It initialises all instances at once with
inputs from the producers' start values, where ours initialises in SSD order.
docs/INTEROP.md (section 2) gives what this means for the shipped systems and
shows their results bit-identical to ours.
"""

import ctypes
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Mapping, Optional, Sequence

import numpy as np

from orchestrator.errors import InputError

OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"

_NANO = 1_000_000_000


# -- the experiment of an SSD ---------------------------------------------------------

@dataclass(frozen=True)
class Experiment:
    """``ssd:DefaultExperiment`` of a system: start and stop time, base step [s]."""

    start_time: float
    stop_time: Optional[float]
    base_step: float


def _ssd_root(path):
    from orchestrator.archive import parse_xml, parse_xml_file, read_member

    path = Path(path)
    if path.is_dir():
        return parse_xml_file(path / "SystemStructure.ssd")
    if path.suffix.lower() == ".ssd":
        return parse_xml_file(path)
    return parse_xml(read_member(path, "SystemStructure.ssd"), f"{path}!SystemStructure.ssd")


def _instance_order(path):
    """Instance name -> position in the SSD's ``ssd:Elements``."""
    root = _ssd_root(path)
    names = [element.get("name") for element in root.findall(f"{{{SSD_NS}}}System/{{{SSD_NS}}}Elements/"
                                                              f"{{{SSD_NS}}}Component")]
    return {name: i for i, name in enumerate(names)}


def read_experiment(path) -> Experiment:
    """The :class:`Experiment` of an ``.ssp`` archive, an SSP folder or an ``.ssd`` file."""
    root = _ssd_root(path)
    experiment = root.find(f"{{{SSD_NS}}}DefaultExperiment")
    if experiment is None:
        raise InputError.single(str(path), "ssd:DefaultExperiment", "is missing",
                                "add one with the osp:FixedStepAlgorithm annotation (see the ICD)")
    step = experiment.find(f"{{{SSD_NS}}}Annotations/{{{SSC_NS}}}Annotation/{{{OSP_NS}}}Algorithm/"
                           f"{{{OSP_NS}}}FixedStepAlgorithm")
    if step is None or step.get("baseStepSize") is None:
        raise InputError.single(str(path), "osp:FixedStepAlgorithm", "is missing (libcosim needs it)",
                                'add <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.005"/></osp:Algorithm>')
    stop = experiment.get("stopTime")
    return Experiment(float(experiment.get("startTime", 0.0)), float(stop) if stop is not None else None,
                      float(step.get("baseStepSize")))


# -- libcosim -------------------------------------------------------------------------

@dataclass
class LibcosimRun:
    """What :func:`run_libcosim` recorded.

    Attributes
    ----------
    series : dict
        ``"time"`` then ``"instance.variable"`` -> numpy array on the base-step
        grid ``t0 + j·h``, ``j = 0 .. N`` (a component's value held between the
        steps at which libcosim sampled it), as in our ``results.csv``.
    sample_steps : dict
        ``"instance.variable"`` -> the base-step numbers at which libcosim's
        time-series observer sampled it: ``0`` and the end of every step of
        that component (``0, 4, 8, ...`` for a component stepping at 50 Hz).
    slave_index : dict
        Instance name -> libcosim slave index (libcosim numbers them in its own
        order, not the SSD's).
    step_sizes : dict
        Instance name -> its step size [s] as libcosim ran it (from the sampled
        step numbers).
    base_step : float
    """

    series: Dict[str, np.ndarray]
    sample_steps: Dict[str, np.ndarray]
    slave_index: Dict[str, int]
    step_sizes: Dict[str, float]
    base_step: float
    wall_time: float = 0.0
    variables: Dict[str, tuple] = field(default_factory=dict)


_LOG_LEVELS = {"trace": "TRACE", "debug": "DEBUG", "info": "INFO", "warning": "WARNING", "error": "ERROR",
               "fatal": "FATAL"}


def _libcosim():
    try:
        from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy._internal import get_last_error_message, libcosimc
    except ImportError as error:  # pragma: no cover - libcosimpy is a test dependency
        raise RuntimeError(f"libcosimpy is not installed ({error}); `pip install libcosimpy`") from None
    return (CosimExecution, CosimObserver, CosimVariableType, CosimVariableCausality, CosimLogLevel,
            log_output_level, libcosimc, get_last_error_message)


def _real_samples(libcosimc, observer, slave, reference, count):
    """All samples of one Real from a time-series observer: (step numbers, values).

    Calls libcosimc's ``cosim_observer_slave_get_real_samples`` directly:
    libcosimpy 0.0.6's wrapper trims its result by the number of zero step
    numbers, which drops a real sample whenever step 0 is among them.
    """
    values = (ctypes.c_double * count)()
    steps = (ctypes.c_int64 * count)()
    times = (ctypes.c_int64 * count)()
    function = libcosimc().cosim_observer_slave_get_real_samples
    function.restype = ctypes.c_int64
    function.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int64, ctypes.c_size_t,
                         type(values), type(steps), type(times)]
    got = function(ctypes.cast(observer.ptr(), ctypes.c_void_p), slave, reference, 0, count, values, steps, times)
    if got < 0:
        raise RuntimeError(f"libcosim returned no samples for slave {slave}, reference {reference}")
    return np.array(steps[:got], dtype=np.int64), np.array(values[:got], dtype=float)


def _hold(steps, values, n):
    """Values on steps ``0..n``, each sample held until the next one."""
    full = np.empty(n + 1)
    if len(steps) == 0 or steps[0] != 0:
        raise RuntimeError("libcosim recorded no value at the start time")
    index = np.searchsorted(steps, np.arange(n + 1), side="right") - 1
    full[:] = values[index]
    return full


def run_libcosim(ssp_path, stop_time=None, variables: Optional[Sequence[str]] = None, log_level="warning"):
    """Run an SSP unchanged in libcosim and return a :class:`LibcosimRun`.

    Parameters
    ----------
    ssp_path : str or Path
        An ``.ssp`` archive (libcosim extracts it to a temporary folder), an
        unpacked SSP folder holding ``SystemStructure.ssd`` and the FMUs, or
        that ``.ssd`` file.
    stop_time : float, optional
        Default: the SSD's ``DefaultExperiment`` stop time [s].
    variables : sequence of str, optional
        ``"instance.variable"`` names (Real; inputs allowed); default every Real
        output of every instance, like our ``results.csv``.
    log_level : str
        libcosim's log level ("warning" hides its per-FMU debug chatter).

    Raises
    ------
    RuntimeError
        libcosim could not load or run the system (with libcosim's message).
    KeyError
        A requested variable does not exist.
    """
    import time as wallclock

    (CosimExecution, CosimObserver, CosimVariableType, CosimVariableCausality, CosimLogLevel,
     log_output_level, libcosimc, last_error) = _libcosim()
    log_output_level(getattr(CosimLogLevel, _LOG_LEVELS[log_level]))
    experiment = read_experiment(ssp_path)
    stop = experiment.stop_time if stop_time is None else float(stop_time)
    if stop is None:
        raise InputError.single(str(ssp_path), "ssd:DefaultExperiment", "has no stopTime", "give stop_time")
    h = experiment.base_step
    n = int(round((stop - experiment.start_time) / h))
    try:
        execution = CosimExecution.from_ssp_file(str(ssp_path))
    except AssertionError:
        raise RuntimeError(f"libcosim cannot load {ssp_path}: {last_error()}") from None
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    slave_index = {info.name.decode(): info.index for info in execution.slave_infos()}
    ssd_order = _instance_order(ssp_path)
    catalogue = {}  # name -> (slave, reference, causality)
    order = []
    for instance in sorted(slave_index, key=lambda name: (ssd_order.get(name, len(ssd_order)), name)):
        slave = slave_index[instance]
        for variable in execution.slave_variables(slave):
            if variable.type != CosimVariableType.REAL.value:
                continue
            full = f"{instance}.{variable.name.decode()}"
            catalogue[full] = (slave, variable.reference, variable.causality)
            if variable.causality == CosimVariableCausality.OUTPUT.value:
                order.append(full)
    if variables is None:
        wanted = order
    else:
        missing = [name for name in variables if name not in catalogue]
        if missing:
            raise KeyError(f"not Real variables of {ssp_path}: {', '.join(missing)}")
        wanted = list(variables)
    for name in wanted:
        slave, reference, _ = catalogue[name]
        if not observer.start_time_series(slave, reference, CosimVariableType.REAL):
            raise RuntimeError(f"libcosim cannot observe {name}: {last_error()}")
    began = wallclock.perf_counter()
    target = int(round(stop * _NANO))
    if not execution.simulate_until(target):
        raise RuntimeError(f"libcosim failed running {ssp_path}: {last_error()}")
    wall = wallclock.perf_counter() - began
    series = {"time": np.array([round(experiment.start_time + j * h, 12) for j in range(n + 1)])}
    sample_steps, step_sizes = {}, {}
    for name in wanted:
        slave, reference, _ = catalogue[name]
        steps, values = _real_samples(libcosimc, observer, slave, reference, n + 1)
        sample_steps[name] = steps
        series[name] = _hold(steps, values, n)
        instance = name.split(".", 1)[0]
        if len(steps) > 1 and instance not in step_sizes:
            step_sizes[instance] = float(np.min(np.diff(steps))) * h
    del execution  # frees the FMU instances and removes libcosim's extracted copy
    return LibcosimRun(series, sample_steps, slave_index, step_sizes, h, wall,
                       {name: catalogue[name] for name in wanted})


# -- comparing trajectories ---------------------------------------------------------

@dataclass(frozen=True)
class Difference:
    """Largest absolute difference of one variable between two runs, and where.

    ``scale`` is the largest magnitude of the reference over the compared rows.
    """

    variable: str
    max_abs: float
    time: float
    rows: int
    scale: float = 0.0

    def within(self, tolerance):
        """Whether ``max_abs <= tolerance * max(1, scale)`` (relative to the variable's size, floor 1)."""
        return self.max_abs <= tolerance * max(1.0, self.scale)

    def __str__(self):
        return (f"{self.variable}: max |diff| = {self.max_abs:.3g} at t = {self.time:g} s "
                f"({self.rows} rows, max |value| {self.scale:.3g})")


def compare_series(reference: Mapping[str, np.ndarray], other: Mapping[str, np.ndarray],
                   variables: Optional[Sequence[str]] = None, first_row=0, shift=0) -> Dict[str, Difference]:
    """``{variable: Difference}`` of ``other`` against ``reference``, row by row.

    Both are ``{"time": ..., name: ...}`` on the same base-step grid (our
    ``results.csv`` through :func:`orchestrator.report.generic.load_series`, or
    :attr:`LibcosimRun.series`). Rows before ``first_row`` are skipped.
    ``shift = s`` compares ``other[j]`` with ``reference[j - s]`` (``other``
    delayed by ``s`` rows).
    """
    time = np.asarray(reference["time"])
    rows = min(len(time), len(other["time"]))
    if not np.allclose(np.asarray(other["time"])[:rows], time[:rows], rtol=0, atol=1e-9):
        raise ValueError("the two series are not on the same time grid")
    names = variables if variables is not None else [n for n in reference if n != "time" and n in other]
    start = max(first_row, shift)
    out = {}
    for name in names:
        a = np.asarray(reference[name])[start - shift:rows - shift]
        b = np.asarray(other[name])[start:rows]
        diff = np.abs(a - b)
        worst = int(np.argmax(diff)) if len(diff) else 0
        out[name] = Difference(name, float(diff[worst]) if len(diff) else 0.0,
                               float(time[start + worst]) if len(diff) else math.nan, len(diff),
                               float(np.max(np.abs(a))) if len(a) else 0.0)
    return out


# -- libcosim in a process of its own --------------------------------------------------

def libcosim_version():
    """``"libcosim X.Y.Z"`` of the installed libcosimpy (``None`` if it is not installed)."""
    try:
        from libcosimpy._internal import libcosimc
    except ImportError:
        return None

    class _Version(ctypes.Structure):
        _fields_ = [("major", ctypes.c_int), ("minor", ctypes.c_int), ("patch", ctypes.c_int)]

    function = libcosimc().cosim_libcosim_version
    function.restype = _Version
    version = function()
    return f"{version.major}.{version.minor}.{version.patch}"


def write_series_csv(series, path):
    """Write ``{"time": ..., name: ...}`` as a ``results.csv`` like ours (``time`` first, ``repr`` floats)."""
    names = ["time"] + [name for name in series if name != "time"]
    columns = [np.asarray(series[name], dtype=float).tolist() for name in names]
    with open(path, "w", newline="") as handle:
        handle.write(",".join(names) + "\n")
        for row in zip(*columns):
            handle.write(",".join(map(repr, row)) + "\n")
    return Path(path)


def save_libcosim_run(run: LibcosimRun, folder):
    """``folder/results.csv`` (our format) and ``folder/libcosim.json`` (sampling, indices, step sizes)."""
    import json

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_series_csv(run.series, folder / "results.csv")
    info = {"master": "libcosim", "libcosim": libcosim_version(), "base_step": run.base_step,
            "slave_index": run.slave_index, "step_sizes": run.step_sizes, "wall_time_s": round(run.wall_time, 4),
            "sample_steps": {name: steps.tolist() for name, steps in run.sample_steps.items()}}
    (folder / "libcosim.json").write_text(json.dumps(info) + "\n")
    return folder


def load_libcosim_run(folder) -> LibcosimRun:
    """The :class:`LibcosimRun` that :func:`save_libcosim_run` wrote into ``folder``."""
    import json

    from orchestrator.results.read import load_series

    folder = Path(folder)
    info = json.loads((folder / "libcosim.json").read_text())
    return LibcosimRun(load_series(folder / "results.csv"),
                       {name: np.array(steps, dtype=np.int64) for name, steps in info["sample_steps"].items()},
                       info["slave_index"], info["step_sizes"], info["base_step"], info["wall_time_s"])


def run_libcosim_isolated(ssp_path, out_dir, stop_time=None, variables=None, timeout=600) -> LibcosimRun:
    """:func:`run_libcosim` in a fresh Python process; its results stay in ``out_dir``.

    Use this whenever the calling process runs the same pythonfmu FMUs again
    (our master, fmpy, another libcosim run): pythonfmu imports each slave
    script once per interpreter, so a later instance of the same FMU runs the
    first copy's code and reads that copy's resources -- and libcosim deletes
    its extracted copy when the execution ends (see docs/INTEROP.md).
    """
    import subprocess

    command = [sys.executable, str(Path(__file__).resolve()), "libcosim", str(ssp_path), "--out", str(out_dir)]
    if stop_time is not None:
        command += ["--stop-time", repr(float(stop_time))]
    for name in variables or ():
        command += ["--variable", name]
    done = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        raise RuntimeError(f"libcosim run of {ssp_path} failed (exit {done.returncode}):\n"
                           + "\n".join((done.stderr or done.stdout).strip().splitlines()[-20:]))
    return load_libcosim_run(out_dir)


def main(argv=None):
    """``python tests/interop.py libcosim SYSTEM --out DIR [--stop-time T] [--variable NAME ...]``."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python tests/interop.py",
        description="Run an SSP unchanged in another master and write its results like ours.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser("libcosim", help="run a system in libcosim (libcosimpy); write results.csv and libcosim.json",
                         description="Run an .ssp archive, an unpacked SSP folder or its SystemStructure.ssd in "
                                     "libcosim and write OUT/results.csv (time, then instance.variable on the "
                                     "base-step grid, a component's value held between its steps) and "
                                     "OUT/libcosim.json (libcosim version, slave indices, step sizes as run, the "
                                     "steps at which each variable was sampled).")
    run.add_argument("system")
    run.add_argument("--out", required=True, help="results folder")
    run.add_argument("--stop-time", type=float, help="stop time [s] (default: the SSD's DefaultExperiment)")
    run.add_argument("--variable", action="append", metavar="INSTANCE.NAME",
                     help="record only these Real variables (repeatable; inputs allowed; default: every output)")
    args = parser.parse_args(argv)
    try:
        result = run_libcosim(args.system, args.stop_time, args.variable)
    except InputError as error:
        for line in error.lines():
            print(line, file=sys.stderr)
        return 2
    except (RuntimeError, KeyError) as error:
        print(str(error), file=sys.stderr)
        return 1
    folder = save_libcosim_run(result, args.out)
    print(f"libcosim {libcosim_version()}: {args.system} run to t = {result.series['time'][-1]:g} s in "
          f"{result.wall_time:.2f} s; results in {folder}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
