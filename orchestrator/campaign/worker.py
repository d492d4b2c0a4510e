"""What runs on a Dask worker: the bundle of systems and FMUs, written out once, and one case at a time.

The SSP is read and validated once, on the client. What travels to the
workers is a :class:`CampaignBundle`: the parsed systems (plain dataclasses)
with each FMU replaced by the SHA-256 of its bytes, plus each distinct FMU's
bytes once. Each worker writes the FMUs into its own local directory the first
time it needs them (:meth:`WorkerProcess.systems`), so a cluster needs no
shared file system.

pythonfmu FMUs run inside the worker's own interpreter, and instances of
several FMUs share it, so a process runs one case at a time
(:attr:`WorkerProcess.lock`): co-simulations started in several threads of one
process failed to instantiate or crashed the interpreter, and would be
serialised by the GIL anyway. Scale with processes.

A process keeps each system's execution between cases (:mod:`.reuse`): the
FMUs are read, checked, probed and instantiated for a system's first case
only; every further case resets the instances (``fmi2Reset``) and sets its
own parameters, with results identical to a fresh run.
"""

import dataclasses
import gzip
import hashlib
import json
import os
import platform
import shutil
import tempfile
import threading
import time as wallclock
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List

from ..run.application import application_for
from ..fmi.slave import set_extract_root
from ..model.system import System
from .reuse import ExecutionPool
from .table import COMPLETED, FAILED, INTERRUPTED

#: Folder of a worker's FMU files and temporary results, inside its local directory.
SCRATCH_NAME = "orchestrator-campaign"


@dataclass
class CampaignBundle:
    """The systems with FMUs replaced by their SHA-256, and each distinct FMU's bytes once.

    ``key`` is the campaign's digest: a worker keeps one set of files per key.
    """

    key: str
    systems: List[System]
    blobs: Dict[str, bytes]

    @property
    def nbytes(self):
        """Size of the FMU bytes [bytes]."""
        return sum(len(b) for b in self.blobs.values())


def make_bundle(campaign):
    """Build the :class:`CampaignBundle` of ``campaign`` (reads each FMU file once)."""
    blobs, systems = {}, []
    for entry in campaign.systems:
        components = []
        for component in entry.system.components:
            data = Path(component.fmu).read_bytes()
            digest = hashlib.sha256(data).hexdigest()
            blobs[digest] = data
            components.append(dataclasses.replace(component, fmu=Path(digest) / Path(component.fmu).name,
                                                  parameters=dict(component.parameters),
                                                  connectors=list(component.connectors)))
        system = entry.system
        systems.append(System(system.name, components, list(system.connections), system.base_step,
                              system.start_time, system.stop_time, system.description,
                              str(system.origin) if system.origin else None, system.step_order))
    return CampaignBundle(campaign.digest(), systems, blobs)


