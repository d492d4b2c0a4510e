"""Campaigns: Monte Carlo runs and parameter sweeps of independent co-simulations on Dask.

A campaign is the product of

* one or more **systems** (e.g. ``ledges.ssp`` and ``ledges_pid.ssp``: the
  system is one more dimension, so LQR and PID are compared in one campaign),
* a **grid**: ``instance.param`` → list of values (``--grid``), taken as a
  Cartesian product in the order given,
* **seeds**: ``N`` replicates (``--seeds N``), replicate ``k = 0 … N−1``,

plus fixed overrides (``--param``) applied to every case. Case ``i`` is the
``i``-th element of ``systems × grid × seeds`` in that nesting order (seeds
innermost); its id is ``i`` zero-padded (``0000``, ``0001`` …).

Seeds
-----
Replicate ``k`` sets every *seed parameter* (``--seed-param``; by default every
parameter called ``seed`` of every component whose FMU has one, i.e.
``environment.seed`` and ``sensors.seed`` in the SeaVis systems) to::

    seed(base, k, "instance.param") = first 4 bytes, big-endian, of
                                      SHA-256("seavis-campaign/{base}/{k}/{instance.param}")

a whole number in ``[0, 2**32)``. It depends on the base seed
(``--base-seed``, default 0), the replicate index and the parameter name only
— not on the case index, the system, the grid point, the worker or the
completion order — so

* every system and every grid point sees the same disturbances and sensor
  noise for replicate ``k`` (common random numbers: LQR and PID are compared
  on identical seas), and
* ``environment.seed`` and ``sensors.seed`` get unrelated values (the
  disturbance and the sensor noise are not drawn from the same stream).

Without ``--seeds`` the seed parameters keep the SSP's values and each grid
point runs once.

Execution and data shipping
---------------------------
The SSP is read and validated once, on the client. What travels to the
workers is a :class:`CampaignBundle`: the parsed systems (plain dataclasses:
components, parameter bindings, connections, steps) with each FMU replaced by
the SHA-256 of its bytes, plus each distinct FMU's bytes once. The bundle is
scattered once with ``broadcast=True`` — every worker holds one copy and
writes the FMUs into its own local directory the first time it needs them
(:func:`materialise`) — so a remote cluster needs no shared file system and
nothing but the FMUs (once per worker), parameters and metrics cross the
network (the two ledges systems: 6 distinct FMUs, 4.9 MB). Each case task
gets its overrides (~150 bytes) and returns one row of metrics (~1 KB).

``--keep-results`` also keeps every run's ``results.csv``: the worker writes it
to its local scratch folder, returns it gzip-compressed with the row, and the
client writes ``OUT/runs/<case id>/{results.csv,run.json,metrics.json}`` (so
it also works without a shared file system; a 25 s ledges run is 3.2 MB of
CSV, 1.1 MB compressed).

pythonfmu FMUs run inside the worker's own interpreter, and instances of
several FMUs share it, so the campaign runs one case at a time per worker
*process*: the embedded :class:`~distributed.LocalCluster` has
``threads_per_worker=1``, and a process-wide lock in :func:`run_case` keeps a
worker started with more threads from running two co-simulations at once.
That is needed, not just cautious: four ledges runs started in four threads
of one process failed to instantiate ("Failed to instantiate model") or
crashed the interpreter (segmentation fault); and threads would be serialised
by the GIL anyway. Scale with processes (``--workers N`` or
``dask worker --nworkers N --nthreads 1``).

Results and resuming
--------------------
Every finished case is appended as one JSON line to ``OUT/cases.jsonl`` as it
arrives, so an interrupted campaign keeps what it did and ``--resume`` runs
only the cases missing there. The table (``metrics.parquet`` /
``metrics.csv``) is rebuilt from that file, sorted by case index: the same
campaign gives the same table — except the ``wall_time_s`` column — whatever
the worker count, cluster or completion order.

A case that runs and fails (an FMU error, a NaN, a parameter the FMU refuses)
is recorded with status ``failed`` and its error; its metric columns are NaN
(partial runs are kept out of the distributions) and ``end_time_s`` says how
far it got. A case whose task never came back (its worker died) is recorded
as ``lost``; ``--resume`` retries ``lost`` cases, not ``failed`` ones (those
are deterministic).
"""

import dataclasses
import gzip
import hashlib
import itertools
import json
import math
import os
import platform
import shlex
import shutil
import sys
import tempfile
import threading
import time as wallclock
import uuid
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from .errors import InputError, Problem
from .slave import set_extract_root
from .system import System

#: Name of the parameters varied per replicate by default.
SEED_PARAMETER = "seed"
#: Default number of local worker processes.
DEFAULT_WORKERS = 2
#: Seconds to wait for a scheduler to answer / for its first worker.
CONNECT_TIMEOUT = 10.0
WORKER_TIMEOUT = 60.0

CASES_FILE = "cases.jsonl"
CAMPAIGN_FILE = "campaign.json"
TABLE_PARQUET = "metrics.parquet"
TABLE_CSV = "metrics.csv"
RUNS_DIR = "runs"

#: Status of a case: it ran to the stop time / it ran and failed / its task never returned.
COMPLETED, FAILED, LOST = "completed", "failed", "lost"
#: Columns every row has, before the swept values (``system``, grid columns, seeds) and the metrics.
NON_METRIC_COLUMNS = ("case_id", "case_index", "system", "seed_index", "status", "error", "end_time_s",
                      "wall_time_s")
