"""orchestrator.model.experiment: every refusal of a run's time axis with its exact text, and the limits on and
either side (issue 25, survivors of its mutation run)."""

import math
import sys

import pytest

from orchestrator.errors import InputError
from orchestrator.model.experiment import (MAX_BASE_STEPS, WHOLE_STEPS_TOLERANCE, base_steps,
                                           is_whole_number_of_steps, run_times, time_problems)
from orchestrator.model.system import System

ADVANCE = ("does not advance time at t = {at} s (t + h == t in double precision, or below the 1e-12 s resolution "
           "of tick times); give a larger base step or a start time nearer 0")


def problems(start, stop, step, **kwargs):
    return [str(p) for p in time_problems(start, stop, step, "f.ssd", "stopTime", "baseStepSize", **kwargs)]


def refusal(call, *args, **kwargs):
    with pytest.raises(InputError) as caught:
        call(*args, **kwargs)
    return caught.value.lines()


@pytest.mark.parametrize("start, stop, step, chosen, expected", [
    (0.0, math.nan, 0.1, "stop", ["f.ssd: stopTime: stop time nan is not a finite number; give the stop time in "
                                  "seconds"]),
    (0.0, True, 0.1, "stop", ["f.ssd: stopTime: stop time True is not a finite number; give the stop time in "
                              "seconds"]),
    (math.nan, 1.0, 0.1, "stop", []),  # the SSD reader names a bad start time and base step itself
    (0.0, 1.0, 0.0, "stop", []),
    (1.0, 1.0, 0.1, "stop", ["f.ssd: stopTime: stop time 1.0 s is not after the start time 1.0 s; give a stop "
                             "time larger than the start time"]),
    (1.0, 1.0, 0.1, "start", ["f.ssd: stopTime: start time 1.0 s is not before the stop time 1.0 s; give a "
                              "smaller start time, or a --stop-time after it"]),
    (0.0, 1.0, 1e-13, "stop", ["f.ssd: baseStepSize: base step 1e-13 s " + ADVANCE.format(at="1.0")]),
    (1e17, 1e17 + 100, 1.0, "stop", ["f.ssd: baseStepSize: base step 1.0 s " + ADVANCE.format(at="1e+17")]),
    (0.0, 1e5, 1e-6, "stop", ["f.ssd: baseStepSize: 100000 s in steps of 1e-06 s is 1e+11 base steps, more than "
                              "the 1e+08 one run may take; give a larger base step or a shorter run"]),
    (0.0, 1.0, 3.0, "stop", ["f.ssd: baseStepSize: base step 3.0 s is longer than the run from 0.0 s to 1.0 s "
                             "(0.333 base steps); give a base step no longer than the run"]),
    (0.0, 1.05, 0.1, "stop", ["f.ssd: stopTime: stop time 1.05 s is 10.5 base steps of 0.1 s after the start "
                              "time, not a whole number (it is not rounded); give 1 or 1.1"]),
    (0.05, 1.0, 0.1, "start", ["f.ssd: stopTime: start time 0.05 s is 9.5 base steps of 0.1 s before the stop "
                               "time 1.0 s, not a whole number (it is not rounded); give 0 or 0.1"]),
])
def test_each_refusal_of_the_time_axis_with_its_text(start, stop, step, chosen, expected):
    assert problems(start, stop, step, chosen=chosen) == expected


@pytest.mark.parametrize("start, stop, step", [(0.0, 6.0, 0.1), (0.0, 1e-6, 1e-12), (0.0, 1.0, 1.0),
                                               (0.0, float(MAX_BASE_STEPS), 1.0), (-2.0, -1.0, 0.5)])
def test_a_whole_number_of_steps_within_the_limits_is_accepted(start, stop, step):
    assert problems(start, stop, step) == []
    assert base_steps(start, stop, step) == round((stop - start) / step)


def test_one_step_more_than_the_limit_is_refused():
    assert problems(0.0, float(MAX_BASE_STEPS + 1), 1.0) == [
        "f.ssd: baseStepSize: 1e+08 s in steps of 1.0 s is 1e+08 base steps, more than the 1e+08 one run may take; "
        "give a larger base step or a shorter run"]


def test_the_whole_steps_tolerance_is_relative_to_the_number_of_steps():
    assert problems(0.0, 1.0 + 0.1 * 5e-10, 0.1) == []        # 5e-9 steps off of 10: within 1e-9 · 10
    (problem,) = problems(0.0, 1.0 + 0.1 * 5e-8, 0.1)          # 5e-7 steps off: refused
    assert problem.startswith("f.ssd: stopTime: stop time 1.000000005 s is 10 base steps of 0.1 s")


@pytest.mark.parametrize("start, stop, step, expected", [
    (math.inf, 1.0, 0.1, "--stop-time: start time: start time inf is not a finite number; give the start time in "
                         "seconds"),
    (0.0, 1.0, -0.1, "--stop-time: baseStepSize: base step -0.1 is not a positive finite number; give the base "
                     "step in seconds, e.g. 0.005"),
    (0.0, 1.0, math.nan, "--stop-time: baseStepSize: base step nan is not a positive finite number; give the base "
                         "step in seconds, e.g. 0.005"),
])
def test_base_steps_names_a_bad_start_time_and_base_step_itself(start, stop, step, expected):
    assert refusal(base_steps, start, stop, step) == [expected]


@pytest.fixture()
def system():
    return System("s", [], [], base_step=0.1, start_time=0.0, stop_time=1.0)


@pytest.mark.parametrize("given, times", [(dict(), (0.0, 1.0)), (dict(stop_time=2.0), (0.0, 2.0)),
                                          (dict(start_time=0.5), (0.5, 1.0)),
                                          (dict(start_time=0.5, stop_time=2.5), (0.5, 2.5))])