class WorkerProcess:
    """What one process keeps between the cases it runs: its scratch folder, written FMUs, applications.

    There is one per process (:data:`PROCESS`): a Dask worker runs many cases
    of a campaign, and writing the FMUs or looking up the application again
    for each would cost more than some cases take.
    """

    def __init__(self):
        #: Held while a case runs: one co-simulation at a time per process (see the module doc).
        self.lock = threading.Lock()
        self._systems = {}        # bundle key -> runnable systems
        self._applications = {}   # (bundle key, system index) -> application
        self._scratch = None
        #: Each system's execution, kept between its cases (keys: (bundle key, system index)).
        self.executions = ExecutionPool()

    def scratch_dir(self):
        """This process's folder for FMU files and temporary results: the Dask worker's local directory.

        Outside a Dask worker, a temporary folder removed at exit.
        """
        try:
            from distributed import get_worker

            return Path(get_worker().local_directory) / SCRATCH_NAME
        except (ImportError, ValueError):
            if self._scratch is None:
                import atexit

                self._scratch = Path(tempfile.mkdtemp(prefix="orchestrator_campaign_"))
                atexit.register(shutil.rmtree, self._scratch, True)
            return self._scratch

    def systems(self, bundle):
        """Write the bundle's FMUs into the scratch folder once; return the runnable systems."""
        systems = self._systems.get(bundle.key)
        if systems is not None and all(Path(c.fmu).is_file() for s in systems for c in s.components):
            return systems
        base = self.scratch_dir() / "fmus"
        set_extract_root(self.scratch_dir() / "extracted")
        systems = []
        for template in bundle.systems:
            components = []
            for component in template.components:
                digest = component.fmu.parent.name
                path = base / component.fmu
                if not path.is_file():
                    path.parent.mkdir(parents=True, exist_ok=True)
                    # Written under another name and renamed: another process may be writing it too.
                    partial = path.with_name(path.name + f".{os.getpid()}.part")
                    partial.write_bytes(bundle.blobs[digest])
                    os.replace(partial, path)
                components.append(dataclasses.replace(component, fmu=path))
            systems.append(dataclasses.replace(template, components=components))
        self._systems[bundle.key] = systems
        return systems

    def application(self, bundle, index):
        """The application of system ``index`` of ``bundle``, looked up once (the entry points are read)."""
        key = (bundle.key, index)
        if key not in self._applications:
            self._applications[key] = application_for(bundle.systems[index])
        return self._applications[key]


#: This process's :class:`WorkerProcess`.
PROCESS = WorkerProcess()


def materialise(bundle):
    """The runnable systems of ``bundle`` in this process (:meth:`WorkerProcess.systems`)."""
    return PROCESS.systems(bundle)


def release_executions():
    """Free the executions this process keeps between cases (:attr:`WorkerProcess.executions`)."""
    with PROCESS.lock:
        PROCESS.executions.clear()


