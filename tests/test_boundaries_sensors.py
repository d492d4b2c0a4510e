"""The sensor core's thresholds, on the threshold and either side (issue 25): the flap ADC's code range and its
rounding, the sonar's maximum range, the seed and ADC-bit limits (components/seavis_core/sensors.py).

With ``flap_range = 0.5 rad`` and 10 bits one code is exactly 2**-10 rad, so every code boundary is a float the
ADC computes without rounding; the default ±30° range is checked where the issue found a survivor (30° must
read 30° − 1 LSB: a 10-bit ADC has no code 1024).
"""

import math

import pytest

from seavis_core.errors import ParameterError
from seavis_core.sensors import MAX_SEED, SensorParameters, SensorSuite, validate_seed
from seavis_core.units import DEG

NOISE_FREE = dict(sonar_sigma=0.0, depth_sigma=0.0, z_dot_sigma=0.0, imu_angle_sigma=0.0, imu_rate_sigma=0.0,
                  imu_accel_sigma=0.0, flap_sigma=0.0)
LSB = 2.0 ** -10  # rad, with flap_range = 0.5 rad and 10 bits


def below(x):
    return math.nextafter(x, -math.inf)


def above(x):
    return math.nextafter(x, math.inf)


@pytest.fixture
def exact_adc():
    suite = SensorSuite(SensorParameters(flap_range=0.5, **NOISE_FREE))
    assert suite.lsb == LSB
    return suite


def test_the_default_adc_reads_30_degrees_as_its_top_code(exact_adc):
    suite = SensorSuite(SensorParameters(**NOISE_FREE))
    lsb = suite.lsb
    assert suite.quantise(30.0 * DEG) == 511 * lsb          # code 1023, not 1024: 29.94°, not 30°
    assert suite.quantise(30.0 * DEG) < 30.0 * DEG
    assert suite.quantise(40.0 * DEG) == 511 * lsb
    assert suite.quantise(-30.0 * DEG) == -512 * lsb        # code 0: exactly −30°
    assert suite.quantise(-40.0 * DEG) == -512 * lsb


def test_the_top_code_is_1023_on_and_either_side_of_its_threshold(exact_adc):
    # code 1023 (511 LSB) from 510.5 LSB up; 1024 would start at 511.5 LSB and does not exist
    assert exact_adc.quantise(510.5 * LSB) == 511 * LSB
    assert exact_adc.quantise(below(510.5 * LSB)) == 510 * LSB
    assert exact_adc.quantise(511.5 * LSB) == 511 * LSB
    assert exact_adc.quantise(below(511.5 * LSB)) == 511 * LSB
    assert exact_adc.quantise(above(511.5 * LSB)) == 511 * LSB
    assert exact_adc.quantise(0.5) == 511 * LSB              # the full scale itself
    assert exact_adc.quantise(1e300) == 511 * LSB


def test_the_bottom_code_is_0_on_and_either_side_of_its_threshold(exact_adc):
    assert exact_adc.quantise(-511.5 * LSB) == -511 * LSB   # rounds half up: code 1
    assert exact_adc.quantise(below(-511.5 * LSB)) == -512 * LSB
    assert exact_adc.quantise(-512.5 * LSB) == -512 * LSB   # code 0 exactly (not clipped)
    assert exact_adc.quantise(below(-512.5 * LSB)) == -512 * LSB  # code −1, clipped to 0
    assert exact_adc.quantise(-0.5) == -512 * LSB
    assert exact_adc.quantise(-1e300) == -512 * LSB


@pytest.mark.parametrize("code", [-3, 0, 2, 200])
def test_codes_round_half_up(exact_adc, code):
    edge = (code - 0.5) * LSB  # the lowest angle that reads ``code``
    assert exact_adc.quantise(edge) == code * LSB
    assert exact_adc.quantise(below(edge)) == (code - 1) * LSB
    assert exact_adc.quantise(code * LSB) == code * LSB


def test_just_under_half_a_code_above_zero_rounds_up_within_half_a_code(exact_adc):
    """floor(x + 0.5) with x the float just under 0.5 is 1 (x + 0.5 rounds to 1.0): the reading is one code,
    still within the half code of the angle the module promises. Code 1 is the only one where this happens."""
    angle = below(0.5 * LSB)
    assert exact_adc.quantise(angle) == LSB
    assert abs(exact_adc.quantise(angle) - angle) <= LSB / 2


def test_zero_reads_zero_and_minus_zero_reads_zero(exact_adc):
    assert exact_adc.quantise(0.0) == 0.0
    assert math.copysign(1.0, exact_adc.quantise(-0.0)) == 1.0  # (code − 512)·LSB = +0.0


def test_no_quantisation_with_0_bits():
    suite = SensorSuite(SensorParameters(adc_bits=0, **NOISE_FREE))
    assert suite.quantise(0.123456789) == 0.123456789 and suite.quantise(10.0) == 10.0


# -- the sonar's maximum range ---------------------------------------------------------------------------------

def _range(suite, seabed):
    return suite.measure(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, seabed, 0.0, 0.0, 0.0)[0]


def test_a_ping_at_the_maximum_range_is_lost_one_just_short_of_it_is_not():
    suite = SensorSuite(SensorParameters(**NOISE_FREE))
    assert _range(suite, 12.5) == 12.5
    assert _range(suite, 80.0) == 12.5               # on: lost, the last valid range held
    assert _range(suite, above(80.0)) == 12.5        # beyond: lost
    assert _range(suite, below(80.0)) == below(80.0)  # short of it: valid
    assert _range(suite, 80.0) == below(80.0)        # and now that one is held


def test_before_a_valid_ping_a_lost_one_reads_the_maximum_range():
    suite = SensorSuite(SensorParameters(**NOISE_FREE, sonar_max_range=50.0))
    assert _range(suite, 50.0) == 50.0
    assert _range(suite, -3.0) == -3.0  # below the seabed: reported as is, no lower clip


# -- seeds and ADC bits ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("value, accepted", [
    (0.0, 0), (-0.0, 0), (1.0, 1), (float(MAX_SEED), MAX_SEED), (below(float(MAX_SEED)), MAX_SEED - 1)])
def test_seeds_on_and_inside_the_limits_are_accepted(value, accepted):
    assert validate_seed("seed", value) == accepted


@pytest.mark.parametrize("value", [above(float(MAX_SEED)), -1.0, below(0.0), 0.5, above(1.0), math.inf, math.nan])
def test_seeds_outside_the_limits_are_refused(value):
    with pytest.raises(ParameterError) as caught:
        validate_seed("seed", value)
    assert str(caught.value).endswith(f"must be a whole number in [0, 2**53], got {value!r}")


@pytest.mark.parametrize("bits", [0.0, 1.0, 24.0])
def test_adc_bits_on_the_limits_are_accepted(bits):
    suite = SensorSuite(SensorParameters(adc_bits=bits, **NOISE_FREE))
    assert suite.lsb == (None if bits == 0 else 2.0 * 30.0 * DEG / 2 ** int(bits))


@pytest.mark.parametrize("bits", [below(0.0), -1.0, 25.0, above(24.0), 2.5])
def test_adc_bits_outside_the_limits_are_refused(bits):
    with pytest.raises(ParameterError) as caught:
        SensorSuite(SensorParameters(adc_bits=bits))
    assert caught.value.name == "adc_bits"
    assert str(caught.value).endswith(f"must be a whole number in 0..24, got {bits!r}")
