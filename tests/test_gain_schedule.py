"""seavis_core.gain_schedule: gains interpolated in U on their grid, on the grid points, between and beyond them,
the table's refusals and a controller's speed range against the grid, with exact values and texts (issue 25).

The gains are small integers and the speeds halves, so every interpolated value is exact in binary.
"""

import math

import pytest

from seavis_core.controller_parameters import ControllerParameters
from seavis_core.errors import ParameterError
from seavis_core.gain_schedule import GainSchedule, check_speed_range

SPEEDS = [1.0, 2.0, 4.0]
GAINS = [[[0.0, 8.0], [4.0, -4.0]], [[2.0, 4.0], [8.0, 0.0]], [[6.0, 0.0], [16.0, 8.0]]]


def schedule():
    return GainSchedule(SPEEDS, GAINS)


def test_the_table_keeps_its_speeds_gains_shape_and_ends():
    s = schedule()
    assert (s.speeds, s.gains, s.rows, s.columns, s.lowest, s.highest) == (SPEEDS, GAINS, 2, 2, 1.0, 4.0)
    assert s.current == GAINS[0]


@pytest.mark.parametrize("U, expected", [
    (1.0, GAINS[0]), (2.0, GAINS[1]), (4.0, GAINS[2]),
    (1.5, [[1.0, 6.0], [6.0, -2.0]]), (1.25, [[0.5, 7.0], [5.0, -3.0]]), (3.0, [[4.0, 2.0], [12.0, 4.0]]),
    (0.0, GAINS[0]), (-1.0, GAINS[0]), (9.0, GAINS[2]), (math.inf, GAINS[2]),
])
def test_gains_on_between_and_beyond_the_grid_points(U, expected):
    assert schedule().interpolate(U) == expected


def test_the_gains_next_to_a_grid_point_are_between_the_neighbours():
    s = schedule()
    below = s.interpolate(math.nextafter(2.0, -math.inf))
    assert below[0][0] < 2.0 and below[0][1] > 4.0 and below == [[below[0][0], below[0][1]], below[1]]
    above = [list(row) for row in s.interpolate(math.nextafter(2.0, math.inf))]
    assert above[0][0] > 2.0 and above[0][1] < 4.0


def test_interpolation_writes_into_current_and_does_not_touch_the_table():
    s = schedule()
    out = s.interpolate(1.5)
    assert out is s.current
    s.interpolate(4.0)
    assert out == GAINS[2] and s.gains == GAINS
    s.interpolate(0.5)
    assert out == GAINS[0] and s.gains == GAINS


def test_a_one_speed_table_is_constant():
    s = GainSchedule([3.0], [[[1.0, 2.0]]])
    assert s.interpolate(1.0) == s.interpolate(3.0) == s.interpolate(7.0) == [[1.0, 2.0]]


@pytest.mark.parametrize("speeds, gains, message", [
    ([], [], "gain table: need one gain matrix per speed and at least one speed"),
    ([1.0, 2.0], [[[1.0]]], "gain table: need one gain matrix per speed and at least one speed"),
    ([1.0, 1.0], [[[1.0]], [[1.0]]], "gain table: speeds must be strictly increasing"),
    ([2.0, 1.0], [[[1.0]], [[1.0]]], "gain table: speeds must be strictly increasing"),
    ([1.0, 2.0], [[[1.0]], [[1.0], [2.0]]], "gain table: all gain matrices must have the same shape"),
    ([1.0, 2.0], [[[1.0]], [[1.0, 2.0]]], "gain table: all gain matrices must have the same shape"),
])
def test_a_bad_table_is_refused_with_its_reason(speeds, gains, message):
    with pytest.raises(ValueError) as caught:
        GainSchedule(speeds, gains)
    assert str(caught.value) == message


def test_the_operating_range_may_fill_the_grid_exactly():
    check_speed_range(ControllerParameters(enable_speed=1.0, max_speed=4.0), schedule())


@pytest.mark.parametrize("enable, highest, name, message", [
    (math.nextafter(1.0, 0.0), 4.0, "enable_speed",
     f"{math.nextafter(1.0, 0.0)!r} m/s is below the gain table's lowest speed 1.0 m/s"),
    (1.0, math.nextafter(4.0, math.inf), "max_speed",
     f"{math.nextafter(4.0, math.inf)!r} m/s is above the gain table's highest speed 4.0 m/s (grid 1.0..4.0 m/s)"),
    (0.0, 4.0, "enable_speed", "must be a finite number > 0, got 0.0"),
])
def test_an_operating_range_beyond_the_grid_is_refused(enable, highest, name, message):
    with pytest.raises(ParameterError) as caught:
        check_speed_range(ControllerParameters(enable_speed=enable, max_speed=highest), schedule())
    assert caught.value.name == name and str(caught.value) == f"parameter '{name}': {message}"


def test_a_two_speed_table_interpolates_between_its_speeds():
    s = GainSchedule([1.0, 3.0], [[[0.0, 2.0]], [[4.0, 2.0]]])
    assert s.interpolate(2.0) == [[2.0, 2.0]] and s.interpolate(1.5) == [[1.0, 2.0]]
