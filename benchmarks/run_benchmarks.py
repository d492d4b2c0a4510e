"""SeaVis master benchmarks: ours against the FMI floor, fmpy, libcosim, Ecos and our own cores without FMI.

Usage (``make benchmark`` runs the first line)::

    .venv/bin/python benchmarks/run_benchmarks.py
    .venv/bin/python benchmarks/run_benchmarks.py --repeat 7 --out benchmarks/results.json
    .venv/bin/python benchmarks/run_benchmarks.py --quick          # fewer repeats, no 1-hour run

Measures, side by side, each the best of ``--repeat`` runs after a warm-up
(the variants of a section take turns, so a busy machine hurts them alike):

1. the ledges scenario (``ssp/ledges.ssp``, LQR, 5 m/s, ``--stop-time 21``)
   through our master with CSV recording, in-memory recording and none, and
   with CSV recording stepped by two processes (``run --processes 2``,
   checked bit-identical to one): wall time, real-time factor; and Ecos (:mod:`ecos_peer`, the
   unchanged ``.ssp``, nothing recorded, each run a process of its own, in turns with the others);
2. the same model cores stepped directly in one loop without FMI
   (:mod:`direct_loop`, bit-identical results): from the pure-Python sources,
   and in a process of its own with the cores compiled as in the FMUs
   (``build_fmus.COMPILED_CORES``, bit-identical to the pure loop); and the
   FMI floor of that system (:func:`fmi_floor.ledges_floor`), and the ratios;
3. the chain of three Lag FMUs (:mod:`chain`, 200 Hz, 4000 macro steps)
   through our master, fmpy's ``simulate_ssp`` and libcosim, in macro steps/s;
4. the FMI floor of that chain (:class:`fmi_floor.ChainFloor`): raw ctypes
   calls, and fmpy's high-level calls for reference;
5. peak memory of a 1-hour recorded run of the chain (:mod:`memory_run`);
6. OMSimulator (:mod:`omsimulator_peer`, where ``OMSIMULATOR_HOME`` points at
   an installation; otherwise the section says it was skipped and why): the
   chain, nothing recorded and CSV, interleaved with our master's same runs,
   and the ledges scenario at a single rate (OMSimulator steps every component
   at the one system step; the controllers keep their own 50 Hz), against ours at a single rate;
7. the whole ``python -m orchestrator run ssp/ledges.ssp`` command as a
   process (set-up, stepping, CSV, metrics, report), with and without the
   report, run with Python's default bytecode caching (``PYTHONDONTWRITEBYTECODE``
   removed from its environment, as in a user's shell), in turns with a whole Ecos process running the
   same course (:mod:`ecos_peer`: start-up, loading, initialisation, stepping, nothing recorded);
8. campaign throughput (:mod:`campaign_throughput`): seeded disturbed ledges
   cases per minute on 1 and 2 Dask workers.

Prints a table and writes ``benchmarks/results.json`` (machine, versions,
every time measured, the targets and whether they are met). See
docs/PERFORMANCE.md.
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(ROOT), str(HERE)]

import chain  # noqa: E402
import ecos_peer  # noqa: E402
import omsimulator_peer  # noqa: E402

LEDGES_SSP = ROOT / "ssp" / "ledges.ssp"
LEDGES_STOP = 21.0

#: Targets of the performance issue (docs/PERFORMANCE.md).
TARGET_FLOOR_FRACTION = 0.80
TARGET_REAL_TIME = 50.0
TARGET_DIRECT_RATIO = 1.5
#: Targets of issue 15: at most this fraction of OMSimulator's time (chain), at least this real-time
#: factor (ledges stepping, CSV), at most this wall time for the whole `run` with its report [s].
TARGET_OMSIMULATOR_FRACTION = 0.9
TARGET_REAL_TIME_NOW = 100.0
TARGET_WHOLE_RUN_S = 1.5
TARGET_CASES_PER_MINUTE = 300.0


# -- machine -------------------------------------------------------------------------

def machine_info():
    def version(module):
        try:
            from importlib.metadata import version as v

            return v(module)
        except Exception:  # noqa: BLE001 - not installed
            return None

    from machine import cpu_model

    cpu = cpu_model(platform.processor() or platform.machine())
    try:
        commit = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True,
                                text=True, timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "fmpy": version("fmpy"),
        "pythonfmu": version("pythonfmu"),
        "libcosimpy": version("libcosimpy"),
        "ecospy": version("ecospy"),
        "numpy": version("numpy"),
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "commit": commit,
        "load_average_start": _load(),
    }


def _load():
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


# -- measuring -------------------------------------------------------------------------

def take_turns(variants, repeat):
    """Run every ``(name, function)`` once as warm-up, then ``repeat`` rounds in turn.

    Each function returns the seconds it measured (and optionally a value, as
    ``(seconds, value)``). Returns ``{name: {"times": [...], "best": s, "value": v}}``.
    """
    results = {name: {"times": [], "value": None} for name, _ in variants}
    for round_ in range(repeat + 1):
        for name, function in variants:
            out = function()
            seconds, value = out if isinstance(out, tuple) else (out, None)
            if round_:
                results[name]["times"].append(seconds)
            results[name]["value"] = value
    for entry in results.values():
        entry["best"] = min(entry["times"])
        entry["median"] = statistics.median(entry["times"])
    return results


def _our_master(system, observer, out_dir=None, step_loop=None, processes=1):
    """A function timing one run of ``system`` through our master: seconds from the first step to the end.

    With ``processes`` > 1 the instances are stepped by that many processes (``run --processes``); the
    CSV then goes to ``results_<processes>_processes.csv``, and the time includes forking them.
    """
    from orchestrator.run.execution import Execution
    from orchestrator.observer.observers import CsvObserver, MemoryObserver

    csv_name = "results.csv" if processes == 1 else f"results_{processes}_processes.csv"

    def run():
        execution = Execution(system, step_loop=step_loop, processes=processes)
        last = None
        if observer == "csv":
            execution.add_observer(CsvObserver(Path(out_dir) / csv_name))
        elif observer == "memory":
            memory = MemoryObserver()
            execution.add_observer(memory)
        began = time.perf_counter()
        outcome = execution.run()
        total = time.perf_counter() - began
        assert outcome.ok, outcome.error
        if observer == "memory":
            last = memory.series()
        # Stepping, recording and finishing the observers; instantiation and initialisation excluded.
        return total - outcome.init_wall_time, last

    return run


# -- sections ---------------------------------------------------------------------------

def bench_chain(lag_fmu, out_dir, repeat):
    from fmi_floor import ChainFloor

    steps = int(round(chain.STOP_TIME / chain.BASE_STEP))
    system = chain.chain_system(lag_fmu)
    floor = ChainFloor(lag_fmu)
    try:
        variants = [
            ("floor_raw", lambda: floor.raw(steps)),
            ("master_csv", _our_master(system, "csv", out_dir)),
            ("master_memory", _our_master(system, "memory")),
            ("master_none", _our_master(system, None)),
            ("master_python_loop_csv", _our_master(system, "csv", out_dir, step_loop="python")),
            ("master_python_loop_none", _our_master(system, None, step_loop="python")),
            ("floor_fmpy_calls", lambda: floor.high_level(steps)),
        ]
        # A run takes ~50 ms: three times the rounds, for a steadier best.
        results = take_turns(variants, 3 * repeat)
        costs = floor.call_costs()
    finally:
        floor.close()
    expected = chain.expected_final_values(steps)[2]
    final = results["master_memory"]["value"]["lag3.y"][-1]
    for name in ("floor_raw", "floor_fmpy_calls"):
        assert results[name]["value"] == expected, (name, results[name]["value"], expected)
    assert final == expected, ("our master", final, expected)
    for name, entry in results.items():
        entry["value"] = None
        entry["steps_per_s"] = steps / entry["best"]
    results["call_costs_s"] = costs
    results["steps"] = steps
    results["lag3_y"] = expected
    return results


def bench_external(ssp, repeat, lag3_expected):
    script = HERE / "external_masters.py"
    parameters = {f"{name}.tau": tau for name, tau in chain.TAUS.items()}
    parameters["lag1.u"] = 1.0
    runs = {
        "fmpy_simulate_ssp": ["fmpy", "--repeat", str(repeat), "--parameters", json.dumps(parameters)],
        "libcosim_file_observer": ["libcosim", "--repeat", str(min(repeat, 3)), "--observer", "file"],
        "libcosim_no_observer": ["libcosim", "--repeat", str(min(repeat, 3)), "--observer", "none"],
    }
    results = {}
    for name, arguments in runs.items():
        command = [sys.executable, str(script), arguments[0], str(ssp), *arguments[1:]]
        done = subprocess.run(command, capture_output=True, text=True, timeout=600)
        lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
        if done.returncode != 0 or not lines:
            results[name] = {"error": (done.stderr or done.stdout).strip().splitlines()[-5:]}
            continue
        data = json.loads(lines[-1])
        data["best"] = min(data["times"])
        data["steps_per_s"] = data["steps"] / data["best"]
        data["same_result"] = data["lag3_y"] == lag3_expected
        results[name] = data
    return results


def stale_sources(system):
    """Files inside the system's FMUs that differ from components/ (the FMUs need `make fmus`)."""
    import zipfile

    stale = set()
    for component in system.components:
        with zipfile.ZipFile(component.fmu) as archive:
            for member in archive.namelist():
                if not member.startswith("resources/") or not member.endswith(".py") or "/pythonfmu/" in member:
                    continue
                relative = member[len("resources/"):]
                source = ROOT / "components" / relative
                if not source.exists():
                    source = ROOT / "components" / "slaves" / relative
                if source.exists() and source.read_bytes() != archive.read(member):
                    stale.add(f"{Path(component.source).name}:{relative}")
    return sorted(stale)


