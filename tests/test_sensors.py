"""Sensor suite core: exactness at zero noise, noise statistics, seeding, sonar hold, ADC quantisation."""

import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from seavis_core.errors import ParameterError
from seavis_core.sensors import CHANNELS, NOISE_BLOCK, SensorParameters, SensorSuite
from seavis_core.units import DEG

NOISE_FREE = dict(sonar_sigma=0.0, depth_sigma=0.0, z_dot_sigma=0.0, imu_angle_sigma=0.0, imu_rate_sigma=0.0,
                  imu_accel_sigma=0.0, flap_sigma=0.0)
#: A plausible true state: z, z_dot, phi, theta, p, q, a_z, seabed_depth, delta_port, delta_stbd, delta_tail
TRUTH = (28.84, 0.05, 0.5 * DEG, -1.0 * DEG, 0.2 * DEG, -0.1 * DEG, 0.03, 29.84, 2.0 * DEG, -3.0 * DEG, 1.0 * DEG)


def expected(truth):
    z, z_dot, phi, theta, p, q, a_z, seabed, dp, ds, dt = truth
    return [seabed - z, z, z_dot, phi, theta, p, q, a_z, dp, ds, dt]


def bits(value):
    return struct.pack("<d", value)


def sample(suite, n, truth=TRUTH):
    return [list(suite.measure(*truth)) for _ in range(n)]


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@given(st.tuples(*[finite] * 11))
def test_zero_noise_is_bit_exact(truth):
    suite = SensorSuite(SensorParameters(adc_bits=0, **NOISE_FREE))
    truth = list(truth)
    truth[7] = -0.0 if truth[7] == 0.0 else truth[7]  # signed zeros must survive too
    readings = suite.measure(*truth)
    want = expected(truth)
    if want[0] >= 80.0:
        want[0] = 80.0  # a lost ping before any valid one reports the maximum range
    assert [bits(v) for v in readings] == [bits(v) for v in want]


def test_zero_noise_with_adc_is_exact_except_the_flaps():
    suite = SensorSuite(SensorParameters(**NOISE_FREE))
    readings = suite.measure(*TRUTH)
    assert readings[:8] == expected(TRUTH)[:8]
    for reading, true in zip(readings[8:], TRUTH[8:]):
        assert abs(reading - true) <= suite.lsb / 2


def test_noise_statistics_with_a_seed():
    P = SensorParameters(seed=42, adc_bits=0, sonar_bias=0.02, phi_bias=0.1 * DEG, q_bias=-0.2 * DEG,
                         a_z_bias=0.05)
    suite = SensorSuite(P)
    n = 20000
    rows = sample(suite, n)
    truth = expected(TRUTH)
    sigmas = [P.sonar_sigma, P.depth_sigma, P.z_dot_sigma, P.imu_angle_sigma, P.imu_angle_sigma,
              P.imu_rate_sigma, P.imu_rate_sigma, P.imu_accel_sigma, P.flap_sigma, P.flap_sigma, P.flap_sigma]
    biases = [P.sonar_bias, 0.0, 0.0, P.phi_bias, 0.0, 0.0, P.q_bias, P.a_z_bias, 0.0, 0.0, 0.0]
    for i, name in enumerate(CHANNELS):
        values = [row[i] for row in rows]
        mean = sum(values) / n
        std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
        # 5 standard errors for the mean; the sample std's relative error is 1/sqrt(2n) = 0.5 %.
        assert abs(mean - truth[i] - biases[i]) < 5.0 * sigmas[i] / math.sqrt(n), name
        assert std == pytest.approx(sigmas[i], rel=0.03), name
    # Channels are independent: correlation of roll and pitch noise is small.
    phi = [row[3] for row in rows]
    theta = [row[4] for row in rows]
    mp, mt = sum(phi) / n, sum(theta) / n
    cov = sum((a - mp) * (b - mt) for a, b in zip(phi, theta)) / n
    assert abs(cov) / (P.imu_angle_sigma ** 2) < 5.0 / math.sqrt(n)


def test_default_noise_levels():
    P = SensorParameters()
    assert (P.sonar_sigma, P.depth_sigma, P.z_dot_sigma, P.imu_accel_sigma) == (0.01, 0.005, 0.01, 0.02)
    assert P.imu_angle_sigma / DEG == pytest.approx(0.05)
    assert P.imu_rate_sigma / DEG == pytest.approx(0.1)
    assert P.flap_sigma / DEG == pytest.approx(0.05)
    assert P.flap_range / DEG == pytest.approx(30.0)
    assert (P.adc_bits, P.sonar_max_range, P.seed) == (10.0, 80.0, 0.0)


def test_same_seed_same_sequence_different_seed_different():
    n = 3 * NOISE_BLOCK + 5  # crosses block boundaries
    a = sample(SensorSuite(SensorParameters(seed=7)), n)
    b = sample(SensorSuite(SensorParameters(seed=7)), n)
    c = sample(SensorSuite(SensorParameters(seed=8)), n)
    assert a == b
    assert a != c
    assert sum(x[1] != y[1] for x, y in zip(a, c)) > 0.99 * n


