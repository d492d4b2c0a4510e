"""The environment core on its thresholds and with its exact refusal texts (issue 25, its mutation run's survivors).

Each test names the behaviour it protects: the seabed lookup's index arithmetic against a bisection, the ends of
a tow-speed profile and of the ramp, the hold intervals of the disturbance draws to the bit, the disturbance
readings' gains, and the one-line message of every refusal of the parameters and of a seabed file.
"""

import bisect
import math

import numpy as np
import pytest

from seavis_core.environment import (
    DRAW_BLOCK, FINAL_SCRIPT_ACCEL_GAINS, DisturbanceSequence, EnvironmentModel, EnvironmentParameters,
    FlatSeabed, SeabedProfile, make_seabed, parse_altitude_steps, parse_speed_profile, profile_speed,
    read_profile_csv,
)
from seavis_core.errors import ParameterError


def model(**values):
    return EnvironmentModel(EnvironmentParameters(**values))


def refusal(call, *arguments):
    with pytest.raises(ParameterError) as caught:
        call(*arguments)
    return caught.value


def by_bisection(xs, depths, x):
    """The depth a table gives at ``x`` by the textbook lookup (the non-uniform path's arithmetic)."""
    if x <= xs[0]:
        return depths[0]
    if x >= xs[-1]:
        return depths[-1]
    i = bisect.bisect_right(xs, x) - 1
    return depths[i] + (x - xs[i]) * ((depths[i + 1] - depths[i]) / (xs[i + 1] - xs[i]))


def probes(xs):
    """Every grid point and the floats next to it on either side."""
    for x in xs:
        yield math.nextafter(x, -math.inf)
        yield x
        yield math.nextafter(x, math.inf)


# -- seabed ------------------------------------------------------------------------------------------------
def test_the_uniform_lookup_gives_the_bisections_depth_to_the_bit_on_and_beside_every_grid_point():
    # A grid not starting at 0 whose index arithmetic rounds both ways, and depths whose interpolation from
    # the cell before a grid point is not that point's depth: a lookup one cell off is a different number.
    xs = [float(f"{-3.3 + 0.3 * k:.4f}") for k in range(301)]
    depths = [(k % 7) * 0.3 + 1.0 / (k + 1) for k in range(301)]
    seabed = SeabedProfile(xs, depths)
    assert seabed.uniform
    from_the_cell_before = [depths[i - 1] + (xs[i] - xs[i - 1]) * ((depths[i] - depths[i - 1]) / (xs[i] - xs[i - 1]))
                            for i in range(1, 301)]
    assert sum(a != b for a, b in zip(from_the_cell_before, depths[1:])) > 10
    for x in probes(xs):
        assert seabed.depth(x) == by_bisection(xs, depths, x), x


def test_the_lookup_just_below_the_last_x_whose_index_rounds_past_the_last_cell():
    xs = [0.9 * k / 8 for k in range(9)]
    depths = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 3.0]
    seabed = SeabedProfile(xs, depths)
    below = math.nextafter(xs[-1], -math.inf)
    assert int((below - xs[0]) * (1.0 / ((xs[-1] - xs[0]) / 8))) == 8  # one past the last cell (7)
    assert seabed.depth(below) == by_bisection(xs, depths, below)


def test_a_grid_is_uniform_up_to_its_tolerance_inclusive():
    # cell 1e6 m, tolerance 1e-6 of a cell = exactly 1 m: a middle point 1 m off is still uniform.
    assert SeabedProfile([0.0, 1e6 + 1.0, 2e6], [1.0, 2.0, 3.0]).uniform
    assert not SeabedProfile([0.0, 1e6 + 2.0, 2e6], [1.0, 2.0, 3.0]).uniform
    assert SeabedProfile([10.0, 11.0, 12.0], [1.0, 2.0, 3.0]).uniform  # the cell is (x1 - x0)/(n - 1)


def test_a_seabed_says_where_it_came_from():
    assert FlatSeabed(3.0).source == "flat"
    assert make_seabed("flat", 3.0).source == "flat"
    assert SeabedProfile([0.0, 1.0], [1.0, 2.0]).source == "table"
    assert SeabedProfile([0.0, 1.0], [1.0, 2.0], source="mine").source == "mine"


@pytest.mark.parametrize("xs, depths", [([0.0], [1.0]), ([0.0, 1.0, 2.0], [1.0, 2.0]), ([0.0, 1.0], [1.0])])
def test_a_table_of_fewer_than_two_rows_or_unequal_columns_is_refused(xs, depths):
    error = refusal(SeabedProfile, xs, depths, "'t.csv'")
    assert error.name == "profile"
    assert str(error) == "parameter 'profile': 't.csv': needs at least two (x, depth) rows of equal length"


