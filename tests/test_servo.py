"""Flap servo core against the hardware data of shared/reference/README.md ("Servo actuators")."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seavis_core.errors import ParameterError
from seavis_core.servo import ServoBank, ServoParameters
from seavis_core.units import DEG

DT = 0.005  # 200 Hz base step


def run(bank, commands, duration, dt=DT):
    """Step ``bank`` with constant ``commands`` for ``duration`` seconds at master times k*dt."""
    steps = round(duration / dt)
    start = 0.0 if bank.time is None else bank.time
    for k in range(steps):
        bank.commands[:] = commands
        bank.step(dt, start + k * dt)
    return bank


# -- the static maps ------------------------------------------------------------------
def test_rate_law_matches_the_reference_numbers():
    bank = ServoBank()
    assert bank.rate(17.0) / DEG == pytest.approx(0.78, abs=0.001)   # 0.135*17 - 1.5147 = 0.7803
    assert bank.rate(100.0) / DEG == pytest.approx(12.0, abs=0.02)   # 13.5 - 1.5147 = 11.9853
    assert bank.rate(-17.0) == -bank.rate(17.0)                      # mirrored for negative duty
    assert bank.rate(-100.0) == -bank.rate(100.0)
    assert bank.rate(0.0) == 0.0
    assert bank.rate(16.9) == 0.0  # below the dead zone: static friction holds the flap


def test_inner_loop_duty_gain_deadband_and_clip():
    bank = ServoBank()
    assert bank.raw_duty(0.0) == 0.0
    assert bank.raw_duty(0.199 * DEG) == 0.0          # errors under 0.2 deg give 0
    assert bank.raw_duty(-0.199 * DEG) == 0.0
    assert bank.raw_duty(0.2 * DEG) == pytest.approx(4.0)
    assert bank.raw_duty(1.0 * DEG) == pytest.approx(20.0)   # 20 %/deg
    assert bank.raw_duty(-2.5 * DEG) == pytest.approx(-50.0)
    assert bank.raw_duty(10.0 * DEG) == 100.0          # clipped to +-100 %
    assert bank.raw_duty(-10.0 * DEG) == -100.0


def test_dead_zone_remap():
    bank = ServoBank()
    assert bank.remap(0.0) == 0.0
    assert bank.remap(4.0) == pytest.approx(17.0)
    assert bank.remap(100.0) == pytest.approx(100.0)
    assert bank.remap(52.0) == pytest.approx(17.0 + 48.0 * 83.0 / 96.0)   # linear [4, 100] -> [17, 100]
    assert bank.remap(-4.0) == pytest.approx(-17.0)
    assert bank.remap(-100.0) == pytest.approx(-100.0)
    # Non-zero duty under 4 % is raised to the bottom of the remapped range.
    assert bank.remap(2.0) == pytest.approx(17.0)
    assert bank.remap(-0.5) == pytest.approx(-17.0)


@given(st.floats(min_value=-100.0, max_value=100.0))
def test_remapped_duty_is_zero_or_at_least_the_dead_zone(duty):
    mapped = ServoBank().remap(duty)
    if duty == 0.0:
        assert mapped == 0.0
    else:
        assert 17.0 - 1e-12 <= abs(mapped) <= 100.0
        assert math.copysign(1.0, mapped) == math.copysign(1.0, duty)


# -- dynamics --------------------------------------------------------------------------
def test_no_motion_for_an_error_under_the_deadband():
    bank = run(ServoBank(), [0.19 * DEG, -0.19 * DEG, 0.1 * DEG], 2.0)
    assert bank.angles == [0.0, 0.0, 0.0]
    assert bank.duties == [0.0, 0.0, 0.0]


def test_full_duty_slews_at_12_deg_per_s():
    bank = run(ServoBank(), [10.0 * DEG, -10.0 * DEG, 0.0], 0.2)
    # Error > 5 deg keeps the duty at 100 %, i.e. 11.9853 deg/s, for the whole 0.2 s.
    assert bank.duties == [100.0, -100.0, 0.0]
    assert bank.angles[0] / DEG == pytest.approx((13.5 - 1.5147) * 0.2, rel=1e-9)
    assert bank.angles[1] / DEG == pytest.approx(-(13.5 - 1.5147) * 0.2, rel=1e-9)
    assert bank.angles[2] == 0.0


def test_slowest_motion_is_0_78_deg_per_s_at_17_percent():
    # Error 0.25 deg -> raw duty 5 % -> remapped 17 + 83/96 % -> just above 0.78 deg/s.
    bank = ServoBank()
    bank.commands[:] = [0.25 * DEG, 0.0, 0.0]
    bank.step(DT, 0.0)
    assert bank.duties[0] == pytest.approx(17.0 + 83.0 / 96.0)
    rate = bank.angles[0] / DT / DEG
    assert rate == pytest.approx(0.135 * (17.0 + 83.0 / 96.0) - 1.5147)
    assert 0.78 < rate < 0.92


def test_duty_is_held_for_four_200hz_steps():
    bank = ServoBank()
    duties, updates = [], []
    t = 0.0
    for k in range(40):
        # A command that changes every step: only every 4th step may change the duty.
        bank.commands[:] = [(1.0 + 0.05 * k) * DEG, 0.0, 0.0]
        bank.step(DT, t)
        t += DT  # accumulated float time, as many masters do
        duties.append(bank.duties[0])
        updates.append(bank.updates)
    assert updates == [k // 4 + 1 for k in range(40)]
    for k in range(40):
        if k % 4:
            assert duties[k] == duties[k - 1], k
        elif k:
            assert duties[k] != duties[k - 1], k


def test_duty_timing_without_master_time_uses_the_internal_clock():
    bank = ServoBank()
    for _ in range(400):
        bank.commands[0] = 3.0 * DEG
        bank.step(DT)
    assert bank.updates == 100
    assert bank.time == pytest.approx(2.0)


@pytest.mark.parametrize("dt", [0.0025, 0.01, 0.02, 0.04, 0.1])
def test_result_does_not_depend_on_the_step_size(dt):
    """Steps that divide or are multiples of the 0.02 s update period give identical trajectories."""
    reference = run(ServoBank(), [7.0 * DEG, -3.0 * DEG, 0.5 * DEG], 1.0, dt=DT)
    other = run(ServoBank(), [7.0 * DEG, -3.0 * DEG, 0.5 * DEG], 1.0, dt=dt)
    assert other.updates == reference.updates == 50
    assert other.angles == pytest.approx(reference.angles, abs=1e-12)
    assert other.duties == pytest.approx(reference.duties, abs=1e-9)


def test_converges_to_a_step_command_and_stops():
    bank = ServoBank()
    history = []
    for k in range(1000):  # 5 s
        bank.commands[:] = [5.0 * DEG, -8.0 * DEG, 2.0 * DEG]
        bank.step(DT, k * DT)
        history.append(bank.angles[0])
    targets = [5.0 * DEG, -8.0 * DEG, 2.0 * DEG]
    for angle, target in zip(bank.angles, targets):
        assert abs(angle - target) < 0.2 * DEG
    assert bank.duties == [0.0, 0.0, 0.0]          # holding: no limit cycle
    # Monotone approach from below (no overshoot for this step).
    assert all(b >= a for a, b in zip(history, history[1:]))
    assert max(history) <= 5.0 * DEG


def test_command_saturation_at_20_deg():
    # Mechanical travel set wider, so that only the command saturation limits the angle.
    bank = run(ServoBank(ServoParameters(travel_limit=25.0 * DEG)), [30.0 * DEG, -45.0 * DEG, 0.0], 6.0)
    assert abs(bank.angles[0] - 20.0 * DEG) < 0.2 * DEG
    assert abs(bank.angles[1] + 20.0 * DEG) < 0.2 * DEG
    assert bank.angles[0] <= 20.0 * DEG


def test_travel_limit_clamps_the_angle():
    bank = ServoBank(ServoParameters(travel_limit=10.0 * DEG))
    peak = 0.0
    for k in range(600):
        bank.commands[:] = [20.0 * DEG, -20.0 * DEG, 0.0]
        bank.step(DT, k * DT)
        peak = max(peak, abs(bank.angles[0]), abs(bank.angles[1]))
    assert peak <= 10.0 * DEG
    assert bank.angles[:2] == [10.0 * DEG, -10.0 * DEG]
    assert bank.duties[:2] == [100.0, -100.0]  # still pushing against the end stop


@settings(max_examples=30, deadline=None)
@given(st.floats(min_value=-25.0, max_value=25.0), st.floats(min_value=-20.0, max_value=20.0))
def test_any_command_settles_within_the_deadband(command_deg, start_deg):
    bank = ServoBank(angle0=start_deg * DEG)
    run(bank, [command_deg * DEG] * 3, 8.0, dt=0.02)
    target = max(-20.0, min(20.0, command_deg)) * DEG
    for angle in bank.angles:
        assert abs(angle - target) < 0.2 * DEG
        assert abs(angle) <= 20.0 * DEG


# -- parameters -------------------------------------------------------------------------
def test_defaults_are_si_conversions_of_the_reference():
    P = ServoParameters()
    assert P.duty_gain * DEG == pytest.approx(20.0)
    assert P.error_deadband / DEG == pytest.approx(0.2)
    assert P.rate_per_duty / DEG == pytest.approx(0.135)
    assert P.rate_offset / DEG == pytest.approx(1.5147)
    assert P.command_limit / DEG == pytest.approx(20.0)
    assert P.travel_limit / DEG == pytest.approx(20.0)
    assert (P.duty_limit, P.remap_duty_min, P.dead_zone_duty, P.duty_update_period) == (100.0, 4.0, 17.0, 0.02)


@pytest.mark.parametrize("name, value, named", [
    ("duty_gain", -1.0, "duty_gain"), ("duty_gain", float("nan"), "duty_gain"),
    ("duty_update_period", 0.0, "duty_update_period"), ("duty_limit", 120.0, "duty_limit"),
    ("remap_duty_min", 100.0, "remap_duty_min"), ("dead_zone_duty", 150.0, "dead_zone_duty"),
    ("error_deadband", -0.01, "error_deadband"), ("travel_limit", 0.0, "travel_limit"),
    ("command_limit", float("inf"), "command_limit"),
    ("rate_offset", 1.0, "rate_per_duty"),  # 1 rad/s offset: no duty could move the flap
])
def test_bad_parameters_are_named(name, value, named):
    with pytest.raises(ParameterError) as info:
        ServoBank(ServoParameters(**{name: value}))
    assert info.value.name == named
    assert f"'{named}'" in str(info.value)
