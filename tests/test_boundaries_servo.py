"""The servo core's thresholds, each probed on the threshold and on both sides of it (issue 25).

components/seavis_core/servo.py: the inner loop's error dead band (|e| < 0.2° gives 0 duty, |e| = 0.2° does
not), the duty clip at ±100 %, the dead-zone remap ([4, 100] % onto [17, 100] %), the motor's dead zone
(no motion under 17 %), the command saturation and the travel limit at ±20°. "Either side" is the next
float (math.nextafter), so a ``<`` turned into ``<=`` (or back) changes one of these results.
"""

import math

import pytest

from seavis_core.errors import ParameterError
from seavis_core.servo import TIME_TOLERANCE, ServoBank, ServoParameters
from seavis_core.units import DEG

P = ServoParameters()
DB = P.error_deadband          # 0.2°
GAIN = P.duty_gain             # 20 %/°
LIMIT = P.duty_limit           # 100 %
CLIP_ERROR = LIMIT / GAIN      # 5°: the error at which the raw duty reaches the clip


def below(x):
    return math.nextafter(x, -math.inf)


def above(x):
    return math.nextafter(x, math.inf)


@pytest.fixture
def bank():
    return ServoBank()


# -- the dead band of the inner loop ---------------------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_an_error_on_the_dead_band_moves_the_flap_one_just_inside_does_not(bank, sign):
    assert bank.raw_duty(sign * DB) == sign * GAIN * DB == pytest.approx(sign * 4.0)   # on: 4 % (closed band)
    assert bank.raw_duty(sign * above(DB)) == sign * GAIN * above(DB)                   # outside
    assert bank.raw_duty(sign * below(DB)) == 0.0                                      # inside: no duty
    assert bank.raw_duty(0.0) == 0.0 and bank.raw_duty(-0.0) == 0.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_dead_band_is_the_same_on_both_sides_after_the_remap(bank, sign):
    """On the band edge the applied duty is ±17 %, the motor's slowest motion (0.78 °/s), in either direction."""
    applied = bank.remap(bank.raw_duty(sign * DB))
    assert applied == sign * P.dead_zone_duty
    assert bank.rate(applied) == sign * (P.rate_per_duty * 17.0 - P.rate_offset)
    assert bank.rate(applied) / DEG == pytest.approx(sign * 0.7803)
    assert bank.rate(bank.remap(bank.raw_duty(sign * below(DB)))) == 0.0


# -- the duty clip -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_raw_duty_reaches_the_clip_at_5_degrees_and_stays_there(bank, sign):
    assert bank.raw_duty(sign * CLIP_ERROR) == sign * LIMIT
    assert bank.raw_duty(sign * below(CLIP_ERROR)) == sign * GAIN * below(CLIP_ERROR)
    assert abs(bank.raw_duty(sign * below(CLIP_ERROR))) < LIMIT
    assert bank.raw_duty(sign * above(CLIP_ERROR)) == sign * LIMIT
    assert bank.raw_duty(sign * 1.0) == sign * LIMIT  # 57°: far beyond


# -- the dead-zone remap -----------------------------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_remap_at_its_lower_end_and_either_side(bank, sign):
    low = P.remap_duty_min  # 4 %
    assert bank.remap(sign * low) == sign * P.dead_zone_duty                       # 4 % -> 17 %
    assert bank.remap(sign * below(low)) == sign * P.dead_zone_duty                # raised to 4 % first
    assert bank.remap(sign * 1e-9) == sign * P.dead_zone_duty
    # just above the end, on the line (the next float, 4 + 8.9e-16 %, maps to 17 % in floating point)
    assert bank.remap(sign * (low + 0.01)) == pytest.approx(sign * (17.0 + 0.01 * 83.0 / 96.0), rel=1e-15)
    assert bank.remap(sign * 52.0) == pytest.approx(sign * (17.0 + 48.0 * 83.0 / 96.0))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_remap_at_its_upper_end_and_either_side(bank, sign):
    assert bank.remap(sign * LIMIT) == sign * LIMIT
    assert abs(bank.remap(sign * below(LIMIT))) < LIMIT
    assert bank.remap(sign * above(LIMIT)) == sign * LIMIT   # clipped (raw_duty never gives more than 100 %)
    assert bank.remap(sign * 150.0) == sign * LIMIT


