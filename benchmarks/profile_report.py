"""Profile the report step of a results folder: ``write_metrics_and_report`` (metrics.json and report.html).

Usage (the profiles in benchmarks/profiles/report_*.pyinstrument.txt were made so)::

    .venv/bin/python -m pyinstrument -r text -o benchmarks/profiles/report_after.pyinstrument.txt \
        benchmarks/profile_report.py reports/ledges

The folder is copied to a temporary folder first, so the results folder given is left as it is. It prints
the wall time of the step (loading results.csv included) and, separately, of loading results.csv.
"""

import shutil
import sys
import tempfile
import time
from pathlib import Path


def main(folder):
    from orchestrator.results.read import load_series
    from orchestrator.run.runner import write_metrics_and_report

    with tempfile.TemporaryDirectory(prefix="profile_report_") as work:
        copy = Path(work) / Path(folder).name
        shutil.copytree(folder, copy)
        start = time.perf_counter()
        write_metrics_and_report(copy)
        step = time.perf_counter() - start
        start = time.perf_counter()
        load_series(copy / "results.csv")
        load = time.perf_counter() - start
    print(f"write_metrics_and_report({folder}): {step:.3f} s wall; loading results.csv again takes {load:.3f} s "
          f"(imports warm), so the report step after loading takes about {step - load:.3f} s")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "reports/ledges")
