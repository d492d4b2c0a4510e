"""Scheduled LQR: design (lqr_design), run-time core (lqr) and closed loop with the servo model."""

import numpy as np
import pytest

from seavis_core import closed_loop as cl
from seavis_core import lqr_design as ld
from seavis_core.errors import ParameterError
from seavis_core.lqr import GainSchedule, LQRController, LQRParameters
from seavis_core.units import DEG


@pytest.fixture(scope="module")
def table():
    return ld.gain_table()


def test_paper_weights_are_converted_from_degrees_once():
    Q, R = ld.weights_si()
    assert Q[0, 0] == 500.0 and Q[1, 1] == 30.0
    assert Q[2, 2] == pytest.approx(20.0 / DEG ** 2) and Q[5, 5] == pytest.approx(30.0 / DEG ** 2)
    assert np.diag(R) == pytest.approx(np.array([11.0, 11.0, 19.0]) / DEG ** 2)


def test_servo_time_constant_from_the_servo_data():
    # 20 %/deg x 83/96 x 0.135 deg/s per % = 2.334 1/s
    assert ld.servo_time_constant() == pytest.approx(1.0 / (20 * 83 / 96 * 0.135), rel=1e-9)


@pytest.mark.parametrize("U", ld.DEFAULT_SPEEDS)
def test_sampled_closed_loop_is_stable_at_every_grid_speed(table, U):
    i = table["speeds"].index(U)
    gain = np.hstack([table["K"][i], table["K_servo"][i], np.array(table["K_integral"][i])[:, None]])
    z = ld.sampled_loop_poles(U, gain)
    assert np.max(np.abs(z)) < 1.0
    s = np.log(z.astype(complex)) / ld.SAMPLE_TIME  # equivalent continuous poles
    assert np.all(s.real < 0.0)


def test_the_literal_continuous_lqr_is_unstable_in_the_50_hz_loop():
    """Evidence for the discrete design: control.lqr(A, B, Q, R) under zero-order hold at 5 m/s."""
    from seavis_core.linearise import linearise

    A, B = linearise(5.0)
    Phi, Gamma = ld.discretise(A, B)
    K = ld.paper_continuous_gain(5.0)
    assert np.max(np.abs(np.linalg.eigvals(Phi - Gamma @ K))) > 1.5
    Kd = ld.vehicle_only_discrete_gain(5.0)
    assert np.max(np.abs(np.linalg.eigvals(Phi - Gamma @ Kd))) < 1.0


def test_interpolation_is_exact_at_grid_points_and_linear_between():
    speeds = [1.0, 2.0, 4.0]
    gains = [[[1.0, -2.0]], [[3.0, 0.0]], [[7.0, 4.0]]]
    schedule = GainSchedule(speeds, gains)
    for U, g in zip(speeds, gains):
        assert schedule.interpolate(U) == g
    assert schedule.interpolate(1.25)[0] == pytest.approx([1.5, -1.5])
    assert schedule.interpolate(3.0)[0] == pytest.approx([5.0, 2.0])
    assert schedule.interpolate(0.5) == [[1.0, -2.0]]  # clamped below and above
    assert schedule.interpolate(9.0) == [[7.0, 4.0]]


def _flat_table(k_z=0.1, k_i=0.05):
    """A table whose only gains are on the depth error and its integral (identical for every flap)."""
    K = [[k_z, 0, 0, 0, 0, 0]] * 3
    return {"speeds": [0.5, 5.0], "K": [K, K], "K_servo": [[[0.0] * 3] * 3] * 2,
            "K_integral": [[k_i] * 3, [k_i] * 3]}


def test_outputs_are_minus_K_x_on_the_first_active_step(table):
    c = LQRController(table)
    x = dict(altitude=0.8, z_dot=0.05, phi=0.01, theta=-0.02, p=0.003, q=-0.004)
    u = c.update(1.0, 0.02, U=5.0, altitude_ref=1.0, **x)
    K = np.array(table["K"][-1])
    expected = -K @ [1.0 - 0.8, 0.05, 0.01, 0.003, -0.02, -0.004]
    assert u == pytest.approx(list(np.clip(expected, -20 * DEG, 20 * DEG)), abs=1e-12)