def bench_ledges(work_dir, repeat, ecos_missing=None):
    """The ledges scenario's variants in turns; Ecos's stepping (child processes) among them unless
    ``ecos_missing`` says why not."""
    from direct_loop import DirectLedges, check_against_master
    from fmi_floor import ledges_floor
    from orchestrator.run.runner import RunTimes, run_system
    from orchestrator.ssp import read_system

    system = read_system(LEDGES_SSP, work_dir=work_dir)
    system.stop_time = LEDGES_STOP
    steps = int(round((LEDGES_STOP - system.start_time) / system.base_step))
    variants = [
        ("master_csv", _our_master(system, "csv", work_dir)),
        ("master_none", _our_master(system, None)),
        ("fmi_floor", lambda: ledges_floor(system)[0]),
        ("master_memory", _our_master(system, "memory")),
        ("master_python_loop_csv", _our_master(system, "csv", work_dir, step_loop="python")),
        ("master_csv_2_processes", _our_master(system, "csv", work_dir, processes=2)),
    ]
    try:
        direct = DirectLedges(system)
        mismatches = check_against_master(system, LEDGES_STOP)
        variants.insert(1, ("direct_loop", lambda: direct.run(LEDGES_STOP)[1]))
        direct_error = None
    except Exception as error:  # noqa: BLE001 - e.g. a controller core whose interface is changing
        mismatches, direct_error = ["(no direct loop)"], f"{type(error).__name__}: {error}"
    if not ecos_missing:  # (stepping s, final vehicle.z) of one child process
        variants.append(("ecos_none", lambda: ecos_peer.measure(LEDGES_SSP, LEDGES_STOP)[1:]))
    results = take_turns(variants, repeat)
    if ecos_missing:
        results["ecos_none_error"] = ecos_missing
    else:
        results["ecos_vehicle_z"] = results["ecos_none"]["value"]
    results["two_processes_bit_identical"] = ((Path(work_dir) / "results_2_processes.csv").read_bytes()
                                              == (Path(work_dir) / "results.csv").read_bytes())
    results["direct_loop_error"] = direct_error
    # The direct loop with the compiled cores runs in a child process (its seavis_core would clash with the
    # FMUs' copies in this one), so it cannot take turns with the variants above: it runs right after them,
    # with the same repeat count, and reports its own measured times.
    compiled, compiled_error = direct_loop_compiled(repeat)
    if compiled is not None:
        results["direct_loop_compiled"] = compiled
    results["direct_loop_compiled_error"] = compiled_error
    for entry in [e for e in results.values() if isinstance(e, dict) and "best" in e]:
        entry["value"] = None
        entry["real_time_factor"] = (LEDGES_STOP - system.start_time) / entry["best"]
        entry["us_per_step"] = entry["best"] / steps * 1e6
    outcome, folder = run_system(system, Path(work_dir) / "run_system", times=RunTimes(stop_time=LEDGES_STOP),
                                 progress=False, report=False)
    info = json.loads((folder / "run.json").read_text())
    results["run_system"] = {"status": outcome.status, "wall_time_s": info["wall_time_s"],
                             "real_time_factor": info["real_time_factor"]}
    results["steps"] = steps
    results["bit_identical_to_direct_loop"] = not mismatches
    # The compiled direct loop against the pure one (rows recorded in the child; None: not compared).
    results["compiled_direct_loop_bit_identical"] = compiled["bit_identical_to_pure_direct_loop"] if compiled else None
    results["compiled_direct_loop_mismatching_columns"] = compiled["mismatching_columns"] if compiled else None
    results["stale_fmu_sources"] = stale_sources(system)
    results["mismatching_columns"] = mismatches
    results["columns"] = len((folder / "results.csv").open().readline().split(","))
    return results