def test_a_zero_duty_stays_zero(bank):
    assert bank.remap(0.0) == 0.0 and bank.remap(-0.0) == 0.0
    assert bank.rate(0.0) == 0.0


# -- the motor's dead zone ---------------------------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_motor_moves_from_17_percent_on(bank, sign):
    zone = P.dead_zone_duty
    assert bank.rate(sign * zone) == sign * (P.rate_per_duty * zone - P.rate_offset)
    assert bank.rate(sign * below(zone)) == 0.0
    assert abs(bank.rate(sign * above(zone))) > abs(bank.rate(sign * zone)) > 0.0
    assert bank.rate(sign * LIMIT) == sign * (P.rate_per_duty * LIMIT - P.rate_offset)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_rate_law_that_would_reverse_gives_no_motion(sign):
    """With an offset of 20 % worth of rate, 17–20 % would give a rate against the duty: it gives none."""
    bank = ServoBank(ServoParameters(rate_offset=P.rate_per_duty * 20.0))
    assert bank.rate(sign * 17.0) == 0.0
    assert bank.rate(sign * 20.0) == 0.0                          # speed exactly 0
    assert bank.rate(sign * 21.0) == pytest.approx(sign * P.rate_per_duty)
    assert math.copysign(1.0, bank.rate(sign * above(20.0))) == sign


# -- command saturation and travel -------------------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_command_saturates_at_20_degrees(bank, sign):
    limit = P.command_limit
    assert bank.saturate_command(sign * limit) == sign * limit
    assert bank.saturate_command(sign * below(limit)) == sign * below(limit)
    assert bank.saturate_command(sign * above(limit)) == sign * limit
    assert bank.saturate_command(sign * 1.0) == sign * limit


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_initial_angle_is_clamped_to_the_travel(sign):
    travel = P.travel_limit
    assert ServoBank(angle0=sign * travel).angles == [sign * travel] * 3
    assert ServoBank(angle0=sign * above(travel)).angles == [sign * travel] * 3
    assert ServoBank(angle0=sign * below(travel)).angles == [sign * below(travel)] * 3


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_flap_driven_into_its_end_stop_stops_exactly_there(sign):
    """Travel 10° with commands up to 20°: the flap runs into the stop and stays exactly on it."""
    travel = 10.0 * DEG
    bank = ServoBank(ServoParameters(travel_limit=travel), angle0=sign * below(travel))
    bank.commands[:] = [sign * 20.0 * DEG] * 3
    for k in range(40):
        bank.step(0.005, k * 0.005)
        assert all(abs(angle) <= travel for angle in bank.angles)
    assert bank.angles == [sign * travel] * 3
    assert bank.duties == [sign * bank.remap(GAIN * (20.0 * DEG - travel))] * 3  # still pushing


# -- the duty-update clock ---------------------------------------------------------------------------------

@pytest.mark.parametrize("fraction, updates", [(0.5, 1), (1.5, 2)])
def test_an_update_instant_within_the_time_tolerance_of_a_step_end_belongs_to_the_next_step(fraction, updates):
    """The second update is at 0.02 s; a first step ending within 2e-8 s after it leaves it to the next step."""
    tolerance = TIME_TOLERANCE * P.duty_update_period
    bank = ServoBank()
    bank.step(P.duty_update_period + fraction * tolerance, 0.0)
    assert bank.updates == updates


# -- parameter limits and what a fresh bank holds (the survivors of the first mutation run, docs/TESTING.md) ------

def _refused(**values):
    with pytest.raises(ParameterError) as caught:
        ServoParameters(**values).validate()
    return caught.value.name, str(caught.value)