#: Columns that are allowed to differ between two runs of the same campaign.
NONDETERMINISTIC_COLUMNS = ("wall_time_s",)


def derive_seed(base_seed, replicate, target):
    """The seed of parameter ``target`` (``"instance.param"``) in replicate ``replicate`` (see module doc)."""
    text = f"seavis-campaign/{int(base_seed)}/{int(replicate)}/{target}".encode("utf-8")
    return int.from_bytes(hashlib.sha256(text).digest()[:4], "big")


# -- the campaign's definition ---------------------------------------------------
@dataclass
class GridAxis:
    """One swept parameter: ``instance.name`` and its values, in the order given."""

    instance: str
    name: str
    values: list
    texts: Optional[list] = None   # the values as typed (String parameters keep them verbatim)

    @property
    def label(self):
        return f"{self.instance}.{self.name}"


@dataclass
class CampaignSystem:
    """One system of the campaign: a label (the ``system`` column), where it came from, the system."""

    label: str
    system: System
    path: Optional[str] = None


@dataclass
class Case:
    """One co-simulation of the campaign."""

    index: int
    case_id: str
    system: int                      # index into Campaign.systems
    grid_values: tuple               # one value per GridAxis
    seed_index: Optional[int]
    seeds: Dict[str, int]            # "instance.param" -> seed
    overrides: Dict[Tuple[str, str], object]

    def payload(self, stop_time):
        """What a worker needs to run this case (a few hundred bytes)."""
        return {"case_id": self.case_id, "system": self.system, "stop_time": stop_time,
                "overrides": [[instance, name, value] for (instance, name), value in self.overrides.items()]}