def direct_loop_compiled(repeat):
    """The ledges direct loop with the cores compiled as in the FMUs, timed in a child process.

    Runs ``direct_loop.py --compiled-cores --check``: ``repeat`` runs after a warm-up, and its rows
    compared with the pure-source loop's. Returns ``(entry, None)``, ``entry`` holding ``times``,
    ``best``, ``median``, the compiled modules and the comparison, or ``(None, error)``.
    """
    command = [sys.executable, str(HERE / "direct_loop.py"), "--compiled-cores", "--ssp", str(LEDGES_SSP),
               "--stop-time", repr(LEDGES_STOP), "--repeat", str(repeat), "--json", "--check"]
    try:
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=900)
    except (OSError, subprocess.SubprocessError) as error:
        return None, f"{type(error).__name__}: {error}"
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if not lines:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        return None, f"exit status {done.returncode}: {tail[0]}"
    data = json.loads(lines[-1])
    if not data.get("times"):
        return None, "the child measured no run"
    entry = {"times": data["times"], "best": min(data["times"]), "median": statistics.median(data["times"]),
             "value": None, "compiled_modules": data.get("compiled_modules"),
             "bit_identical_to_pure_direct_loop": data.get("bit_identical"),
             "mismatching_columns": data.get("mismatching_columns")}
    return entry, None


