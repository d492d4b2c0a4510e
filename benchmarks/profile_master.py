"""Profile our master on the 3-Lag chain or the ledges scenario (pyinstrument and cProfile).

Usage::

    .venv/bin/python benchmarks/profile_master.py chain   [--steps 4000] [--observer csv|memory|none]
    .venv/bin/python benchmarks/profile_master.py ledges  [--stop-time 21] [--step-loop native|python]

Writes ``benchmarks/profiles/<name>_<observer>.{pyinstrument,cprofile}.txt``
(the text reports quoted in docs/PERFORMANCE.md) and prints the cProfile top.
"""

import argparse
import cProfile
import io
import pstats
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(ROOT), str(HERE)]


def _execution(name, tmp, stop_time, observer, step_loop=None):
    from orchestrator.run.execution import Execution
    from orchestrator.observer.observers import CsvObserver, MemoryObserver

    if name == "chain":
        import chain

        system = chain.chain_system(chain.build_lag_fmu(tmp), stop_time=stop_time or chain.STOP_TIME)
    else:
        from orchestrator.ssp import read_system

        system = read_system(ROOT / "ssp" / f"{name}.ssp", work_dir=tmp)
        if stop_time:
            system.stop_time = stop_time
    execution = Execution(system, step_loop=step_loop)
    if observer == "csv":
        execution.add_observer(CsvObserver(Path(tmp) / "results.csv"))
    elif observer == "memory":
        execution.add_observer(MemoryObserver())
    return execution


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", help="chain, or an ssp/<name>.ssp scenario such as ledges")
    parser.add_argument("--stop-time", type=float, default=None)
    parser.add_argument("--observer", choices=("csv", "memory", "none"), default="csv")
    parser.add_argument("--tag", default="", help="suffix of the report files, e.g. 'before'")
    parser.add_argument("--step-loop", choices=("native", "python"), default=None,
                        help="the tick loop (default: the C loop where it is built)")
    args = parser.parse_args(argv)
    out = HERE / "profiles"
    out.mkdir(exist_ok=True)
    stem = f"{args.name}_{args.observer}{'_' + args.tag if args.tag else ''}"
    with tempfile.TemporaryDirectory() as tmp:
        _execution(args.name, tmp, args.stop_time, args.observer, args.step_loop).run()  # warm-up
        from pyinstrument import Profiler

        execution = _execution(args.name, tmp, args.stop_time, args.observer, args.step_loop)
        profiler = Profiler(interval=0.0001)
        profiler.start()
        outcome = execution.run()
        profiler.stop()
        text = profiler.output_text(unicode=True, color=False, show_all=False)
        (out / f"{stem}.pyinstrument.txt").write_text(text)
        execution = _execution(args.name, tmp, args.stop_time, args.observer, args.step_loop)
        profile = cProfile.Profile()
        profile.enable()
        outcome = execution.run()
        profile.disable()
        stream = io.StringIO()
        stats = pstats.Stats(profile, stream=stream)
        stats.sort_stats("tottime").print_stats(25)
        (out / f"{stem}.cprofile.txt").write_text(stream.getvalue())
    print(f"{outcome.status}: {outcome.steps} steps, {outcome.wall_time:.3f} s under cProfile")
    print(stream.getvalue()[:6000])


if __name__ == "__main__":
    main()