@dataclass
class Campaign:
    """Systems × grid × seeds, with fixed overrides; validate with :meth:`check`.

    Parameters
    ----------
    systems : list of CampaignSystem
    grid : list of GridAxis
    fixed : dict
        ``{(instance, name): value}`` applied to every case (``--param``).
    seeds : int or None
        Replicates per grid point; ``None``: the SSP's seeds, one run per grid point.
    base_seed : int
    seed_params : list of (instance, name), optional
        Parameters set from the derived seed; default: every parameter named
        ``seed`` of each system's components (per system).
    stop_time : float, optional
        Overrides each system's DefaultExperiment stop time [s].
    """

    systems: List[CampaignSystem]
    grid: List[GridAxis] = field(default_factory=list)
    fixed: Dict[Tuple[str, str], object] = field(default_factory=dict)
    seeds: Optional[int] = None
    base_seed: int = 0
    seed_params: Optional[List[Tuple[str, str]]] = None
    stop_time: Optional[float] = None

    def __post_init__(self):
        self._variables = {}

    # -- what each system offers ------------------------------------------------
    def variables(self, system_index):
        """``{instance: {name: fmpy variable}}`` of one system (model descriptions, read once)."""
        if system_index not in self._variables:
            from fmpy import read_model_description

            system = self.systems[system_index].system
            found = {}
            for component in system.components:
                description = read_model_description(str(component.fmu))
                found[component.name] = {v.name: v for v in description.modelVariables}
            self._variables[system_index] = found
        return self._variables[system_index]

    def seed_targets(self, system_index):
        """The ``(instance, name)`` pairs replicate seeds are written to, for one system."""
        if self.seeds is None:
            return []
        if self.seed_params is not None:
            return list(self.seed_params)
        return [(instance, SEED_PARAMETER) for instance, names in self.variables(system_index).items()
                if SEED_PARAMETER in names and names[SEED_PARAMETER].causality == "parameter"]

    def stop_time_of(self, system_index):
        system = self.systems[system_index].system
        return float(system.stop_time if self.stop_time is None else self.stop_time)

    # -- checks -----------------------------------------------------------------
    def check(self):
        """Raise :class:`InputError` listing every problem (unknown targets, bad values, conflicts)."""
        if not self.systems:
            raise InputError([Problem("SYSTEM", "-", "give at least one system")])
        problems = []
        if self.seeds is not None and self.seeds < 1:
            problems.append(Problem("--seeds", str(self.seeds), "must be at least 1"))
        if self.stop_time is not None and not (self.stop_time > 0 and math.isfinite(self.stop_time)):
            problems.append(Problem("--stop-time", str(self.stop_time), "must be a positive number of seconds"))
        if self.seed_params is not None and self.seeds is None:
            problems.append(Problem("--seed-param", ", ".join(f"{i}.{n}" for i, n in self.seed_params),
                                    "only used with --seeds N; add --seeds"))
        labels = [axis.label for axis in self.grid]
        for label in sorted({x for x in labels if labels.count(x) > 1}):
            problems.append(Problem("--grid", label, "given twice; give each parameter one value list"))
        for axis in self.grid:
            if (axis.instance, axis.name) in self.fixed:
                problems.append(Problem("--grid", axis.label, "also given with --param; use one or the other"))
        for axis in self.grid:  # a String parameter's values stay as typed; the others must be numbers
            variable = self.variables(0).get(axis.instance, {}).get(axis.name)
            if variable is not None and variable.type in ("String", "Boolean") and axis.texts is not None:
                axis.values = list(axis.texts)
        for index, entry in enumerate(self.systems):
            where = f"system '{entry.label}'"
            targets = [("--param", (i, n), [v]) for (i, n), v in self.fixed.items()]
            targets += [("--grid", (axis.instance, axis.name), axis.values) for axis in self.grid]
            if self.seed_params is not None:
                targets += [("--seed-param", target, [0]) for target in self.seed_params]
            for option, (instance, name), values in targets:
                problems += _target_problems(self.variables(index), option, instance, name, values, where,
                                             entry.system.components)
            seeds = self.seed_targets(index)
            if self.seeds is not None and not seeds:
                problems.append(Problem("--seeds", str(self.seeds),
                                        f"{where} has no parameter named '{SEED_PARAMETER}'; name the parameters "
                                        f"to vary with --seed-param INSTANCE.PARAM"))
            swept = {(axis.instance, axis.name) for axis in self.grid} | set(self.fixed)
            for target in seeds:
                if target in swept and self.seed_params is None:
                    problems.append(Problem("--grid/--param", f"{target[0]}.{target[1]}",
                                            "is a seed parameter set per replicate by --seeds; drop it, or give "
                                            "--seed-param for the other seed parameters"))
                elif target in swept:
                    problems.append(Problem("--seed-param", f"{target[0]}.{target[1]}",
                                            "is also given with --grid/--param; use one or the other"))
        if problems:
            raise InputError(_unique(problems))
        return self

    # -- cases --------------------------------------------------------------------
    def cases(self):
        """Every case, in case-index order (systems × grid × seeds)."""
        combos = list(itertools.product(*[axis.values for axis in self.grid]))
        replicates = [None] if self.seeds is None else list(range(self.seeds))
        total = len(self.systems) * len(combos) * len(replicates)
        width = max(4, len(str(total - 1)))
        cases = []
        index = 0
        for system_index in range(len(self.systems)):
            seed_targets = self.seed_targets(system_index)
            for values in combos:
                for k in replicates:
                    overrides = dict(self.fixed)
                    for axis, value in zip(self.grid, values):
                        overrides[(axis.instance, axis.name)] = value
                    seeds = {}
                    if k is not None:
                        for instance, name in seed_targets:
                            seed = derive_seed(self.base_seed, k, f"{instance}.{name}")
                            seeds[f"{instance}.{name}"] = seed
                            overrides[(instance, name)] = seed
                    cases.append(Case(index, f"{index:0{width}d}", system_index, tuple(values), k, seeds,
                                      overrides))
                    index += 1
        return cases

    # -- identity -------------------------------------------------------------------
    def definition(self):
        """A JSON-able description of what the campaign computes (for campaign.json and resume)."""
        return {
            "systems": [{"label": s.label, "name": s.system.name, "path": s.path,
                         "digest": system_digest(s.system), "stop_time": self.stop_time_of(i),
                         "seed_params": [f"{a}.{b}" for a, b in self.seed_targets(i)]}
                        for i, s in enumerate(self.systems)],
            "grid": [{"param": axis.label, "values": list(axis.values)} for axis in self.grid],
            "fixed": {f"{i}.{n}": v for (i, n), v in self.fixed.items()},
            "seeds": self.seeds,
            "base_seed": self.base_seed,
            "seed_derivation": "sha256('seavis-campaign/{base_seed}/{seed_index}/{instance.param}')[:4] big-endian",
            "stop_time": self.stop_time,
        }

    def digest(self):
        """SHA-256 of :meth:`definition` without the systems' paths (they change the rerun commands only)."""
        definition = self.definition()
        for system in definition["systems"]:
            system.pop("path")
        text = json.dumps(definition, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()


def _unique(problems):
    seen, result = set(), []
    for problem in problems:
        if str(problem) not in seen:
            seen.add(str(problem))
            result.append(problem)
    return result


def _target_problems(variables, option, instance, name, values, where, components):
    shown = f"{instance}.{name}"
    if instance not in variables:
        return [Problem(option, shown, f"{where} has no instance '{instance}' (instances: "
                                       f"{', '.join(c.name for c in components)})")]
    variable = variables[instance].get(name)
    if variable is None:
        import difflib

        parameters = sorted(n for n, v in variables[instance].items() if v.causality == "parameter")
        close = [p for p in parameters if len(name) > 2 and name.lower() in p.lower()][:3] or \
            difflib.get_close_matches(name, parameters, n=3)
        hint = (f"did you mean {' or '.join(close)}?" if close else
                f"its parameters: {', '.join(parameters) or 'none'}" if len(parameters) <= 15 else "")
        component = next(c for c in components if c.name == instance)
        fmu = component.source or Path(component.fmu).name
        return [Problem(option, shown, f"{where}: instance '{instance}' has no parameter '{name}'; "
                                       f"{hint + ' ' if hint else ''}`python -m orchestrator describe` on {fmu} "
                                       f"lists them")]
    if variable.causality != "parameter":
        return [Problem(option, shown, f"{where}: '{name}' is an {variable.causality} of '{instance}', "
                                       f"not a parameter")]
    problems = []
    for value in values:
        why = _value_problem(variable, value)
        if why:
            problems.append(Problem(option, shown, f"value {value!r}: {why}"))
    return problems


def _value_problem(variable, value):
    if variable.type == "Real":
        return None if isinstance(value, (int, float)) and not isinstance(value, bool) else "expected a number"
    if variable.type in ("Integer", "Enumeration"):
        if not isinstance(value, (int, float)) or float(value) != int(value):
            return "expected a whole number"
        return None
    if variable.type == "Boolean":
        if isinstance(value, bool) or value in (0, 1) or str(value).strip().lower() in ("true", "false"):
            return None
        return "expected true or false"
    return None


def system_digest(system):
    """SHA-256 over what a system computes: FMU bytes, bindings, connections, steps, experiment."""
    digest = hashlib.sha256()
    for component in system.components:
        digest.update(json.dumps([component.name, file_digest(component.fmu), component.step_size,
                                  sorted(component.parameters.items())], default=str).encode())
    digest.update(json.dumps([[c.source, c.target] for c in system.connections]).encode())
    digest.update(json.dumps([system.base_step, system.start_time, system.stop_time]).encode())
    return digest.hexdigest()


_FILE_DIGESTS = {}


def file_digest(path):
    path = Path(path)
    stat = path.stat()
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
    if key not in _FILE_DIGESTS:
        _FILE_DIGESTS[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return _FILE_DIGESTS[key]


# -- command-line pieces ----------------------------------------------------------------
def parse_target(text, option):
    """``instance.param`` → ``(instance, param)`` or :class:`InputError` naming ``option``."""
    instance, dot, name = text.strip().partition(".")
    if not dot or not instance or not name.strip() or "=" in text:
        raise InputError([Problem(option, text, "expected INSTANCE.PARAM, e.g. environment.seed")])
    return instance, name.strip()


def parse_grid(texts):
    """``["instance.param=v1,v2,…", …]`` → list of :class:`GridAxis` (every problem in one InputError)."""
    from .cli import parse_value

    axes, problems = [], []
    for text in texts:
        target, sep, values = text.partition("=")
        instance, dot, name = target.strip().partition(".")
        if not sep or not dot or not instance or not name.strip():
            problems.append(Problem("--grid", text, "expected INSTANCE.PARAM=V1,V2,…, e.g. "
                                                    "environment.disturbance_sigma=0,0.2,0.4"))
            continue
        items = [item.strip() for item in values.split(",")]
        if not values.strip() or any(not item for item in items):
            problems.append(Problem("--grid", text, "malformed value list (empty value); give comma-separated "
                                                    "values, e.g. =0,0.2,0.4"))
            continue
        parsed = [parse_value(item) for item in items]
        if any(isinstance(v, float) and not math.isfinite(v) for v in parsed):
            problems.append(Problem("--grid", text, "values must be finite numbers"))
            continue
        duplicates = sorted({str(v) for v in parsed if parsed.count(v) > 1})
        if duplicates:
            problems.append(Problem("--grid", text, f"value {duplicates[0]} appears twice; give each value once"))
            continue
        axes.append(GridAxis(instance, name.strip(), parsed, items))
    if problems:
        raise InputError(problems)
    return axes


def parse_options(grid=(), params=(), seed_params=()):
    """Parse ``--grid``, ``--param`` and ``--seed-param`` texts; every problem in one :class:`InputError`.

    Returns ``(grid axes, {(instance, name): value}, seed targets or None)``.
    """
    from .cli import overrides_from

    problems = []
    axes, fixed, targets = [], {}, []
    for parse, texts in ((parse_grid, grid), (overrides_from, params)):
        try:
            result = parse(list(texts))
        except InputError as error:
            problems += error.problems
            continue
        if parse is parse_grid:
            axes = result
        else:
            fixed = result
    for text in seed_params:
        try:
            targets.append(parse_target(text, "--seed-param"))
        except InputError as error:
            problems += error.problems
    if problems:
        raise InputError(problems)
    return axes, fixed, (list(dict.fromkeys(targets)) if targets else None)


def format_value(value):
    """A value as ``python -m orchestrator run --param`` reads it back exactly."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(int(value)) if value.is_integer() and abs(value) < 2 ** 53 else repr(value)
    return str(value)


def rerun_command(info, row, out=None):
    """The exact ``python -m orchestrator run …`` command that repeats one case alone.

    ``info`` is ``campaign.json``; ``row`` a table row (a dict or pandas Series).
    """
    systems = {s["label"]: s for s in info["systems"]}
    system = systems[row["system"]]
    if not system.get("path"):
        return None
    parts = ["python", "-m", "orchestrator", "run", system["path"]]
    params = dict(info.get("fixed", {}))
    for axis in info.get("grid", []):
        params[axis["param"]] = row[axis["param"]]
    for target in system.get("seed_params", []):
        value = row.get(target) if hasattr(row, "get") else row[target]
        if not _missing(value):
            params[target] = int(value)
    for target, value in params.items():
        parts += ["--param", f"{target}={format_value(_plain(value))}"]
    if info.get("stop_time") is not None:
        parts += ["--stop-time", format_value(float(info["stop_time"]))]
    parts += ["--out", out or f"reports/{system['name']}_case_{row['case_id']}"]
    return " ".join(shlex.quote(p) for p in parts)


def _missing(value):
    """None, NaN or pandas' NA."""
    import pandas as pd

    return value is None or bool(pd.isna(value))


def _plain(value):
    """numpy scalars → Python scalars."""
    return value.item() if hasattr(value, "item") else value


# -- what travels to the workers ----------------------------------------------------------
@dataclass
class CampaignBundle:
    """The systems with FMUs replaced by their SHA-256, and each distinct FMU's bytes once."""

    key: str
    systems: List[System]
    blobs: Dict[str, bytes]

    @property
    def nbytes(self):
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
                              str(system.origin) if system.origin else None))
    return CampaignBundle(campaign.digest(), systems, blobs)