def bench_omsimulator(lag_fmu, chain_ssp, work_dir, repeat):
    """OMSimulator against our master, interleaved: the chain (nothing recorded, CSV) and ledges at one rate."""
    from dataclasses import replace

    from orchestrator.ssp import read_system

    why = omsimulator_peer.why_unavailable()
    if why:
        return {"skipped": why}
    work_dir = Path(work_dir)
    stop, h = chain.STOP_TIME, chain.BASE_STEP
    system = chain.chain_system(lag_fmu)
    variants = [
        ("ours_none", _our_master(system, None)),
        ("omsimulator_none", lambda: omsimulator_peer.measure(chain_ssp, stop, h)[0]),
        ("ours_csv", _our_master(system, "csv", work_dir)),
        ("omsimulator_csv", lambda: omsimulator_peer.measure(chain_ssp, stop, h, str(work_dir / "oms.csv"))[0]),
    ]
    results = {"chain": take_turns(variants, repeat)}
    final = omsimulator_peer.measure(chain_ssp, stop, h, variables=[("lag_chain", "lag3", "y")])[1]
    results["chain"]["omsimulator_lag3_y"] = final.get("lag_chain.lag3.y")
    if LEDGES_SSP.exists():
        ledges = read_system(LEDGES_SSP, work_dir=work_dir / "ledges")
        ledges.stop_time = LEDGES_STOP
        single_rate = replace(ledges, components=[replace(c, step_size=None) for c in ledges.components])
        variants = [
            ("ours_single_rate_none", _our_master(single_rate, None)),
            ("omsimulator_none", lambda: omsimulator_peer.measure(LEDGES_SSP, LEDGES_STOP, ledges.base_step)[0]),
            ("ours_single_rate_csv", _our_master(single_rate, "csv", work_dir)),
            ("omsimulator_csv", lambda: omsimulator_peer.measure(LEDGES_SSP, LEDGES_STOP, ledges.base_step,
                                                                 str(work_dir / "oms_ledges.csv"))[0]),
        ]
        results["ledges_single_rate"] = take_turns(variants, max(3, repeat // 2))
    for section in results.values():
        for entry in section.values():
            if isinstance(entry, dict):
                entry["value"] = None
    return results


def bench_whole_run(work_dir, repeat, ecos=False):
    """``python -m orchestrator run ssp/ledges.ssp`` as a whole process: wall seconds, with and without the report
    (and, with ``ecos``, a whole Ecos process on the same course)."""
    from orchestrator.ssp import read_system

    out = Path(work_dir) / "whole_run"

    environment = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}

    def command(*extra):
        def run():
            began = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(LEDGES_SSP), "--out", str(out),
                                   "--overwrite", "--quiet", *extra], cwd=ROOT, capture_output=True, text=True,
                                  timeout=600, env=environment)
            seconds = time.perf_counter() - began
            if done.returncode != 0:
                raise RuntimeError(f"run failed (exit {done.returncode}): {done.stderr.strip()[-300:]}")
            return seconds
        return run

    variants = [("with_report", command()), ("no_report", command("--no-report"))]
    if ecos:  # the same course as a whole Ecos process (ecos_peer), nothing recorded
        stop = read_system(LEDGES_SSP).stop_time
        variants.append(("ecos_no_recording", lambda: ecos_peer.measure(LEDGES_SSP, stop)[0]))
    return take_turns(variants, repeat)