def test_run_times_apply_the_options_given(system, given, times):
    assert run_times(system, **given) == times


@pytest.mark.parametrize("given, expected", [
    (dict(start_time=math.inf), "--start-time: inf: start time inf is not a finite number; give the start time in "
                                "seconds"),
    (dict(start_time=0.05), "--start-time: 0.05: start time 0.05 s is 9.5 base steps of 0.1 s before the stop time "
                            "1.0 s, not a whole number (it is not rounded); give 0 or 0.1"),
    (dict(stop_time=2.05), "--stop-time: 2.05: stop time 2.05 s is 20.5 base steps of 0.1 s after the start time, "
                           "not a whole number (it is not rounded); give 2 or 2.1"),
    (dict(start_time=0.5, stop_time=2.05), "--stop-time: 2.05: stop time 2.05 s is 15.5 base steps of 0.1 s after "
                                           "the start time, not a whole number (it is not rounded); give 2 or 2.1"),
    (dict(start_time=2.0), "--start-time: 2.0: start time 2.0 s is not before the stop time 1.0 s; give a smaller "
                           "start time, or a --stop-time after it"),
])
def test_run_times_name_the_option_given(system, given, expected):
    assert refusal(run_times, system, **given) == [expected]


def test_run_times_name_the_systems_base_step(system):
    (line,) = refusal(run_times, system, stop_time=100.0 * MAX_BASE_STEPS)
    assert line.startswith("--stop-time: baseStepSize of s: 1e+10 s in steps of 0.1 s is 1e+11 base steps")


@pytest.mark.parametrize("start, stop, step, chosen, expected", [
    (0.0, 1e17, 1.0, "stop", "f.ssd: baseStepSize: base step 1.0 s " + ADVANCE.format(at="1e+17")),
    (2.0 ** 53, 2.0 ** 53 + 100, 1.0, "stop", "f.ssd: baseStepSize: base step 1.0 s "
                                               + ADVANCE.format(at="9007199254740992.0")),
    (0.0, 2.0 ** 53, 1.0, "stop", "f.ssd: baseStepSize: base step 1.0 s " + ADVANCE.format(at="9007199254740992.0")),
    (2.0 ** 53, 2.0 ** 53 + 2, 1.0, "stop", "f.ssd: baseStepSize: base step 1.0 s "
                                             + ADVANCE.format(at="9007199254740992.0")),  # the stop time advances
    (0.0, 1e-6, 5e-13, "stop", "f.ssd: baseStepSize: base step 5e-13 s " + ADVANCE.format(at="1e-06")),
    (1.0, 1e5 + 1, 1e-6, "stop", "f.ssd: baseStepSize: 100000 s in steps of 1e-06 s is 1e+11 base steps, more than "
                                 "the 1e+08 one run may take; give a larger base step or a shorter run"),
    (0.0, int(sys.float_info.max), 1e300, "stop", "f.ssd: baseStepSize: 1.79769e+308 s in steps of 1e+300 s is "
                                                  "1.8e+08 base steps, more than the 1e+08 one run may take; give a "
                                                  "larger base step or a shorter run"),
    (0.0, 0.1 * (1 + 1.5e-9), 0.1, "start", "f.ssd: stopTime: start time 0.0 s is 1 base steps of 0.1 s before the "
                                            "stop time 0.10000000014999999 s, not a whole number (it is not "
                                            "rounded); give -0.09999999985 or 1.49999984655e-10"),
    (0.0, 0.1 * (1 + 1.5e-9), 0.1, "stop", "f.ssd: stopTime: stop time 0.10000000014999999 s is 1 base steps of "
                                           "0.1 s after the start time, not a whole number (it is not rounded); "
                                           "give 0.1 or 0.2"),
])
def test_the_edges_of_each_refusal(start, stop, step, chosen, expected):
    """A stop time the step cannot reach though the start can, the tick resolution, the run's length in the
    message, the largest float as a whole number, and 1.5e-9 of one step off (the tolerance is 1e-9 of at least
    one step)."""
    assert problems(start, stop, step, chosen=chosen) == [expected]


def test_the_whole_steps_tolerance_from_the_start_time_is_relative_too():
    assert problems(0.0, 1.0 + 0.1 * 5e-10, 0.1, chosen="start") == []


def test_base_steps_names_the_stop_value_by_default():
    assert refusal(base_steps, 0.0, 1.05, 0.1) == [
        "--stop-time: value: stop time 1.05 s is 10.5 base steps of 0.1 s after the start time, not a whole number "
        "(it is not rounded); give 1 or 1.1"]


def test_run_times_name_the_systems_base_step_for_a_start_time_too(system):
    (line,) = refusal(run_times, system, start_time=-1e8)
    assert line.startswith("--start-time: baseStepSize of s: ")


def test_a_distance_to_a_whole_number_of_steps_equal_to_the_tolerance_is_whole_and_the_float_above_it_is_not():
    # below one step the tolerance is absolute: 1e-9 steps from 0 is exactly on it
    on = WHOLE_STEPS_TOLERANCE
    assert is_whole_number_of_steps(on)
    assert not is_whole_number_of_steps(math.nextafter(on, math.inf))
    assert is_whole_number_of_steps(math.nextafter(on, 0.0))
    assert is_whole_number_of_steps(0.0) and is_whole_number_of_steps(3.0)
    # above one step it is relative: 0.5 steps off 1e9 + 0.5 is within 1e-9 · (1e9 + 0.5) ≈ 1 step
    assert is_whole_number_of_steps(1e9 + 0.5) and not is_whole_number_of_steps(2.5)
