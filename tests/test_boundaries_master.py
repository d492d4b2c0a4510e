"""The master's step arithmetic on and either side of its limits (issue 25): a component's decimation (its step
as a whole number of base steps, within WHOLE_STEPS_TOLERANCE), the exact decimal tick times (at most TIME_DECIMALS
decimals) and the rounded ones beyond (orchestrator/algorithm/fixed_step.py)."""

import math

import pytest

from orchestrator.algorithm.fixed_step import decimation_factor
from orchestrator.model.experiment import WHOLE_STEPS_TOLERANCE
from orchestrator.algorithm.reference import decimal_ticks, tick_time
from orchestrator.model.experiment import TIME_DECIMALS
from orchestrator.errors import InputError


def test_a_step_of_one_to_many_base_steps_is_its_whole_number():
    assert decimation_factor(None, 0.005) == 1
    assert decimation_factor(0.005, 0.005) == 1
    assert decimation_factor(0.02, 0.005) == 4
    assert decimation_factor(1.0, 0.005) == 200


@pytest.mark.parametrize("step, suggested", [(0.0025, "0.005"), (0.001, "0.005"), (0.013, "0.015"),
                                             (0.0074, "0.005")])
def test_a_step_that_is_not_a_whole_multiple_is_refused_naming_one(step, suggested):
    with pytest.raises(InputError) as caught:
        decimation_factor(step, 0.005, "f.ssd", "ctrl")
    assert caught.value.lines() == [f"f.ssd: ctrl: step size {step!r} s is not a whole multiple of the base step "
                                    f"0.005 s; use a multiple such as {suggested}"]


def test_the_multiple_tolerance_on_either_side():
    """4 base steps off by half the tolerance is 4; off by twice the tolerance is refused."""
    assert decimation_factor(0.02 * (1 + 0.5 * WHOLE_STEPS_TOLERANCE), 0.005) == 4
    assert decimation_factor(0.02 * (1 - 0.5 * WHOLE_STEPS_TOLERANCE), 0.005) == 4
    with pytest.raises(InputError):
        decimation_factor(0.02 * (1 + 2 * WHOLE_STEPS_TOLERANCE), 0.005)
    with pytest.raises(InputError):
        decimation_factor(0.02 * (1 - 2 * WHOLE_STEPS_TOLERANCE), 0.005)
    # below one base step the tolerance is absolute (max(1, ratio)): half a tolerance under 1 is still 1
    assert decimation_factor(0.005 * (1 - 0.5 * WHOLE_STEPS_TOLERANCE), 0.005) == 1


def test_decimal_ticks_of_times_written_with_up_to_12_decimals():
    assert decimal_ticks(0.0, 0.005) == (0, 5, 1000)
    assert decimal_ticks(1.5, 0.02) == (150, 2, 100)
    assert decimal_ticks(0.0, 1e-12) == (0, 1, 10 ** TIME_DECIMALS)
    assert decimal_ticks(0.123456789012, 0.5) == (123456789012, 500000000000, 10 ** 12)
    assert decimal_ticks(0.0, 1e-13) is None              # 13 decimals: no exact ticks
    assert decimal_ticks(0.1234567890123, 0.5) is None
    assert decimal_ticks(math.inf, 0.005) is None and decimal_ticks(0.0, math.nan) is None


@pytest.mark.parametrize("tick, expected", [(0, 1.5), (1, 1.505), (3, 1.515), (200, 2.5), (10 ** 7, 50001.5)])
def test_tick_times_are_exact_decimals(tick, expected):
    assert tick_time(decimal_ticks(1.5, 0.005), 1.5, 0.005, tick) == expected


def test_without_decimal_ticks_the_time_is_rounded_to_the_tick_resolution():
    h = 1e-13 * 3
    assert tick_time(None, 0.0, h, 7) == round(7 * h, TIME_DECIMALS) == 2e-12
    assert tick_time(None, 0.1, 0.2, 1) == 0.3  # 0.1 + 0.2 = 0.30000000000000004 in floating point


def test_a_step_far_below_the_base_step_is_refused_not_taken_as_zero_steps():
    """1e-12 s over 0.005 s is 2e-10 base steps: within the tolerance of 0, which is not a step count."""
    with pytest.raises(InputError) as caught:
        decimation_factor(1e-12, 0.005, "f.ssd", "ctrl")
    assert caught.value.lines() == ["f.ssd: ctrl: step size 1e-12 s is not a whole multiple of the base step "
                                    "0.005 s; use a multiple such as 0.005"]