def bench_campaign(work_dir, cases, repeat):
    """Seeded disturbed ledges cases per minute on 1 and 2 Dask workers (:mod:`campaign_throughput`), interleaved."""
    import campaign_throughput

    runs = {1: [], 2: []}
    for round_ in range(repeat):
        for workers in runs:
            timing, _ = campaign_throughput.measure(LEDGES_SSP, cases, workers, None, Path(work_dir) / f"c{round_}")
            runs[workers].append(timing)
    return {f"workers_{n}": {"runs": r, "median_runs_per_minute": statistics.median(x["runs_per_minute"] for x in r),
                             "best_runs_per_minute": max(x["runs_per_minute"] for x in r)}
            for n, r in runs.items()}


def bench_memory(lag_fmu, work_dir, hours, traced):
    command = [sys.executable, str(HERE / "memory_run.py"), str(lag_fmu), str(Path(work_dir) / "memory"),
               "--hours", str(hours), "--traced-seconds", *map(str, traced)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=1200)
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not lines:
        return {"error": (done.stderr or done.stdout).strip().splitlines()[-5:]}
    return json.loads(lines[-1])


# -- targets and report ------------------------------------------------------------------

def targets(results):
    out = []
    ch = results.get("chain")
    ext = results.get("external", {})
    led = results.get("ledges")
    if ch:
        floor = ch["floor_raw"]["steps_per_s"]
        for variant, label in (("master_csv", "CSV recording of all outputs"),
                               ("master_memory", "in-memory recording of all outputs")):
            fraction = ch[variant]["steps_per_s"] / floor
            out.append({"target": f"chain: our master ({label}) >= 80 % of the FMI floor",
                        "value": round(fraction * 100, 1), "unit": "%", "met": fraction >= TARGET_FLOOR_FRACTION})
        ours = ch["master_csv"]["steps_per_s"]
        for name, label in (("fmpy_simulate_ssp", "fmpy simulate_ssp"), ("libcosim_file_observer", "libcosim")):
            if "steps_per_s" in ext.get(name, {}):
                ratio = ours / ext[name]["steps_per_s"]
                out.append({"target": f"chain: our master (CSV) faster than {label}", "value": round(ratio, 2),
                            "unit": "x", "met": ratio > 1.0})
    if led:
        rtf = led["master_csv"]["real_time_factor"]
        out.append({"target": "ledges: our master (CSV, best) >= 50x real time", "value": round(rtf, 1), "unit": "x",
                    "met": rtf >= TARGET_REAL_TIME})
        if "direct_loop" in led:
            for variant, label in (("master_csv", "CSV"), ("master_none", "no recording")):
                ratio = led[variant]["best"] / led["direct_loop"]["best"]
                out.append({"target": f"ledges: our master ({label}) <= 1.5x the direct loop", "value": round(ratio, 2),
                            "unit": "x", "met": ratio <= TARGET_DIRECT_RATIO})
    oms = results.get("omsimulator", {}).get("chain")
    if oms:
        for ours, theirs, label in (("ours_none", "omsimulator_none", "nothing recorded"),
                                    ("ours_csv", "omsimulator_csv", "CSV recording")):
            ratio = oms[ours]["median"] / oms[theirs]["median"]
            out.append({"target": f"chain ({label}): our master <= 0.9x OMSimulator's time (medians, interleaved)",
                        "value": round(ratio, 2), "unit": "x", "met": ratio <= TARGET_OMSIMULATOR_FRACTION})
    elif "omsimulator" in results:
        out.append({"target": "chain: our master <= 0.9x OMSimulator's time", "value": "skipped: "
                    + results["omsimulator"].get("skipped", "?"), "unit": "", "met": False})
    if led:
        rtf = (LEDGES_STOP - 0.0) / led["master_csv"]["median"]
        out.append({"target": "ledges stepping (CSV recording, median) >= 100x real time", "value": round(rtf, 1),
                    "unit": "x", "met": rtf >= TARGET_REAL_TIME_NOW})
        if "master_csv_2_processes" in led:
            rtf = (LEDGES_STOP - 0.0) / led["master_csv_2_processes"]["median"]
            out.append({"target": "ledges stepping (CSV recording, median), run --processes 2 >= 100x real time",
                        "value": round(rtf, 1), "unit": "x",
                        "met": rtf >= TARGET_REAL_TIME_NOW and led["two_processes_bit_identical"]})
    whole = results.get("whole_run")
    if whole:
        seconds = whole["with_report"]["median"]
        out.append({"target": "whole `run ssp/ledges.ssp` with its report <= 1.5 s wall (median)",
                    "value": round(seconds, 2), "unit": "s", "met": seconds <= TARGET_WHOLE_RUN_S})
    camp = results.get("campaign")
    if camp:
        rate = camp["workers_2"]["median_runs_per_minute"]
        out.append({"target": "campaign: >= 300 ledges cases a minute on 2 workers (median)", "value": round(rate, 1),
                    "unit": "cases/min", "met": rate >= TARGET_CASES_PER_MINUTE})
    mem = results.get("memory")
    if mem and "maxrss_growth_bytes" in mem:
        growth = mem["maxrss_growth_bytes"]
        if mem.get("rss_before_bytes") is not None and mem.get("rss_after_bytes") is not None:
            growth = max(growth, mem["rss_after_bytes"] - mem["rss_before_bytes"])  # high-water mark and current
        out.append({"target": "memory: a 1-hour CSV-recorded run holds no more than a block (RSS growth < 1 MB)",
                    "value": round(growth / 1e6, 2), "unit": "MB", "met": growth < 1_000_000})
    return out