_MATERIALISED = {}
_RUN_LOCK = threading.Lock()
_SCRATCH = None


def _scratch_dir():
    """This process's folder for FMU files and temporary results: the Dask worker's local directory."""
    global _SCRATCH
    try:
        from distributed import get_worker

        return Path(get_worker().local_directory) / "seavis-campaign"
    except (ImportError, ValueError):
        if _SCRATCH is None:
            import atexit

            _SCRATCH = Path(tempfile.mkdtemp(prefix="seavis_campaign_"))
            atexit.register(shutil.rmtree, _SCRATCH, True)
        return _SCRATCH


def materialise(bundle):
    """Write the bundle's FMUs into this process's scratch folder once; return the runnable systems."""
    systems = _MATERIALISED.get(bundle.key)
    if systems is not None and all(Path(c.fmu).is_file() for s in systems for c in s.components):
        return systems
    base = _scratch_dir() / "fmus"
    set_extract_root(_scratch_dir() / "extracted")
    systems = []
    for template in bundle.systems:
        components = []
        for component in template.components:
            digest = component.fmu.parent.name
            path = base / component.fmu
            if not path.is_file():
                path.parent.mkdir(parents=True, exist_ok=True)
                partial = path.with_name(path.name + f".{os.getpid()}.part")
                partial.write_bytes(bundle.blobs[digest])
                os.replace(partial, path)
            components.append(dataclasses.replace(component, fmu=path))
        systems.append(dataclasses.replace(template, components=components))
    _MATERIALISED[bundle.key] = systems
    return systems


