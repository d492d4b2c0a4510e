"""Campaign throughput: runs per minute of the ledges scenario (LQR) on 1 and 2 Dask workers.

Usage::

    .venv/bin/python benchmarks/campaign_throughput.py [--system ssp/ledges.ssp] [--cases 16]
        [--workers 1 2] [--repeat R] [--stop-time T] [--out reports/benchmarks/campaign_throughput.json]
    .venv/bin/python benchmarks/campaign_throughput.py --profile benchmarks/profiles/campaign_case_after.pyinstrument.txt

Each configuration is a fresh Monte Carlo campaign of ``--cases`` replicates of
the system (``--seeds N`` with ``environment.disturbance_sigma=0.4``, i.e. the
disturbed test with seeded disturbances and sensor noise), run exactly as
``python -m orchestrator sweep`` runs it: an embedded LocalCluster of process
workers (one thread each), the bundle scattered once, one task per case.
``--workers 0`` is the in-process serial baseline (no Dask).

Reported per configuration:

* ``runs_per_minute``: cases / time from the first submitted case to the last
  result (cluster start and scatter excluded) — the steady rate a long
  campaign approaches;
* ``end_to_end_runs_per_minute``: cases / the whole ``run_campaign`` call
  (cluster start-up, scatter, tables and report included);
* ``mean_case_wall_time_s``: the co-simulation time of one case inside its worker;

and the speed-up of each worker count over the first one given (best of
``--repeat`` runs, which are interleaved; the median is reported too). The tables of
all configurations are also checked to be identical (wall time aside).

``--profile FILE`` instead runs ``--cases`` cases of the same campaign in this
process through the code a Dask worker runs for each task
(:func:`orchestrator.campaign.run_case` on the bundle), after one warm-up case
that writes and extracts the FMUs as a worker's first case does, under
pyinstrument (1 ms interval: a finer one inflates the FMUs' Python code
several times over), and writes the text profile to FILE.
"""

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def machine():
    from machine import cpu_model

    model = cpu_model()
    import dask
    import distributed
    import fmpy
    import numpy

    return {"cpus": os.cpu_count(), "cpu_model": model, "platform": platform.platform(),
            "python": platform.python_version(), "numpy": numpy.__version__, "fmpy": fmpy.__version__,
            "dask": dask.__version__, "distributed": distributed.__version__}


def measure(system_path, cases, workers, stop_time, scratch):
    import pandas as pd

    from orchestrator.campaign import run_campaign

    campaign = make_campaign(system_path, cases, stop_time)
    out = Path(scratch) / f"workers_{workers}"
    began = time.perf_counter()
    result = run_campaign(campaign, out, workers=workers, progress=False)
    total = time.perf_counter() - began
    timing = result.info["timing"]
    frame = pd.read_parquet(out / "metrics.parquet")
    return {
        "workers": workers,
        "cases": cases,
        "completed": int((frame["status"] == "completed").sum()),
        "stop_time_s": campaign.stop_time_of(0),
        "setup_time_s": timing["setup_time_s"],
        "run_time_s": timing["run_time_s"],
        "total_time_s": round(total, 3),
        "runs_per_minute": timing["runs_per_minute"],
        "end_to_end_runs_per_minute": round(cases / total * 60, 2),
        "mean_case_wall_time_s": timing["mean_case_wall_time_s"],
    }, frame.drop(columns="wall_time_s")


def make_campaign(system_path, cases, stop_time):
    """The benchmark's campaign: ``cases`` seeded replicates of the system with disturbance_sigma = 0.4."""
    from orchestrator.campaign import Campaign, label_systems
    from orchestrator.ssp import read_system

    system = read_system(system_path)
    return Campaign(label_systems([system], [str(system_path)]), seeds=cases,
                    fixed={("environment", "disturbance_sigma"): 0.4}, stop_time=stop_time)