def _fmt(number, digits=0):
    return f"{number:,.{digits}f}".replace(",", " ")


def _mb(value):
    return "?" if value is None else f"{value / 1e6:.1f} MB"


def report(results):
    m = results["machine"]
    lines = [f"SeaVis master benchmarks: {m['cpu']}, {m['cores']} cores, Python {m['python']}, fmpy {m['fmpy']}, "
             f"pythonfmu {m['pythonfmu']}, libcosimpy {m['libcosimpy']}, ecospy {m.get('ecospy')}",
             f"{m['date']}, commit {m['commit']}; best of {results['repeat']} after a warm-up; load average "
             f"{m['load_average_start']} at start, {results.get('load_average_end')} at end", ""]
    led = results.get("ledges")
    if led:
        direct = led["direct_loop"]["best"] if "direct_loop" in led else float("nan")
        lines.append(f"Ledges scenario (LQR, 5 m/s, {LEDGES_STOP:g} s simulated, {led['steps']} base steps, "
                     f"{led['columns']} columns)  best: wall s   x real time   us/step   vs direct loop   "
                     f"median: x real time")
        for key, label in (("master_csv", "our master, CSV recording"),
                           ("master_memory", "our master, in-memory recording"),
                           ("master_none", "our master, no recording"),
                           ("master_python_loop_csv", "our master, Python tick loop, CSV recording"),
                           ("master_csv_2_processes", "our master, CSV recording, 2 stepping processes"),
                           ("ecos_none", "Ecos (ecospy), no recording (a process per run)"),
                           ("fmi_floor", "FMI floor: the same FMI calls and copies only"),
                           ("direct_loop", "direct loop: pure-Python seavis_core sources, no FMI"),
                           ("direct_loop_compiled", "direct loop: seavis_core cores compiled as in the FMUs, no FMI")):
            e = led.get(key)
            if e is None:
                lines.append(f"  {label:<64s}{'skipped' if key == 'ecos_none' else 'failed'}: "
                             f"{led.get(key + '_error')}")
                continue
            lines.append(f"  {label:<64s}{e['best']:8.3f}{e['real_time_factor']:11.1f}{e['us_per_step']:11.1f}"
                         f"{e['best'] / direct:12.2f}{LEDGES_STOP / e['median']:14.1f}")
        if "two_processes_bit_identical" in led:
            lines.append("  results of 2 stepping processes and of one bit-identical: "
                         + ("yes" if led["two_processes_bit_identical"] else "NO"))
        lines.append(f"  results of the master and the direct loop bit-identical: "
                     f"{'yes' if led['bit_identical_to_direct_loop'] else 'NO: ' + ', '.join(led['mismatching_columns'])}"
                     f"; run_system's run.json: real_time_factor {led['run_system']['real_time_factor']}")
        if "direct_loop_compiled" in led:
            same = led["compiled_direct_loop_bit_identical"]
            lines.append("  (the compiled direct loop runs in its own process, after the others, not in turns with "
                         "them)")
            lines.append("  results of the compiled and the pure direct loop bit-identical: " + (
                "yes" if same else "not compared" if same is None
                else "NO: " + ", ".join(led["compiled_direct_loop_mismatching_columns"] or [])))
        if led.get("stale_fmu_sources"):
            lines.append(f"  WARNING: the FMUs were built from other sources than components/ "
                         f"({', '.join(led['stale_fmu_sources'])}): run `make fmus`")
        lines.append("")
    elif "ledges_skipped" in results:
        lines += [f"Ledges scenario: skipped ({results['ledges_skipped']})", ""]
    ch = results.get("chain")
    if ch:
        floor = ch["floor_raw"]["steps_per_s"]
        lines.append(f"Chain of 3 Lag FMUs, 200 Hz, {ch['steps']} macro steps             macro steps/s   vs FMI floor")
        rows = [("floor_raw", "FMI floor: raw ctypes calls (fmu.dll.fmi2*)", ch),
                ("master_csv", "our master, CSV recording (all outputs)", ch),
                ("master_memory", "our master, in-memory recording (all outputs)", ch),
                ("master_none", "our master, no recording", ch),
                ("master_python_loop_csv", "our master, Python tick loop, CSV", ch),
                ("master_python_loop_none", "our master, Python tick loop, no recording", ch),
                ("floor_fmpy_calls", "fmpy high-level setReal/doStep/getReal loop", ch)]
        ext = results.get("external", {})
        rows += [("fmpy_simulate_ssp", "fmpy.ssp simulate_ssp (records in a list)", ext),
                 ("libcosim_file_observer", "libcosim, file observer (CSV)", ext),
                 ("libcosim_no_observer", "libcosim, no observer", ext)]
        for key, label, source in rows:
            e = source.get(key)
            if e is None:
                continue
            if "steps_per_s" not in e:
                lines.append(f"  {label:<52s}failed: {' '.join(e.get('error', []))[:80]}")
                continue
            lines.append(f"  {label:<52s}{_fmt(e['steps_per_s']):>12s}{e['steps_per_s'] / floor * 100:11.1f} %")
        costs = ch["call_costs_s"]
        lines.append("  one call into a Lag FMU (pythonfmu): " + ", ".join(
            f"{name} {seconds * 1e6:.2f} us" for name, seconds in costs.items()))
        lines.append("")
    oms = results.get("omsimulator")
    if oms and "skipped" in oms:
        lines += [f"OMSimulator: skipped ({oms['skipped']})", ""]
    elif oms:
        lines.append(f"Against OMSimulator (interleaved runs; seconds of stepping, median / best)")
        for section, title in (("chain", "chain of 3 Lag FMUs, 4000 steps"),
                               ("ledges_single_rate", f"ledges, {LEDGES_STOP:g} s, every component stepped at 5 ms")):
            for key, entry in oms.get(section, {}).items():
                if isinstance(entry, dict):
                    lines.append(f"  {title:<48s}{key:<26s}{entry['median']:9.4f}{entry['best']:9.4f}")
        lines.append(f"  OMSimulator's lag3.y at the end: {oms['chain'].get('omsimulator_lag3_y')!r}")
        lines.append("")
    whole = results.get("whole_run")
    if whole:
        lines += ["Whole `python -m orchestrator run ssp/ledges.ssp` process (and a whole Ecos process on the "
                  "same course), wall s (median / best)",
                  *(f"  {key:<20s}{entry['median']:8.2f}{entry['best']:8.2f}" for key, entry in whole.items()), ""]
    camp = results.get("campaign")
    if camp:
        lines.append("Campaign: seeded disturbed ledges cases (25 s each) per minute, median / best")
        lines += [f"  {key.replace('_', ' '):<20s}{e['median_runs_per_minute']:8.1f}{e['best_runs_per_minute']:8.1f}"
                  for key, e in camp.items()]
        lines.append("")
    mem = results.get("memory")
    if mem and "long_run" in mem:
        run = mem["long_run"]
        traced = ", ".join(f"{r['simulated_s']:g} s: {r['tracemalloc_peak_bytes'] / 1e3:.0f} kB"
                           for r in mem["traced_runs"])
        lines += [f"Memory: {run['simulated_s'] / 3600:g} h of the chain ({run['steps']} steps, {run['rows_written']} "
                  f"rows, {run['csv_bytes'] / 1e6:.1f} MB CSV) through our master with CSV recording, "
                  f"{run['wall_s']:.1f} s",
                  f"  max RSS {mem['maxrss_before_bytes'] / 1e6:.1f} MB after a 10 s run, "
                  f"{mem['maxrss_after_bytes'] / 1e6:.1f} MB after the hour (growth "
                  f"{mem['maxrss_growth_bytes'] / 1e3:.0f} kB; current RSS {_mb(mem.get('rss_before_bytes'))} "
                  f"before, {_mb(mem.get('rss_after_bytes'))} after; all rows as an array would be "
                  f"{mem['all_rows_as_array_bytes'] / 1e6:.1f} MB, one block is {mem['block_bytes'] / 1e3:.0f} kB)",
                  f"  tracemalloc peak of Python allocations while recording: {traced}", ""]
    elif mem:
        lines += [f"Memory: failed: {mem.get('error')}", ""]
    lines.append("Targets")
    for t in results["targets"]:
        lines.append(f"  [{'met' if t['met'] else 'NOT MET'}] {t['target']}: {t['value']} {t['unit']}")
    return "\n".join(lines)