def test_a_table_whose_x_goes_back_names_the_two_positions():
    error = refusal(SeabedProfile, [0.0, 2.0, 1.0], [1.0, 1.0, 1.0])
    assert str(error) == "parameter 'profile': table: x must be strictly increasing, but x = 1.0 follows x = 2.0"


def test_a_csv_file_with_a_byte_order_mark_and_no_header_keeps_its_first_row(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes("0,1\n1,2\n2,4\n".encode("utf-8-sig"))
    seabed = read_profile_csv(path)
    assert (seabed.xs, seabed.depths) == ([0.0, 1.0, 2.0], [1.0, 2.0, 4.0])


@pytest.mark.parametrize("text, message", [
    ("x_m,seabed_depth_m\n0,1\nzero,one\n", "line 3: not two numbers: ['zero', 'one']"),
    ("x_m,seabed_depth_m\nagain,header\n0,1\n1,2\n", "line 2: not two numbers: ['again', 'header']"),
    ("0,1\n1,2,3\n", "line 2: expected 2 columns (x_m, seabed_depth_m), got 3"),
    ("x,d\n0,1\ninf,2\n", "line 3: values must be finite, got ['inf', '2']"),
    ("x,d\n0,1\n1,-inf\n", "line 3: values must be finite, got ['1', '-inf']"),
])
def test_a_bad_csv_row_is_refused_with_its_line_number(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    error = refusal(read_profile_csv, path)
    assert error.name == "profile"
    assert str(error) == f"parameter 'profile': '{path}' {message}"


def test_an_empty_profile_name_is_refused_with_what_to_give():
    error = refusal(make_seabed, "  ", 29.84)
    assert str(error) == "parameter 'profile': is empty: use 'ledges', 'flat' or the path of a CSV file"


def test_the_model_reads_the_ledges_course_it_is_given(tmp_path):
    course = tmp_path / "course.csv"
    course.write_text("x_m,seabed_depth_m\n0,7\n10,9\n")
    env = EnvironmentModel(EnvironmentParameters(profile="ledges"), ledges_csv=course)
    assert (env.seabed.depth(0.0), env.seabed.depth(5.0)) == (7.0, 8.0)


# -- timed values ------------------------------------------------------------------------------------------
def test_empty_entries_anywhere_are_skipped_not_the_end():
    assert parse_altitude_steps("1:2; ;3:4;;") == ([1.0, 3.0], [2.0, 4.0])


def test_an_altitude_step_below_1_m_is_accepted_and_0_m_refused():
    assert parse_altitude_steps("1:0.5") == ([1.0], [0.5])
    assert str(refusal(parse_altitude_steps, "1:0")) == (
        "parameter 'altitude_steps': entry '1:0': the altitude reference must be > 0 m")


@pytest.mark.parametrize("text, reason", [
    ("1:x", "entry '1:x' is not 'time:altitude' (format 't1:value1;t2:value2', s and m)"),
    ("1:inf", "entry '1:inf': time and altitude must be finite"),
    ("nan:1", "entry 'nan:1': time and altitude must be finite"),
    ("2:1;1:1", "entry '1:1': times must be strictly increasing"),
])
def test_a_bad_altitude_step_is_refused_with_its_reason(text, reason):
    error = refusal(parse_altitude_steps, text)
    assert error.name == "altitude_steps"
    assert str(error) == f"parameter 'altitude_steps': {reason}"


def test_a_speed_profile_refusal_names_the_parameter_by_default():
    assert refusal(parse_speed_profile, "-1:0").name == "speed_profile"
    assert parse_speed_profile("0:0") == ([0.0], [0.0])


def test_a_speed_profile_on_each_breakpoint_and_either_side():
    times, speeds = [1.0, 3.0, 7.0], [2.0, 4.0, 0.0]
    assert profile_speed(times, speeds, math.nextafter(1.0, -math.inf)) == 2.0
    assert profile_speed(times, speeds, 1.0) == 2.0
    assert profile_speed(times, speeds, 2.0) == 3.0
    assert profile_speed(times, speeds, 3.0) == 4.0
    assert profile_speed(times, speeds, 5.0) == 2.0
    assert profile_speed(times, speeds, 7.0) == 0.0
    assert profile_speed(times, speeds, 8.0) == 0.0
    assert profile_speed([0.0, 2.0], [0.0, 6.0], 0.5) == 1.5


def test_the_model_follows_its_speed_profile():
    env = model(speed_mode="profile", speed_profile="1:2;3:4")
    assert [env.speed(t) for t in (0.0, 1.0, 2.0, 3.0, 9.0)] == [2.0, 2.0, 3.0, 4.0, 4.0]


# -- tow speed ---------------------------------------------------------------------------------------------
def test_a_ramp_of_0_s_is_still_at_rest_at_t_0():
    env = model(ramp_time=0.0, survey_speed=3.0)
    assert (env.speed(0.0), env.speed(1e-9)) == (0.0, 3.0)


def test_the_ramp_reaches_the_survey_speed_exactly_at_its_end():
    env = model(ramp_time=0.1, survey_speed=3.0)
    assert 3.0 * 0.1 / 0.1 != 3.0  # the ramp's formula would not give it
    assert env.speed(0.1) == 3.0
    assert env.speed(0.05) == 3.0 * 0.05 / 0.1


# -- parameters --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("values, name, reason", [
    (dict(profile=3), "profile", "must be a string, got 3"),
    (dict(disturbance_reading="x"), "disturbance_reading",
     "must be one of 'acceleration', 'final_script', 'force', got 'x'"),
    (dict(disturbance_hold_jitter=-0.5), "disturbance_hold_jitter", "must be a finite number >= 0, got -0.5"),
    (dict(disturbance_hold_jitter=2.0), "disturbance_hold_jitter", "must be < disturbance_hold (2.0 s), got 2.0"),
    (dict(disturbance_x_end=10.0), "disturbance_x_end", "must be >= disturbance_x_start (52.0 m), got 10.0"),
])
def test_a_bad_parameter_is_refused_with_its_name_and_reason(values, name, reason):
    error = refusal(EnvironmentParameters(**values).validate)
    assert error.name == name
    assert str(error) == f"parameter '{name}': {reason}"


