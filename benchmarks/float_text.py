"""CSV text of a results block: csv_text.format_rows (Schubfach, orchestrator/observer/shortest_double.h) against
csv_text.format_rows_reference (PyOS_double_to_string per value, CPython's repr), in the same process.

The block is shaped like the headline run's results: 4,200 rows x 39 columns, a time column of 5 ms steps
and signals of mixed magnitudes (1e-6 to 1e4), most of them 16-17 significant digits. "changing" has every
value differ from the row before, so every value is formatted; "multi-rate" holds a third of the columns for
four rows and two of them constant, as 50 Hz and fixed outputs do, where format_rows reuses a column's text.

    .venv/bin/python benchmarks/float_text.py [--repeats N]
"""

import argparse
import time

import numpy as np

from machine import cpu_model
from orchestrator.observer import csv_text

ROWS, COLUMNS = 4200, 39


def blocks():
    rng = np.random.default_rng(1)
    time_s = np.arange(ROWS) * 0.005
    scale = 10.0 ** rng.uniform(-6, 4, COLUMNS - 1)
    rate = rng.uniform(0.1, 5.0, COLUMNS - 1)
    phase = rng.uniform(0, 2 * np.pi, COLUMNS - 1)
    signals = scale * np.sin(rate * time_s[:, None] + phase) + scale * 0.01 * rng.standard_normal((ROWS, COLUMNS - 1))
    changing = np.ascontiguousarray(np.column_stack([time_s, signals]))
    multi_rate = changing.copy()
    held = slice(1, 1 + COLUMNS // 3)
    multi_rate[:, held] = np.repeat(multi_rate[::4, held], 4, axis=0)[:ROWS]
    multi_rate[:, -2:] = multi_rate[0, -2:]
    return {"changing": changing, "multi-rate": multi_rate}


def best_seconds(function, block, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function(block, ROWS, COLUMNS)
        times.append(time.perf_counter() - start)
    return min(times), float(np.median(times))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    print(f"CPU: {cpu_model()}; block {ROWS} x {COLUMNS}; best (median) of {args.repeats}")
    for name, block in blocks().items():
        new = csv_text.format_rows(block, ROWS, COLUMNS)
        assert new == csv_text.format_rows_reference(block, ROWS, COLUMNS)
        assert new.decode() == "".join(",".join(map(repr, row)) + "\n" for row in block.tolist())
        for label, function in (("PyOS_double_to_string", csv_text.format_rows_reference),
                                ("Schubfach", csv_text.format_rows)):
            best, median = best_seconds(function, block, args.repeats)
            print(f"{name:10s} {label:22s} {best * 1e3:7.2f} ms ({median * 1e3:7.2f})  "
                  f"{best * 1e6 / (ROWS * COLUMNS):6.3f} us/value ({median * 1e6 / (ROWS * COLUMNS):6.3f})  "
                  f"{best * 1e6 / ROWS:6.2f} us/row ({median * 1e6 / ROWS:6.2f})")


if __name__ == "__main__":
    main()