def write_chain_ssp(lag_fmu, path):
    """The chain's ``.ssp``, written with the project's SSP writer."""
    return chain.write_chain_ssp(lag_fmu, path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="measured runs per variant, after a warm-up (>= 3)")
    parser.add_argument("--quick", action="store_true", help="3 repeats, a 6-minute instead of 1-hour memory run")
    parser.add_argument("--hours", type=float, default=1.0, help="simulated hours of the memory run")
    parser.add_argument("--no-external", action="store_true", help="skip fmpy simulate_ssp and libcosim")
    parser.add_argument("--no-ledges", action="store_true")
    parser.add_argument("--no-memory", action="store_true")
    parser.add_argument("--no-omsimulator", action="store_true", help="skip OMSimulator even where it is installed")
    parser.add_argument("--no-whole-run", action="store_true", help="skip timing the whole `run` command")
    parser.add_argument("--no-ecos", action="store_true", help="skip Ecos (ecospy) in the ledges and whole-run tables")
    parser.add_argument("--no-campaign", action="store_true", help="skip the campaign throughput")
    parser.add_argument("--campaign-cases", type=int, default=24, help="cases per campaign measurement")
    parser.add_argument("--out", default=str(HERE / "results.json"))
    args = parser.parse_args(argv)
    repeat = 3 if args.quick else max(3, args.repeat)
    hours = 0.1 if args.quick else args.hours
    results = {"machine": machine_info(), "repeat": repeat}
    ecos_missing = "--no-ecos" if args.no_ecos else ecos_peer.why_unavailable()
    began = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="seavis_bench_") as tmp:
        tmp = Path(tmp)
        lag = chain.build_lag_fmu(tmp / "fmus")
        ssp = write_chain_ssp(lag, tmp / "lag_chain.ssp")
        print("chain: our master, FMI floor ...", file=sys.stderr, flush=True)
        results["chain"] = bench_chain(lag, tmp, repeat)
        if not args.no_external:
            print("chain: fmpy simulate_ssp, libcosim ...", file=sys.stderr, flush=True)
            results["external"] = bench_external(ssp, repeat, results["chain"]["lag3_y"])
        if args.no_ledges:
            results["ledges_skipped"] = "--no-ledges"
        elif not LEDGES_SSP.exists():
            results["ledges_skipped"] = f"{LEDGES_SSP.relative_to(ROOT)} missing: run `make fmus`"
        else:
            print("ledges: our master, direct loop, FMI floor, Ecos ...", file=sys.stderr, flush=True)
            results["ledges"] = bench_ledges(tmp / "ledges", repeat, ecos_missing)
        if args.no_omsimulator:
            results["omsimulator"] = {"skipped": "--no-omsimulator"}
        else:
            print("OMSimulator against our master ...", file=sys.stderr, flush=True)
            results["omsimulator"] = bench_omsimulator(lag, ssp, tmp, repeat)
        if not args.no_whole_run and LEDGES_SSP.exists():
            print("the whole `run ssp/ledges.ssp` command ...", file=sys.stderr, flush=True)
            results["whole_run"] = bench_whole_run(tmp, repeat, ecos=not ecos_missing)
        if not args.no_campaign and LEDGES_SSP.exists():
            print("campaign throughput on 1 and 2 Dask workers ...", file=sys.stderr, flush=True)
            results["campaign"] = bench_campaign(tmp / "campaign", args.campaign_cases, 2 if args.quick else 3)
        if not args.no_memory:
            print(f"memory: {hours:g} h recorded run ...", file=sys.stderr, flush=True)
            results["memory"] = bench_memory(lag, tmp, hours, [30.0, 120.0])
    results["load_average_end"] = _load()
    results["benchmark_wall_s"] = round(time.perf_counter() - began, 1)
    results["targets"] = targets(results)
    text = report(results)
    print(text)
    Path(args.out).write_text(json.dumps(results, indent=2, default=str) + "\n")
    print(f"\nwrote {args.out} ({results['benchmark_wall_s']} s)")


if __name__ == "__main__":
    main()