# -- one case (runs inside a worker) ------------------------------------------------------
def flatten_metrics(metrics):
    """``compute_metrics`` output → one flat ``{column: float}`` (overall + per-segment max altitude error)."""
    flat = {key: value for key, value in metrics["overall"].items() if key != "samples"}
    for segment in metrics.get("segments", []):
        slug = segment["name"].replace(" ", "_")
        flat[f"segment.{slug}.max_abs_altitude_error_m"] = segment.get("max_abs_altitude_error_m", math.nan)
    return flat


def generic_metrics(series):
    """Metrics of a system that is not a SeaVis vehicle: max |·| and final value of every output."""
    flat = {}
    for name, values in series.items():
        if name == "time" or not len(values):
            continue
        flat[f"max_abs.{name}"] = float(max(abs(float(v)) for v in (values.min(), values.max())))
        flat[f"final.{name}"] = float(values[-1])
    return flat


SEAVIS_COLUMNS = ("environment.altitude_ref", "environment.seabed_depth", "vehicle.z", "vehicle.x",
                  "vehicle.phi", "vehicle.theta")


def case_metrics(series):
    """The metric columns of one completed run."""
    from .seavis.metrics import compute_metrics
    from .seavis.application import SETTLE_TIME

    if all(name in series for name in SEAVIS_COLUMNS):
        return flatten_metrics(compute_metrics(series, settle_time=SETTLE_TIME))
    return generic_metrics(series)


def execute(system, overrides, stop_time, keep_results=False, scratch=None):
    """Run one system with ``overrides``; return the result dict (see :func:`run_case`)."""
    from .execution import Execution
    from .observers import CsvObserver, MemoryObserver
    from .runner import run_info

    began = wallclock.perf_counter()
    result = {"status": FAILED, "error": None, "end_time_s": system.start_time, "metrics": {}}
    csv_path = None
    try:
        execution = Execution(system, overrides)
        memory = MemoryObserver()
        execution.add_observer(memory)
        if keep_results:
            scratch = Path(scratch or _scratch_dir()) / "results"
            scratch.mkdir(parents=True, exist_ok=True)
            csv_path = scratch / f"{os.getpid()}-{threading.get_ident()}.csv"
            execution.add_observer(CsvObserver(csv_path))
        outcome = execution.run(stop_time)
        result["end_time_s"] = outcome.end_time
        if outcome.ok:
            result["status"] = COMPLETED
            result["metrics"] = case_metrics(memory.series())
        else:
            result["error"] = _one_line(outcome.error or outcome.status)
        if keep_results:
            info = run_info(execution, outcome, stop_time)
            result["run_info"] = json.dumps(info, indent=2, default=str) + "\n"
            result["csv_gz"] = gzip.compress(csv_path.read_bytes(), compresslevel=3, mtime=0)
    except Exception as error:  # bad parameter value, FMU that does not load, ...: this case fails, not the campaign
        result["status"] = FAILED
        result["error"] = _one_line(f"{type(error).__name__}: {error}")
        result["metrics"] = {}
    finally:
        if csv_path is not None and csv_path.exists():
            csv_path.unlink()
    result["wall_time_s"] = wallclock.perf_counter() - began
    return result


def _one_line(text, limit=2000):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 1] + "…"