def one_line(text, limit=2000):
    """``text`` on one line, whitespace collapsed, at most ``limit`` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 1] + "…"


def execute(system, overrides, stop_time, keep_results=False, scratch=None, metrics=None, pool=None, key=None,
            watch=None):
    """Run one system with ``overrides``; return the result dict (see :func:`run_case`).

    Parameters
    ----------
    system : System
    overrides : dict
        ``{(instance, name): value}``.
    stop_time : float
        [s]
    keep_results : bool
        Also return the gzip-compressed ``results.csv`` and the ``run.json`` text.
    scratch : Path, optional
        Folder for the temporary ``results.csv`` (default: this process's scratch folder).
    metrics : callable, optional
        ``series -> {column: float}`` of a completed run; default: the campaign
        metrics of the system's application.
    pool : ExecutionPool, optional
        Reuse the execution kept under ``key`` (and keep this one for the next
        case); default: a new execution, freed after the run.
    key : hashable, optional
        Which of ``pool``'s executions runs ``system`` (e.g. campaign and system index).
    watch : callable, optional
        ``watch(execution)``, a context manager held while the execution runs: in the campaign's own
        process, :meth:`orchestrator.termination.SignalStop.stopping`, so that Ctrl-C or SIGTERM stops
        the case after its current base step (status ``interrupted``) instead of inside an FMU.
    """
    import contextlib

    from ..run.runner import run_info

    metrics = metrics or application_for(system).campaign_metrics
    began = wallclock.perf_counter()
    result = {"status": FAILED, "error": None, "end_time_s": system.start_time, "metrics": {}}
    execution = csv_path = None
    reusable = False
    try:
        execution = _execution(system, overrides, stop_time, pool, key)
        memory, csv_path = _record(execution, keep_results, scratch)
        with watch(execution) if watch is not None else contextlib.nullcontext():
            outcome = execution.run(stop_time)
        reusable = outcome.status != "interrupted"  # an interrupted run may leave an instance mid-call
        result["end_time_s"] = outcome.end_time
        if outcome.ok:
            result["status"] = COMPLETED
            result["metrics"] = metrics(memory.series())
        else:
            result["status"] = INTERRUPTED if outcome.status == "interrupted" else FAILED
            result["error"] = one_line(outcome.error or outcome.status)
        if keep_results:
            info = run_info(execution, outcome, stop_time)
            result["run_info"] = json.dumps(info, indent=2, default=str) + "\n"
            result["csv_gz"] = gzip.compress(csv_path.read_bytes(), compresslevel=3, mtime=0)
    except Exception as error:  # bad parameter value, FMU that does not load, ...: this case fails, not the campaign
        result["status"] = FAILED
        result["error"] = one_line(f"{type(error).__name__}: {error}")
        result["metrics"] = {}
    finally:
        if pool is not None and execution is not None:
            pool.release(key, execution, keep=reusable)
        elif execution is not None:
            execution.close()  # run() did unless something failed before it
        if csv_path is not None and csv_path.exists():
            csv_path.unlink()
    result["wall_time_s"] = wallclock.perf_counter() - began
    return result


def _execution(system, overrides, stop_time, pool, key):
    """The execution of one case: from ``pool`` (restarted, or new and kept after), else a new one."""
    from ..run.execution import Execution

    if pool is None:
        return Execution(system, overrides)
    return pool.acquire(key, system, overrides, stop_time)


def _record(execution, keep_results, scratch):
    """Add the case's observers: memory (the metrics) and, with ``keep_results``, a CSV; ``(memory, CSV path)``."""
    from ..observer.observers import CsvObserver, MemoryObserver

    memory = MemoryObserver()
    execution.add_observer(memory)
    if not keep_results:
        return memory, None
    folder = Path(scratch or PROCESS.scratch_dir()) / "results"
    folder.mkdir(parents=True, exist_ok=True)
    # A file of its own per case: no handle of an earlier case (one interrupted, say) can write into it.
    handle, name = tempfile.mkstemp(prefix=f"{os.getpid()}-", suffix=".csv", dir=folder)
    os.close(handle)
    csv_path = Path(name)
    execution.add_observer(CsvObserver(csv_path))
    return memory, csv_path


def run_case(bundle, payload, keep_results=False, watch=None):
    """Dask task: run one case of ``bundle`` described by ``payload`` (:meth:`~.definition.Case.payload`).

    Returns
    -------
    dict
        ``{"case_id", "status", "error", "end_time_s", "wall_time_s", "metrics"}``
        (plus ``csv_gz`` and ``run_info`` with ``keep_results``); times in s,
        ``metrics`` from the system's application. One case at a time per
        process (see the module doc). ``watch``: see :func:`execute`.
    """
    with PROCESS.lock:
        system = PROCESS.systems(bundle)[payload["system"]]
        application = PROCESS.application(bundle, payload["system"])
        overrides = {(instance, name): value for instance, name, value in payload["overrides"]}
        result = execute(system, overrides, payload["stop_time"], keep_results,
                         metrics=application.campaign_metrics, pool=PROCESS.executions,
                         key=(bundle.key, payload["system"]), watch=watch)
    result["case_id"] = payload["case_id"]
    return result


def dask_setup(worker):
    """Run by each local Dask worker as it starts (``preload``): ignore SIGINT.

    Ctrl-C at a terminal reaches every process of its group. The campaign's
    own process handles it (the running cases are recorded ``interrupted``)
    and stops its workers itself; a worker that took it would die mid-case
    and print tracebacks onto the campaign's standard error.
    """
    import signal

    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the worker process's main thread: nothing to change there
        pass


def probe_worker():
    """Runs on each worker of a remote cluster: can it run pythonfmu FMUs?"""
    import numpy  # noqa: F401  pythonfmu FMUs import numpy in the worker's interpreter
    import fmpy

    import orchestrator

    return {"python": platform.python_version(), "system": platform.system(), "machine": platform.machine(),
            "fmpy": fmpy.__version__, "orchestrator": orchestrator.__version__}
