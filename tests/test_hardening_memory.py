"""Issue 13, item 6: the report and metrics of a long run read its results in bounded memory.

A results table longer than :data:`orchestrator.results.read.LAZY_ROWS` rows is
streamed into a column store on disk and read back a column at a time; the
figures of a long run show every k-th row. (The whole-process measurement of
a 1-hour run is in docs/PERFORMANCE.md, ``benchmarks/memory_run.py --cli``.)
"""

import tracemalloc

import numpy as np
import pandas as pd
import pytest

from orchestrator.results import read as results
from orchestrator.observer.observers import csv_header, format_rows
from orchestrator.results.read import ColumnSeries, for_figures, load_series

ROWS, COLUMNS = 30_000, 40


@pytest.fixture(scope="module")
def long_table(tmp_path_factory):
    rng = np.random.default_rng(13)
    data = rng.standard_normal((ROWS, COLUMNS)) * 10.0 ** rng.integers(-300, 300, (ROWS, COLUMNS))
    data[:, 0] = np.arange(ROWS) * 0.005
    data[5, 3], data[7, 4] = -0.0, 5e-324
    path = tmp_path_factory.mktemp("long") / "results.csv"
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(csv_header(["time"] + [f"inst.c,{k}" for k in range(1, COLUMNS)]))
        for first in range(0, ROWS, 1000):
            handle.write(format_rows(data[first:first + 1000]))
    return path, data


@pytest.fixture
def small_limits(monkeypatch):
    monkeypatch.setattr(results, "LAZY_ROWS", 10_000)
    monkeypatch.setattr(results, "CHUNK_ROWS", 1_000)


def test_a_long_table_is_read_column_by_column_bit_for_bit(long_table, small_limits):
    path, data = long_table
    series = load_series(path)
    assert isinstance(series, ColumnSeries) and len(series) == COLUMNS and "inst.c,1" in series
    assert list(series)[0] == "time"
    expected = pd.read_csv(path, dtype=float)
    for index, name in enumerate(series):
        assert series[name].tobytes() == expected[name].to_numpy().tobytes() == data[:, index].tobytes()


def test_reading_a_long_table_holds_a_few_columns_not_the_table(long_table, small_limits):
    path, _ = long_table
    tracemalloc.start()
    try:
        series = load_series(path)
        total = sum(float(np.abs(series[name]).max()) > 0 for name in series for _ in range(2))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert total == 2 * COLUMNS
    table = ROWS * COLUMNS * 8
    assert peak < table / 2, (peak, table)


def test_a_table_with_a_torn_row_is_refused(long_table, small_limits, tmp_path):
    from orchestrator.errors import InputError

    path, _ = long_table
    torn = tmp_path / "results.csv"
    torn.write_bytes(path.read_bytes() + b"1.0,2.0,3.0,4.0,5.0,6.0,7.0,8.0,9.0,10.0," + b"1.0," * 40 + b"\n")
    with pytest.raises(InputError):
        load_series(torn)


def test_figures_of_a_long_run_show_every_kth_row_and_the_last(long_table, small_limits):
    path, data = long_table
    shown = for_figures(load_series(path), max_rows=4_000)
    assert len(shown["time"]) <= 4_001
    assert shown["time"][0] == 0.0 and shown["time"][-1] == data[-1, 0]
    step = round(shown["time"][1] / 0.005)
    assert np.array_equal(shown["inst.c,5"][:-1], data[::step, 5][:len(shown["time"]) - 1])
    short = {"time": np.arange(10.0)}
    assert for_figures(short, max_rows=10) is short  # short runs' reports are unchanged