def test_outputs_zero_before_start_time_and_below_enable_speed():
    c = LQRController(_flat_table())
    assert c.update(0.5, 0.02, 0.0, 0, 0, 0, 0, 0, 5.0, 1.0) == [0.0, 0.0, 0.0]
    assert c.update(2.0, 0.02, 0.0, 0, 0, 0, 0, 0, 0.3, 1.0) == [0.0, 0.0, 0.0]
    assert c.integral == 0.0 and not c.active
    c.update(2.0, 0.02, 0.9, 0, 0, 0, 0, 0, 1.0, 1.0)
    assert c.active and c.integral == pytest.approx(0.1 * 0.02)


def test_saturation_at_20_degrees():
    c = LQRController(_flat_table(k_z=10.0))
    u = c.update(2.0, 0.02, 0.0, 0, 0, 0, 0, 0, 5.0, 1.0)  # e_z = +1 m -> v = -10 rad
    assert u == [-20 * DEG] * 3 and c.unsaturated[0] == pytest.approx(-10.0)


def test_anti_windup_halts_under_saturation_with_same_sign_error_and_resumes():
    c = LQRController(_flat_table(k_z=10.0, k_i=0.05))
    c.integral = 40.0
    for k in range(5):  # e_z = +1 m: v = -(10 + 2) saturates low and the integral pushes it lower: frozen
        c.update(2.0 + 0.02 * k, 0.02, 0.0, 0, 0, 0, 0, 0, 5.0, 1.0)
        assert c.command[0] == -20 * DEG and not c.integrating and c.integral == 40.0
    # Error changes sign (-0.1 m) while the output is still saturated low (v = -(-1 + 2)): resumes.
    c.update(2.2, 0.02, 1.1, 0, 0, 0, 0, 0, 5.0, 1.0)
    assert c.command[0] == -20 * DEG and c.integrating
    assert c.integral == pytest.approx(40.0 - 0.1 * 0.02)
    # Output back inside the limits, error of the same sign as before: integrates.
    c2 = LQRController(_flat_table(k_z=0.1, k_i=0.05))
    c2.update(2.0, 0.02, 0.9, 0, 0, 0, 0, 0, 5.0, 1.0)
    assert c2.integrating and c2.integral == pytest.approx(0.1 * 0.02)


def test_any_step_size_integrates_with_that_step():
    c = LQRController(_flat_table(k_z=0.1))
    c.update(2.0, 0.04, 0.9, 0, 0, 0, 0, 0, 5.0, 1.0)
    assert c.integral == pytest.approx(0.1 * 0.04)


@pytest.mark.parametrize("name, value", [("max_speed", 6.0), ("enable_speed", 0.2)])
def test_speed_range_outside_the_grid_names_the_parameter(table, name, value):
    with pytest.raises(ParameterError, match=name):
        LQRController(table, LQRParameters(**{name: value}))


def test_table_round_trip(tmp_path):
    from seavis_core.lqr import load_gain_table

    path = ld.write_gain_table(tmp_path / "g.json")
    t = load_gain_table(path)
    assert t["speeds"] == list(ld.DEFAULT_SPEEDS) and t["Q_deg"] == list(ld.PAPER_Q_DEG)
    assert np.array(t["K"]).shape == (10, 3, 6) and np.array(t["K_servo"]).shape == (10, 3, 3)


def test_closed_loop_holds_altitude_on_flat_seabed(table):
    r = cl.simulate(LQRController(table), 40.0, altitude0=1.05)  # starts 5 cm off
    late = r.time > 25.0
    assert np.max(np.abs(r.altitude_error[late])) < 0.03
    assert np.max(np.abs(r.phi)) < 5 * DEG and np.max(np.abs(r.theta)) < 5 * DEG


def test_closed_loop_recovers_from_a_half_metre_seabed_step(table):
    r = cl.simulate(LQRController(table), 45.0, seabed=cl.step_seabed(29.84, 30.0, 0.5))
    t_step = r.time[np.argmax(r.x >= 30.0)]
    assert cl.settling_time(r.time, r.altitude_error, 0.0, 0.05, t_step) < 20.0
    assert np.max(np.abs(r.phi)) < 5 * DEG and np.max(np.abs(r.theta)) < 5 * DEG