def run_case(bundle, payload, keep_results=False):
    """Dask task: run one case of ``bundle`` described by ``payload`` (:meth:`Case.payload`).

    Returns ``{"case_id", "status", "error", "end_time_s", "wall_time_s", "metrics"}``
    (plus ``csv_gz`` and ``run_info`` with ``keep_results``). One case at a time
    per process (see module doc).
    """
    with _RUN_LOCK:
        systems = materialise(bundle)
        system = systems[payload["system"]]
        overrides = {(instance, name): value for instance, name, value in payload["overrides"]}
        result = execute(system, overrides, payload["stop_time"], keep_results)
    result["case_id"] = payload["case_id"]
    return result


def probe_worker():
    """Runs on each worker of a remote cluster: can it run our FMUs?"""
    import numpy  # noqa: F401  pythonfmu FMUs import numpy in the worker's interpreter
    import fmpy

    import orchestrator

    return {"python": platform.python_version(), "system": platform.system(), "machine": platform.machine(),
            "fmpy": fmpy.__version__, "orchestrator": orchestrator.__version__}


# -- the campaign on the client ---------------------------------------------------------
@dataclass
class CampaignResult:
    """What :func:`run_campaign` did."""

    out_dir: Path
    rows: list
    ran: int
    skipped: int
    info: dict
    interrupted: bool = False

    @property
    def failed(self):
        return [row for row in self.rows if row["status"] != COMPLETED]


class _Table:
    """The rows done so far: ``cases.jsonl``, appended and flushed per case."""

    def __init__(self, path, fresh):
        self.path = Path(path)
        self.rows = {}
        self._file = open(self.path, "w" if fresh else "a", encoding="utf-8")

    @staticmethod
    def read(path):
        """``{case id: row}`` of a ``cases.jsonl`` (the last line for a case wins; a cut-off line is skipped)."""
        rows = {}
        path = Path(path)
        for line in path.read_text(encoding="utf-8").splitlines() if path.exists() else []:
            try:
                row = json.loads(line)
            except ValueError:  # the line an interruption cut short
                continue
            if isinstance(row, dict) and "case_id" in row:
                rows[row["case_id"]] = row
        return rows

    def add(self, row):
        self.rows[row["case_id"]] = row
        self._file.write(json.dumps(row, allow_nan=True) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self):
        self._file.close()


