"""Peak memory of a long recorded run: the 3-Lag chain through our master with CSV recording.

Run as a script in a fresh process (so that ``ru_maxrss`` is this run's)::

    python benchmarks/memory_run.py LAG.fmu OUT_DIR [--hours 1] [--traced-seconds 60 300]

1. A 10 s run (warm-up: every import, the FMU's library, the first blocks)
   and ``ru_maxrss`` after it: the process's high-water mark before the long run.
2. The long run (``--hours``, 720 000 base steps per hour) with
   :class:`~orchestrator.observer.observers.CsvObserver`, and ``ru_maxrss`` after it.
   Resident memory that grew with the run would raise the high-water mark by
   the size of what is held (720 000 rows × 4 columns as floats: 23 MB as an
   array, ~100 MB as Python floats). The current resident size (``VmRSS``)
   before and after is reported too: the high-water mark alone could hide a
   growth smaller than a transient peak of the warm-up.
3. ``tracemalloc``'s peak of Python allocations during shorter recorded runs
   (``--traced-seconds``; tracing makes the master ~20× slower, so not for the
   full hour): the peak must not grow with the run's length.

Prints one JSON object on its last line.

The whole command, report and metrics included (issue 13: the process must
stay under 300 MB for a 1-hour run)::

    python benchmarks/memory_run.py cli SYSTEM OUT_DIR [--stop-time 3600]

runs ``python -m orchestrator run SYSTEM --stop-time T --out OUT_DIR
--overwrite --quiet`` as a child and reports its high-water mark
(``ru_maxrss`` from ``wait4``), exit status, wall time and file sizes.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]

import chain  # noqa: E402
from orchestrator.run.execution import Execution  # noqa: E402
from orchestrator.observer.observers import BLOCK_ROWS, CsvObserver  # noqa: E402


def _maxrss_bytes():
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss if sys.platform == "darwin" else rss * 1024  # Linux reports kB


def _rss_bytes():
    """Current resident set size (Linux ``/proc/self/status``), or None elsewhere."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _run(lag_fmu, out, seconds, trace=False):
    execution = Execution(chain.chain_system(lag_fmu, stop_time=seconds))
    observer = CsvObserver(out / "results.csv")
    execution.add_observer(observer)
    if trace:
        tracemalloc.start()
    began = time.perf_counter()
    outcome = execution.run()
    wall = time.perf_counter() - began
    peak = None
    if trace:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert outcome.ok, outcome.error
    size = (out / "results.csv").stat().st_size
    return {"simulated_s": seconds, "steps": outcome.steps, "rows_written": observer.rows_written,
            "csv_bytes": size, "wall_s": round(wall, 3), "tracemalloc_peak_bytes": peak}


def measure_cli(argv):
    """``cli SYSTEM OUT_DIR [--stop-time T]``: the whole ``run`` command's peak memory (see the module doc)."""
    parser = argparse.ArgumentParser(prog="memory_run.py cli")
    parser.add_argument("system")
    parser.add_argument("out_dir")
    parser.add_argument("--stop-time", type=float, default=3600.0)
    args = parser.parse_args(argv)
    command = [sys.executable, "-m", "orchestrator", "run", args.system, "--stop-time", repr(args.stop_time),
               "--out", args.out_dir, "--overwrite", "--quiet"]
    began = time.perf_counter()
    child = subprocess.Popen(command, cwd=HERE.parent)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - began
    out = Path(args.out_dir) if Path(args.out_dir).is_absolute() else HERE.parent / args.out_dir
    sizes = {p.name: p.stat().st_size for p in sorted(out.iterdir())} if out.is_dir() else {}
    maxrss = usage.ru_maxrss if sys.platform == "darwin" else usage.ru_maxrss * 1024
    print(json.dumps({"command": command[1:], "exit": os.waitstatus_to_exitcode(status), "wall_s": round(wall, 1),
                      "maxrss_bytes": maxrss, "files_bytes": sizes}))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["cli"]:
        return measure_cli(argv[1:])
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("lag_fmu")
    parser.add_argument("out_dir")
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--traced-seconds", type=float, nargs="*", default=[60.0, 300.0])
    args = parser.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    warm = _run(args.lag_fmu, out, 10.0)
    rss_before, current_before = _maxrss_bytes(), _rss_bytes()
    long_run = _run(args.lag_fmu, out, 3600.0 * args.hours)
    rss_after, current_after = _maxrss_bytes(), _rss_bytes()
    traced = [_run(args.lag_fmu, out, seconds, trace=True) for seconds in args.traced_seconds]
    (out / "results.csv").unlink()
    columns = 4
    print(json.dumps({
        "warm_up": warm, "long_run": long_run,
        "maxrss_before_bytes": rss_before, "maxrss_after_bytes": rss_after,
        "maxrss_growth_bytes": rss_after - rss_before,
        "rss_before_bytes": current_before, "rss_after_bytes": current_after,
        "traced_runs": traced,
        "block_bytes": BLOCK_ROWS * columns * 8,
        "all_rows_as_array_bytes": long_run["rows_written"] * columns * 8,
    }))


if __name__ == "__main__":
    main()