def test_a_disturbance_window_of_one_point_is_accepted_and_acts_there():
    env = model(disturbance_x_start=60.0, disturbance_x_end=60.0, disturbance_sigma=1.0, seed=1)
    assert env.disturbance(0.5, 60.0) != (0.0, 0.0, 0.0)
    assert env.disturbance(0.5, math.nextafter(60.0, math.inf)) == (0.0, 0.0, 0.0)


# -- disturbances ------------------------------------------------------------------------------------------
def reference_draws(seed):
    rng = np.random.Generator(np.random.PCG64(seed))
    return rng.standard_normal((DRAW_BLOCK, 3)).tolist(), rng.random(DRAW_BLOCK).tolist()


def test_without_jitter_interval_k_is_k_times_the_hold():
    sequence = DisturbanceSequence(4, 2.0)
    assert sequence.jitter == 0.0
    assert [sequence.bounds(k) for k in (0, 1, 63, 64)] == [(0.0, 2.0), (2.0, 4.0), (126.0, 128.0), (128.0, 130.0)]


def test_jittered_intervals_are_the_hold_plus_the_jitter_of_their_own_uniform_draw():
    normals, uniforms = reference_draws(5)
    expected = [0.0]
    for u in uniforms[:3]:
        expected.append(expected[-1] + 2.0 + 1.0 * (2.0 * u - 1.0))
    sequence = DisturbanceSequence(5, 2.0, 1.0)
    assert [sequence.bounds(k) for k in range(3)] == list(zip(expected, expected[1:]))
    assert sequence.draw(2) == tuple(normals[2])
    env = model(disturbance_hold=2.0, disturbance_hold_jitter=1.0, seed=5)
    assert env.disturbances.jitter == 1.0 and env.disturbances.bounds(0) == (expected[0], expected[1])


def test_a_time_within_the_tolerance_below_a_bound_is_in_the_next_interval():
    sequence = DisturbanceSequence(0, 2.0)
    assert sequence.interval(0.5) == 0  # the cursor is on interval 0
    assert (2.0 - 1e-9) + 1e-9 == 2.0
    assert sequence.interval(2.0 - 1e-9) == 1
    assert sequence.interval(math.nextafter(2.0 - 1.5e-9, -math.inf)) == 0


def test_each_reading_applies_its_own_gains_to_the_same_draws():
    normals, _ = reference_draws(7)
    heave, roll, pitch = normals[0]
    common = dict(disturbance_sigma=1.0, seed=7)
    assert model(disturbance_reading="final_script", **common).disturbance(0.5, 60.0) == tuple(
        g * v for g, v in zip(FINAL_SCRIPT_ACCEL_GAINS, (heave, roll, pitch)))
    P = EnvironmentParameters()
    assert model(**common).disturbance(0.5, 60.0) == (P.disturbance_accel_gain_heave * heave,
                                                      P.disturbance_accel_gain_roll * roll,
                                                      P.disturbance_accel_gain_pitch * pitch)
    assert model(disturbance_reading="force", **common).disturbance(0.5, 60.0) == (2.0 * heave, 15.0 * roll,
                                                                                  5.0 * pitch)


@pytest.mark.parametrize("reading", ["acceleration", "force"])
def test_the_outputs_hold_the_altitude_reference_of_their_time(reading):
    env = model(altitude_steps="2:3.5", disturbance_reading=reading)
    assert env.outputs(1.0, 60.0)[2] == 1.0
    assert env.outputs(2.5, 60.0)[2] == 3.5