def test_one_channels_noise_does_not_depend_on_another_channels_sigma():
    a = sample(SensorSuite(SensorParameters(seed=3, depth_sigma=0.0)), 50)
    b = sample(SensorSuite(SensorParameters(seed=3, depth_sigma=0.1)), 50)
    assert [row[3] for row in a] == [row[3] for row in b]
    assert [row[1] for row in a] == [TRUTH[0]] * 50
    assert [row[1] for row in a] != [row[1] for row in b]


def test_sonar_holds_the_last_valid_range_on_a_lost_ping():
    suite = SensorSuite(SensorParameters(**NOISE_FREE))
    z, seabed = 20.0, 30.0
    rest = TRUTH[1:7]
    flaps = TRUTH[8:]
    assert suite.measure(z, *rest, seabed, *flaps)[0] == 10.0
    assert suite.measure(z, *rest, seabed + 75.0, *flaps)[0] == 10.0   # 85 m >= 80 m: lost, held
    assert suite.measure(z, *rest, seabed + 70.0, *flaps)[0] == 10.0   # exactly max range: lost, held
    assert suite.measure(z, *rest, seabed + 5.0, *flaps)[0] == 15.0    # valid again
    assert suite.measure(z, *rest, seabed + 90.0, *flaps)[0] == 15.0


def test_sonar_exactly_at_max_range_is_lost():
    suite = SensorSuite(SensorParameters(**NOISE_FREE))
    suite.measure(0.0, *TRUTH[1:7], 12.5, *TRUTH[8:])
    assert suite.measure(0.0, *TRUTH[1:7], 80.0, *TRUTH[8:])[0] == 12.5
    assert suite.measure(0.0, *TRUTH[1:7], 79.999, *TRUTH[8:])[0] == 79.999


def test_sonar_before_any_valid_ping_reports_max_range():
    suite = SensorSuite(SensorParameters(**NOISE_FREE))
    assert suite.measure(0.0, *TRUTH[1:7], 100.0, *TRUTH[8:])[0] == 80.0


def test_noisy_pings_near_max_range_are_lost_not_reported():
    suite = SensorSuite(SensorParameters(seed=1, sonar_sigma=0.5))
    suite.measure(0.0, *TRUTH[1:7], 70.0, *TRUTH[8:])  # a valid ping first
    readings = [suite.measure(0.0, *TRUTH[1:7], 79.9, *TRUTH[8:])[0] for _ in range(2000)]
    assert max(readings) < 80.0
    # Roughly half the pings are lost and repeat the previous reading.
    repeats = sum(a == b for a, b in zip(readings, readings[1:]))
    assert 0.3 * len(readings) < repeats < 0.7 * len(readings)


def test_adc_quantisation_step():
    suite = SensorSuite(SensorParameters(**NOISE_FREE))
    lsb = suite.lsb
    assert lsb == pytest.approx(60.0 * DEG / 1024)
    assert suite.quantise(0.0) == 0.0
    assert suite.quantise(0.49 * lsb) == 0.0
    assert suite.quantise(0.51 * lsb) == lsb
    assert suite.quantise(-0.51 * lsb) == -lsb
    # A slow sweep over +-25 deg: readings on the code grid, steps of exactly one LSB, error <= LSB/2.
    readings = []
    for k in range(-5000, 5001):
        angle = k * 25.0 * DEG / 5000
        reading = suite.quantise(angle)
        assert abs(reading - angle) <= lsb / 2 + 1e-15
        code = reading / lsb
        assert code == pytest.approx(round(code), abs=1e-9)
        readings.append(reading)
    steps = {round((b - a) / lsb, 9) for a, b in zip(readings, readings[1:])}
    assert steps == {0.0, 1.0}
    # Full scale: codes 0 .. 1023 cover [-30 deg, 30 deg - 1 LSB].
    assert suite.quantise(40.0 * DEG) == pytest.approx(30.0 * DEG - lsb)
    assert suite.quantise(-40.0 * DEG) == pytest.approx(-30.0 * DEG)


def test_adc_bits_set_the_resolution():
    coarse = SensorSuite(SensorParameters(adc_bits=8, **NOISE_FREE))
    assert coarse.lsb == pytest.approx(60.0 * DEG / 256)
    assert SensorSuite(SensorParameters(adc_bits=0, **NOISE_FREE)).lsb is None


def test_flap_readings_are_quantised_after_the_noise():
    suite = SensorSuite(SensorParameters(seed=5))
    for row in sample(suite, 200):
        for reading in row[8:]:
            assert reading / suite.lsb == pytest.approx(round(reading / suite.lsb), abs=1e-9)


@pytest.mark.parametrize("name, value", [
    ("seed", -1.0), ("seed", 1.5), ("seed", float("nan")), ("adc_bits", 2.5), ("adc_bits", 40.0),
    ("adc_bits", -1.0), ("sonar_sigma", -0.1), ("imu_rate_sigma", float("inf")), ("sonar_max_range", 0.0),
    ("flap_range", -1.0), ("phi_bias", float("nan")),
])
def test_bad_parameters_are_named(name, value):
    with pytest.raises(ParameterError) as info:
        SensorSuite(SensorParameters(**{name: value}))
    assert info.value.name == name
    assert f"'{name}'" in str(info.value)
