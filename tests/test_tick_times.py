"""The tick times of the reference loop (orchestrator.algorithm.reference): exact decimals where the start time and
the base step are written with at most 12 decimals, rounded otherwise, with inputs where the two differ
(issue 25, survivors of its mutation run). tests/test_boundaries_master.py holds the common cases."""

import math

import pytest

from orchestrator.algorithm.reference import ReferenceAlgorithm, decimal_ticks, tick_time


def times(start_time, base_step, ticks):
    loop = ReferenceAlgorithm([], [], [], base_step, start_time)
    return [loop.time_at(k) for k in ticks]


@pytest.mark.parametrize("start_time, base_step, tick, exact", [
    (1000000.1, 0.1, 7, 1000000.8),          # t0 + k·h in floats: 1000000.7999999999
    (123456.789, 0.005, 1, 123456.794),      # 123456.79400000001
    (0.1, 0.02, 1000007, 20000.24),          # 20000.239999999998
    (0.0, 0.1, 1000007, 100000.7),           # 100000.70000000001
])
def test_tick_times_are_the_decimal_sums_where_float_arithmetic_misses_them(start_time, base_step, tick, exact):
    assert round(start_time + tick * base_step, 12) != exact
    assert times(start_time, base_step, [0, tick]) == [start_time, exact]


def test_a_start_time_other_than_the_step_starts_the_ticks():
    assert times(0.1, 0.005, [0, 1, 2]) == [0.1, 0.105, 0.11]


def test_times_of_large_whole_numbers_keep_the_decimal_arithmetic():
    assert decimal_ticks(1e22, 1e22) == (10 ** 22, 10 ** 22, 1)
    assert [tick_time(decimal_ticks(1e22, 1e22), 1e22, 1e22, k) for k in (6, 10)] == [7e22, 1.1e23]


@pytest.mark.parametrize("start_time, base_step, ticks", [
    (1e-12, 0.5, (1, 500000000000, 10 ** 12)),   # 12 decimals: the most that stay exact
    (0.1, 0.005, (100, 5, 1000)),
    (5.0, 2.0, (50, 20, 10)),
])
def test_decimal_ticks_of_times_written_with_up_to_12_decimals(start_time, base_step, ticks):
    assert decimal_ticks(start_time, base_step) == ticks


@pytest.mark.parametrize("start_time, base_step", [(1e-13, 0.5), (0.0, 1 / 300), (math.inf, 0.5), (0.0, math.nan),
                                                   (None, 0.5), ("x", 0.5)])
def test_no_decimal_ticks_beyond_12_decimals_or_for_what_is_not_a_finite_number(start_time, base_step):
    assert decimal_ticks(start_time, base_step) is None