def test_a_duty_limit_of_100_percent_is_accepted_one_just_above_is_refused():
    assert ServoParameters(duty_limit=100.0).validate().duty_limit == 100.0
    assert _refused(duty_limit=above(100.0)) == (
        "duty_limit", f"parameter 'duty_limit': a duty cycle cannot exceed 100 %, got {above(100.0)!r}")
    assert _refused(duty_limit=100.5)[0] == "duty_limit"


@pytest.mark.parametrize("name", ["remap_duty_min", "dead_zone_duty"])
def test_the_remap_ends_must_be_below_the_duty_limit(name):
    ServoParameters(**{name: below(80.0)}, duty_limit=80.0).validate()
    assert _refused(**{name: 80.0}, duty_limit=80.0) == (
        name, f"parameter '{name}': must be < duty_limit (80.0 %), got 80.0")


def test_a_rate_law_that_never_moves_the_flap_is_refused_one_that_just_does_is_accepted():
    """rate_per_duty·duty_limit − rate_offset must be > 0: 0.01·100 − 1 = 0 is refused."""
    ServoParameters(rate_per_duty=0.01, rate_offset=below(1.0)).validate()
    assert _refused(rate_per_duty=0.01, rate_offset=1.0) == (
        "rate_per_duty", "parameter 'rate_per_duty': rate_per_duty*duty_limit - rate_offset must be > 0, "
                         "otherwise the flap can never move")


def test_a_fresh_bank_holds_its_flaps_with_zero_duty_and_zero_commands():
    bank = ServoBank()
    assert bank.commands == [0.0] * 3 and bank.duties == [0.0] * 3 and bank.angles == [0.0] * 3
    bank.step(0.005, 0.0)  # no command set: the flaps hold
    assert bank.angles == [0.0] * 3 and bank.duties == [0.0] * 3 and bank.updates == 1


def test_below_1_percent_the_remap_and_the_rate_use_the_duty_s_magnitude():
    """With the remap starting at 0.5 % and the dead zone at 0.5 %, a duty of 0.8 % is on the lines."""
    bank = ServoBank(ServoParameters(remap_duty_min=0.5, dead_zone_duty=0.5, rate_offset=0.0))
    slope = (100.0 - 0.5) / (100.0 - 0.5)
    assert bank.remap(0.8) == pytest.approx(0.5 + 0.3 * slope)
    assert bank.remap(-0.8) == pytest.approx(-(0.5 + 0.3 * slope))
    assert bank.rate(0.8) == pytest.approx(P.rate_per_duty * 0.8)
    assert bank.rate(-0.8) == pytest.approx(-P.rate_per_duty * 0.8)


def test_a_rate_of_exactly_1_rad_per_s_moves_the_flap():
    bank = ServoBank(ServoParameters(rate_per_duty=0.01, rate_offset=0.0, travel_limit=1.0))
    bank.commands[:] = [20.0 * DEG] * 3  # 5 deg or more of error: 100 % duty, 0.01 * 100 = 1.0 rad/s
    bank.step(0.005, 0.0)
    assert bank._rates == [1.0] * 3 and bank.angles == [0.005] * 3


def test_an_update_instant_exactly_the_tolerance_before_a_step_end_belongs_to_the_next_step():
    tolerance = TIME_TOLERANCE * P.duty_update_period
    period = P.duty_update_period
    # the step length whose end less the tolerance is the second update instant (0.02 s) exactly
    dt = next(candidate for candidate in _floats_around(period + tolerance, 8) if candidate - tolerance == period)
    bank = ServoBank()
    bank.step(dt, 0.0)
    assert bank.updates == 1  # the instant 0.02 s is not before end - tolerance: the next step's


def _floats_around(x, count):
    lower, upper, found = x, x, [x]
    for _ in range(count):
        lower, upper = below(lower), above(upper)
        found += [lower, upper]
    return found