def profile_cases(system_path, cases, stop_time, out):
    """Profile ``cases`` cases through the worker's code path (after one warm-up case); write the text to ``out``."""
    from pyinstrument import Profiler

    from orchestrator.campaign import make_bundle, run_case

    campaign = make_campaign(system_path, cases + 1, stop_time)
    campaign.check()
    bundle = make_bundle(campaign)
    todo = [case.payload(campaign.stop_time_of(case.system)) for case in campaign.cases()]
    run_case(bundle, todo[0])  # a worker's first case: FMUs written, extracted, libraries loaded
    profiler = Profiler(interval=0.001)
    began = time.perf_counter()
    profiler.start()
    walls = [run_case(bundle, payload)["wall_time_s"] for payload in todo[1:]]
    profiler.stop()
    total = time.perf_counter() - began
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(profiler.output_text(unicode=True, color=False))
    print(f"profiled {len(walls)} cases in {total:.2f} s ({total / len(walls):.3f} s per case under the profiler, "
          f"load average {os.getloadavg()[0]:.2f}); written {out}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default=str(ROOT / "ssp" / "ledges.ssp"))
    parser.add_argument("--cases", type=int, default=16)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--stop-time", type=float, help="default: the SSP's DefaultExperiment (full course)")
    parser.add_argument("--repeat", type=int, default=1, help="repeat each configuration; report the best")
    parser.add_argument("--out", default=str(ROOT / "reports" / "benchmarks" / "campaign_throughput.json"))
    parser.add_argument("--profile", metavar="FILE",
                        help="profile --cases cases in this process (the worker's code path) into FILE instead")
    args = parser.parse_args(argv)
    if not Path(args.system).exists():
        print(f"{args.system}: missing; run `make fmus` first", file=sys.stderr)
        return 2
    if args.profile:
        profile_cases(args.system, args.cases, args.stop_time, args.profile)
        return 0
    load_before = os.getloadavg()  # other jobs on the machine disturb the measurement: say how busy it was
    runs, tables = {w: [] for w in args.workers}, []
    with tempfile.TemporaryDirectory(prefix="seavis_campaign_bench_") as scratch:
        for repeat in range(args.repeat):  # interleaved, so a busy spell on the machine hits every configuration
            for workers in args.workers:
                row, frame = measure(args.system, args.cases, workers, args.stop_time, Path(scratch) / str(repeat))
                runs[workers].append(row)
                tables.append(frame)
                print(f"workers={workers}: {row['cases']} cases ({row['completed']} completed) of "
                      f"{row['stop_time_s']:g} s in {row['run_time_s']:.2f} s + {row['setup_time_s']:.2f} s set-up: "
                      f"{row['runs_per_minute']:.1f} runs/min ({row['end_to_end_runs_per_minute']:.1f} end to end), "
                      f"{row['mean_case_wall_time_s']:.2f} s per case", flush=True)
    identical = all(t.equals(tables[0]) for t in tables[1:])
    results = []
    for workers, rows in runs.items():  # best of the repeats: the least disturbed measurement
        best = max(rows, key=lambda r: r["runs_per_minute"])
        results.append({**best, "repeats": len(rows),
                        "median_runs_per_minute": float(statistics.median(r["runs_per_minute"] for r in rows)),
                        "all_runs_per_minute": [r["runs_per_minute"] for r in rows]})
    base = results[0]
    for row in results:
        row["speedup"] = round(row["runs_per_minute"] / base["runs_per_minute"], 2)
        row["median_speedup"] = round(row["median_runs_per_minute"] / base["median_runs_per_minute"], 2)
        row["end_to_end_speedup"] = round(row["end_to_end_runs_per_minute"] / base["end_to_end_runs_per_minute"], 2)
    report = {"benchmark": "campaign_throughput", "system": str(args.system), "command": " ".join(sys.argv),
              "machine": machine(), "results": results, "tables_identical": identical,
              "load_average_1_5_15_min": {"before": [round(x, 2) for x in load_before],
                                          "after": [round(x, 2) for x in os.getloadavg()]},
              "when": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    for row in results[1:]:
        print(f"speed-up {row['workers']} vs {base['workers']} workers: {row['speedup']:.2f}x best of "
              f"{row['repeats']} ({row['median_speedup']:.2f}x median, {row['end_to_end_speedup']:.2f}x end to end)")
    print(f"tables identical across worker counts: {identical}; written {out}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