def _run_on_dask(client, bundle_future, todo, stop_times, keep_results, record):
    """Submit one task per case (the bundle already on every worker); record rows as they complete."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]  # keys unique on a scheduler shared by several campaigns
    pending = {}
    try:
        for case in todo:
            future = client.submit(run_case, bundle_future, case.payload(stop_times[case.system]), keep_results,
                                   key=f"seavis-case-{token}-{case.case_id}", pure=False)
            pending[future.key] = (future, case)
        for future in as_completed([f for f, _ in pending.values()]):
            _, case = pending.pop(future.key)
            try:
                result = future.result()
            except Exception as error:  # the worker died (KilledWorker), its data was lost, ...
                result = {"status": LOST, "error": _one_line(f"{type(error).__name__}: {error}"),
                          "end_time_s": None, "wall_time_s": math.nan, "metrics": {}}
            record(case, result)
            future.release()
    finally:
        for future, _ in pending.values():
            future.cancel()
        bundle_future.release()


def _row(campaign, case, result):
    row = {"case_id": case.case_id, "case_index": case.index, "system": campaign.systems[case.system].label}
    for axis, value in zip(campaign.grid, case.grid_values):
        row[axis.label] = value
    if campaign.seeds is not None:
        row["seed_index"] = case.seed_index
        row.update(case.seeds)
    row.update({"status": result["status"], "error": result.get("error"), "end_time_s": result.get("end_time_s"),
                "wall_time_s": round(float(result.get("wall_time_s", math.nan)), 4)})
    row.update(result.get("metrics", {}))
    return row


def _write_case_files(out_dir, case, result, row):
    folder = Path(out_dir) / RUNS_DIR / case.case_id
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.csv").write_bytes(gzip.decompress(result["csv_gz"]))
    (folder / "run.json").write_text(result["run_info"])
    if result["status"] == COMPLETED:
        (folder / "metrics.json").write_text(json.dumps(
            {k: v for k, v in row.items() if k not in ("error",)}, indent=2, default=str) + "\n")


def build_frame(rows, campaign=None):
    """The metrics table as a pandas DataFrame, sorted by case index, columns in a fixed order."""
    import pandas as pd

    rows = sorted(rows, key=lambda r: r["case_index"])
    columns = []
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    leading = [c for c in ("case_id", "case_index", "system") if c in columns]
    if campaign is not None:
        leading += [axis.label for axis in campaign.grid]
        if campaign.seeds is not None:
            leading += ["seed_index"] + sorted({t for s in range(len(campaign.systems))
                                                for t in (f"{a}.{b}" for a, b in campaign.seed_targets(s))})
    leading += [c for c in ("status", "error", "end_time_s", "wall_time_s") if c in columns]
    rest = [c for c in columns if c not in leading]
    metric_order = [c for c in rest if not c.startswith("segment.")] + [c for c in rest if c.startswith("segment.")]
    frame = pd.DataFrame([{c: row.get(c) for c in leading + metric_order} for row in rows],
                         columns=leading + metric_order)
    for column in frame.columns:
        if column in ("case_id", "system", "status", "error"):
            frame[column] = frame[column].astype(object)
        elif column == "seed_index" or (campaign is not None and column in _seed_columns(campaign)):
            frame[column] = frame[column].astype("Int64")
        elif column == "case_index":
            frame[column] = frame[column].astype("int64")
        elif column in metric_order or column in ("end_time_s", "wall_time_s"):
            frame[column] = pd.to_numeric(frame[column], errors="coerce").astype("float64")
    return frame.reset_index(drop=True)


def _seed_columns(campaign):
    return {f"{a}.{b}" for s in range(len(campaign.systems)) for a, b in campaign.seed_targets(s)}


def write_tables(frame, out_dir):
    out_dir = Path(out_dir)
    frame.to_parquet(out_dir / TABLE_PARQUET, index=False)
    frame.to_csv(out_dir / TABLE_CSV, index=False)


def connect(workers=DEFAULT_WORKERS, scheduler=None):
    """A Dask client: an embedded LocalCluster of ``workers`` processes, or a remote scheduler.

    Returns ``(client, description, close)``. Raises :class:`InputError` naming
    ``--scheduler`` when it cannot be reached or has no usable workers.
    """
    import logging

    from distributed import Client, LocalCluster

    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
        client = Client(cluster)

        def close():
            client.close()
            cluster.close()

        return client, {"kind": "local", "address": cluster.scheduler_address, "workers": workers,
                        "threads_per_worker": 1}, close
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        raise InputError([Problem("--scheduler", scheduler,
                                  f"cannot connect ({_one_line(error, 200)}); start `dask scheduler` there and give "
                                  f"its address, e.g. tcp://host:8786, or drop --scheduler to use local workers")])
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
    except (TimeoutError, OSError) as error:
        client.close()
        raise InputError([Problem("--scheduler", scheduler,
                                  f"no worker joined within {WORKER_TIMEOUT:g} s ({type(error).__name__}); start "
                                  f"`dask worker {scheduler} --nthreads 1` on each node")])
    try:
        probes = client.run(probe_worker)
    except Exception as error:
        client.close()
        raise InputError([Problem("--scheduler", scheduler,
                                  f"a worker cannot run SeaVis cases ({_one_line(error, 200)}); install the project "
                                  f"(numpy, fmpy, dask distributed, `pip install -e .`) in every worker's Python")])
    problems = [Problem("--scheduler", f"{scheduler} (worker {address})",
                        f"runs on {p['system']} {p['machine']}; pythonfmu FMUs need a Linux x86_64 worker")
                for address, p in sorted(probes.items()) if (p["system"], p["machine"]) != ("Linux", "x86_64")]
    if problems:
        client.close()
        raise InputError(problems)
    info = client.scheduler_info()
    threads = {w["nthreads"] for w in info["workers"].values()}
    return client, {"kind": "remote", "address": scheduler, "workers": len(info["workers"]),
                    "threads_per_worker": sorted(threads),
                    "worker_versions": sorted({f"python {p['python']}, fmpy {p['fmpy']}" for p in probes.values()})}, \
        client.close


def _versions():
    import fmpy
    import numpy

    versions = {"python": platform.python_version(), "numpy": numpy.__version__, "fmpy": fmpy.__version__}
    try:
        import dask
        import distributed

        versions.update(dask=dask.__version__, distributed=distributed.__version__)
    except ImportError:  # pragma: no cover - dask is a dependency
        pass
    return versions


def _now():
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _progress(total, initial, enabled):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="case", file=sys.stderr, leave=False, desc="campaign")


def run_campaign(campaign, out_dir, workers=DEFAULT_WORKERS, scheduler=None, client=None, keep_results=False,
                 resume=False, progress=None, report=True):
    """Run every case of ``campaign`` (skipping those done with ``resume``); write OUT.

    Parameters
    ----------
    campaign : Campaign
        Checked here (:meth:`Campaign.check`).
    out_dir : str or Path
    workers : int
        Local worker processes; ``0`` runs the cases one after the other in this
        process (no Dask).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) instead of a local cluster.
    client : distributed.Client, optional
        Use this client (tests, notebooks); ``workers`` and ``scheduler`` are then ignored.
    keep_results : bool
        Also write ``OUT/runs/<case id>/results.csv`` (+ ``run.json``, ``metrics.json``).
    resume : bool
        Keep the rows of ``OUT/cases.jsonl`` (same campaign only) and run the others.
    progress : bool, optional
        Progress bar over cases (default: only when stderr is a terminal).
    report : bool
        Also write ``report.html``.

    Returns
    -------
    CampaignResult
    """
    campaign.check()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    definition = campaign.definition()
    digest = campaign.digest()
    cases = campaign.cases()
    by_id = {case.case_id: case for case in cases}
    campaign_path = out_dir / CAMPAIGN_FILE
    resume = resume and campaign_path.exists()  # nothing to resume: a fresh campaign
    if resume:
        previous = json.loads(campaign_path.read_text())
        if previous.get("digest") != digest:
            changed = [key for key in definition if previous.get("definition", {}).get(key) != definition[key]]
            raise InputError([Problem("--resume", str(out_dir),
                                      f"holds a different campaign (changed: {', '.join(changed) or 'FMUs'}); give "
                                      f"the same systems and options, or another --out, or drop --resume")])
    done_rows = _Table.read(out_dir / CASES_FILE) if resume else {}
    done = {cid for cid, row in done_rows.items() if cid in by_id and row.get("status") in (COMPLETED, FAILED)}
    todo = [case for case in cases if case.case_id not in done]
    began = wallclock.perf_counter()
    close = None
    cluster = {"kind": "none (all cases done)", "workers": 0}
    if todo and not (client is None and workers == 0 and scheduler is None):
        # Connect before touching OUT: an unreachable scheduler is bad input, and leaves OUT as it was.
        if client is None:
            client, cluster, close = connect(workers, scheduler)
        else:
            cluster = {"kind": "given", "address": client.scheduler.address,
                       "workers": len(client.scheduler_info()["workers"])}
    elif todo:
        cluster = {"kind": "in-process", "workers": 0, "threads_per_worker": 1}
    if not resume:
        shutil.rmtree(out_dir / RUNS_DIR, ignore_errors=True)
    table = _Table(out_dir / CASES_FILE, fresh=not resume)
    history = previous.get("invocations", []) if resume else []
    info = {"digest": digest, "definition": definition, "status": "running", "cases": len(cases),
            "started": _now(), "versions": _versions(), "host": platform.node(), "cpu_count": os.cpu_count()}
    info.update(_info_for_report(campaign))
    campaign_path.write_text(json.dumps(info, indent=2, default=str) + "\n")

    show = sys.stderr.isatty() if progress is None else progress
    bar = _progress(len(cases), len(cases) - len(todo), show)
    interrupted = False
    setup_time = 0.0
    ran = 0

    def record(case, result):
        nonlocal ran
        row = _row(campaign, case, result)
        if keep_results and "csv_gz" in result:
            _write_case_files(out_dir, case, result, row)
        table.add(row)
        ran += 1
        if bar is not None:
            bar.update(1)

    try:
        if todo:
            stop_times = {i: campaign.stop_time_of(i) for i in range(len(campaign.systems))}
            bundle = make_bundle(campaign)
            if client is None:
                setup_time = wallclock.perf_counter() - began
                for case in todo:
                    record(case, run_case(bundle, case.payload(stop_times[case.system]), keep_results))
            else:
                # Once to every worker, not once per task: the tasks refer to it by key.
                bundle_future = client.scatter(bundle, broadcast=True, hash=False)
                setup_time = wallclock.perf_counter() - began
                _run_on_dask(client, bundle_future, todo, stop_times, keep_results, record)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        table.close()
        if close is not None:
            close()
    wall = wallclock.perf_counter() - began
    rows = [row for cid, row in {**done_rows, **table.rows}.items() if cid in by_id]
    frame = build_frame(rows, campaign)
    write_tables(frame, out_dir)
    counts = {status: int((frame["status"] == status).sum()) for status in (COMPLETED, FAILED, LOST)}
    run_wall = wall - setup_time
    info.update({
        "status": "interrupted" if interrupted else ("done" if len(rows) == len(cases) else "incomplete"),
        "finished": _now(), "cluster": cluster, "cases_run": ran, "cases_skipped": len(cases) - len(todo),
        "cases_done": len(rows), **{f"cases_{k}": v for k, v in counts.items()},
        "timing": {"wall_time_s": round(wall, 3), "setup_time_s": round(setup_time, 3),
                   "run_time_s": round(run_wall, 3),
                   "runs_per_minute": round(ran / run_wall * 60, 2) if ran and run_wall > 0 else None,
                   "mean_case_wall_time_s": round(float(frame["wall_time_s"].mean()), 3) if len(frame) else None},
        "keep_results": keep_results,
    })
    info["invocations"] = history + [{key: info[key] for key in ("started", "finished", "status", "cluster",
                                                                  "cases_run", "cases_skipped", "timing")}]
    campaign_path.write_text(json.dumps(info, indent=2, default=str) + "\n")
    if report and len(frame):
        from .campaign_report import write_campaign_report

        write_campaign_report(out_dir, frame=frame, info=info)
    return CampaignResult(out_dir, frame.to_dict("records"), ran, len(cases) - len(todo), info, interrupted)


def _info_for_report(campaign):
    """The parts of campaign.json the report and the rerun commands read."""
    return {
        "systems": [{"label": s.label, "name": s.system.name, "path": s.path,
                     "seed_params": [f"{a}.{b}" for a, b in campaign.seed_targets(i)]}
                    for i, s in enumerate(campaign.systems)],
        "grid": [{"param": axis.label, "values": list(axis.values)} for axis in campaign.grid],
        "fixed": {f"{i}.{n}": v for (i, n), v in campaign.fixed.items()},
        "seeds": campaign.seeds,
        "base_seed": campaign.base_seed,
        "stop_time": campaign.stop_time,
    }


def label_systems(systems, paths=None):
    """Wrap systems as :class:`CampaignSystem`, labelled by name (made unique by path stem or number)."""
    paths = paths or [None] * len(systems)
    names = [s.name for s in systems]
    entries = []
    for i, (system, path) in enumerate(zip(systems, paths)):
        label = system.name
        if names.count(label) > 1:
            stem = Path(path).stem if path else ""
            label = stem if stem and [Path(p).stem if p else "" for p in paths].count(stem) == 1 else f"{label}#{i + 1}"
        entries.append(CampaignSystem(label, system, str(path) if path else None))
    return entries


def default_out_dir(campaign):
    names = "_".join(dict.fromkeys(entry.label for entry in campaign.systems))
    return Path("reports") / f"{names}_sweep"
