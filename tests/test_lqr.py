"""Cascaded LQR: design (lqr_design), run-time core (lqr) and closed loop with the servo model."""

import math

import numpy as np
import pytest

from seavis_core.controller_parameters import LQRParameters
from seavis_core.environment import EnvironmentModel, EnvironmentParameters
from seavis_core.errors import ParameterError
from seavis_core.gain_schedule import GainSchedule
from seavis_core.lqr import LQRController, load_gain_table
from seavis_core.units import DEG
from seavis_design import closed_loop as cl
from seavis_design import lqr_design as ld
from seavis_design.gain_tables import write_table
from seavis_design.linearise import linearise

DT = ld.SAMPLE_TIME


@pytest.fixture(scope="module")
def table():
    return ld.gain_table()


@pytest.fixture(scope="module")
def ledges(table):
    return cl.simulate_ledges(LQRController(table))


def _design_at(table, U):
    """(K 3×12, (N_θ, N_u)) at speed U, interpolated from the table as the run-time core does."""
    s = table["speeds"]
    i = min(max(np.searchsorted(s, U, side="right") - 1, 0), len(s) - 2)
    w = (U - s[i]) / (s[i + 1] - s[i])

    def lerp(key):
        return (1 - w) * np.array(table[key][i], dtype=float) + w * np.array(table[key][i + 1], dtype=float)

    K = np.hstack([lerp("K"), lerp("K_servo"), lerp("K_delay")])
    return K, (float(lerp("n_theta")) / U, lerp("n_u") / U), float(lerp("k_p")), float(lerp("k_i"))


# -- design ------------------------------------------------------------------------------------

def test_paper_weights_are_converted_from_degrees_once():
    Q, R = ld.weights_si()
    assert Q[0, 0] == 500.0 and Q[1, 1] == 30.0
    assert Q[2, 2] == pytest.approx(20.0 / DEG ** 2) and Q[5, 5] == pytest.approx(30.0 / DEG ** 2)
    assert np.diag(R) == pytest.approx(np.array([11.0, 11.0, 19.0]) / DEG ** 2)


def test_servo_time_constant_from_the_servo_data():
    # 20 %/deg x 83/96 x 0.135 deg/s per % = 2.334 1/s
    assert ld.servo_time_constant() == pytest.approx(1.0 / (20 * 83 / 96 * 0.135), rel=1e-9)


def test_design_model_has_the_servo_lag_and_one_step_command_delay():
    Phi, Gamma = ld.design_model(5.0)
    X = Gamma @ np.array([1.0, 0.0, 0.0])            # a command at step k ...
    assert np.all(X[6:9] == 0.0) and X[9] == 1.0       # ... is only the servos' input at k + 1
    X = Phi @ X
    a = DT / ld.servo_time_constant()
    assert X[6] == pytest.approx(a) and X[7] == 0.0    # then the port flap moves by Ts/tau of the error
    assert abs(X[1]) > 0.0                              # and the (ramping) flap already acts on the vehicle


@pytest.mark.parametrize("U", sorted(set(ld.DEFAULT_SPEEDS) | {0.75, 1.25, 2.25, 3.75, 4.75}))
def test_sampled_loop_is_stable_at_every_grid_speed_and_between(table, U):
    K, N, k_p, k_i = _design_at(table, U)
    Phi, Gamma = ld.design_model(U)
    inner = np.linalg.eigvals(Phi - Gamma @ K)
    assert np.max(np.abs(inner)) < 1.0 + 1e-9  # the depth integrator z is marginal without its loop
    whole = ld.closed_loop_poles(U, K, N, k_p, k_i)
    assert np.max(np.abs(whole)) < 1.0


def test_outer_loop_is_loop_shaped_with_margins_below_the_inner_bandwidth(table):
    for i, U in enumerate(table["speeds"]):
        assert table["phase_margin"][i] >= ld.PHASE_MARGIN
        assert table["gain_margin"][i] is None or table["gain_margin"][i] >= ld.GAIN_MARGIN
        assert table["k_i"][i] == pytest.approx(table["k_p"][i] * table["crossover"][i] / ld.INTEGRAL_RATIO)
    for U in (0.5, 2.0, 5.0):
        i = table["speeds"].index(U)
        assert table["crossover"][i] < 0.5 * ld.inner_bandwidth(U)
    assert table["crossover"] == sorted(table["crossover"])  # faster with speed (scheduling)


def test_the_reference_is_the_cheapest_steady_flight(table):
    for U in (0.5, 2.0, 5.0):
        N_theta, N_u = ld.steady_state_map(U)
        A, B = linearise(U)
        x = np.array([0.0, 1.0, 0.0, 0.0, N_theta, 0.0])
        assert (A @ x + B @ N_u)[[1, 3, 5]] == pytest.approx(np.zeros(3), abs=1e-9)  # steady at zdot = 1 m/s
        assert N_u[0] == pytest.approx(N_u[1])                                      # no roll
        # 64 % of the flight path comes from pitch (zdot = -U theta), at every speed
        assert -N_theta * U == pytest.approx(0.642, abs=0.003)
    assert table["n_theta"] == pytest.approx([ld.steady_state_map(U)[0] * U for U in table["speeds"]])


def test_the_literal_continuous_lqr_is_unstable_in_the_50_hz_loop():
    """Evidence for the discrete design: control.lqr(A, B, Q, R) under zero-order hold at 5 m/s."""
    A, B = linearise(5.0)
    Phi, Gamma = ld.discretise(A, B)
    K = ld.paper_continuous_gain(5.0)
    assert np.max(np.abs(np.linalg.eigvals(Phi - Gamma @ K))) > 1.5
    Kd = ld.vehicle_only_discrete_gain(5.0)
    assert np.max(np.abs(np.linalg.eigvals(Phi - Gamma @ Kd))) < 1.0


def test_table_round_trip(tmp_path):
    t = load_gain_table(write_table(tmp_path / "g.json", ld.gain_table()))
    assert t["speeds"] == list(ld.DEFAULT_SPEEDS) and t["Q_deg"] == list(ld.PAPER_Q_DEG)
    assert np.array(t["K"]).shape == (10, 3, 6) and np.array(t["K_servo"]).shape == (10, 3, 3)
    assert np.array(t["K_delay"]).shape == (10, 3, 3) and np.array(t["n_u"]).shape == (10, 3)
    LQRController(t)


# -- run-time core ------------------------------------------------------------------------------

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


def _crafted_table(K=(0.0,) * 6, n_u=0.0, k_p=0.0, k_i=0.0):
    """Identical gains for every flap and both speeds; no servo/delay feedback, no terrain feedforward."""
    rows = [list(K)] * 3
    zero = [[0.0] * 3] * 3
    return {"speeds": [0.5, 5.0], "K": [rows, rows], "K_servo": [zero, zero], "K_delay": [zero, zero],
            "n_u": [[n_u] * 3] * 2, "n_theta": [-0.64, -0.64], "k_p": [k_p, k_p], "k_i": [k_i, k_i],
            "pitch_rate_limit": [1.0, 1.0], "pitch_reference_limit": 4.4 * DEG, "flap_reference_rate": 1.0,
            "servo_time_constant": 0.43, "prefilter_bandwidth": 16.0, "seabed_filter_time": 1e9}


#: Flap angles from the inputs delta_*_meas (Hall sensors) instead of the controller's servo model.
SENSORS = LQRParameters(flap_angle_source="sensors")


class _Spy:
    """A controller wrapper recording the flap angles its servo model predicts at each update."""

    def __init__(self, controller):
        self.controller, self.predicted = controller, []

    def update(self, *arguments):
        self.predicted.append(list(self.controller.flap_model.servos.angles))
        return self.controller.update(*arguments)


def test_the_servo_model_predicts_the_actual_flap_angles_exactly(table):
    """Default flap_angle_source 'model': the prediction equals the servos' deflection at every update."""
    spy = _Spy(LQRController(table))
    r = cl.simulate_ledges(spy, 20.0)
    ticks = np.arange(0, len(r.time), 4)  # 50 Hz updates on the 200 Hz grid
    assert len(spy.predicted) == len(ticks)
    assert np.max(np.abs(r.delta[ticks])) > 1 * DEG  # the flaps really move
    assert np.asarray(spy.predicted) == pytest.approx(r.delta[ticks], abs=1e-12)


def test_unknown_flap_angle_source_fails_by_name(table):
    with pytest.raises(ParameterError, match="flap_angle_source"):
        LQRController(table, LQRParameters(flap_angle_source="hall"))


def _step(c, t, altitude=1.0, z_dot=0.0, phi=0.0, theta=0.0, p=0.0, q=0.0, U=5.0, ref=1.0, delta=(0.0, 0.0, 0.0)):
    return c.update(t, DT, altitude, z_dot, phi, theta, p, q, U, ref, *delta)


def test_on_the_reference_the_output_is_state_and_flap_feedback(table):
    """Altitude on its reference, first active step: ż_r = 0, so u = −K x − K_δ δ_meas (measured flaps)."""
    c = LQRController(table, SENSORS)
    x = dict(z_dot=0.05, phi=0.01, theta=-0.02, p=0.003, q=-0.004)
    delta = (0.01, -0.02, 0.015)
    u = _step(c, 1.0, delta=delta, **x)
    K, Ks = np.array(table["K"][-1]), np.array(table["K_servo"][-1])
    expected = -K @ [0.0, 0.05, 0.01, 0.003, -0.02, -0.004] - Ks @ delta
    assert u == pytest.approx(list(np.clip(expected, -20 * DEG, 20 * DEG)), abs=1e-12)
    # the measured flap angles enter with -K_servo
    c2 = LQRController(table, SENSORS)
    u2 = _step(c2, 1.0, delta=(0.0, 0.0, 0.0), **x)
    # By default the controller feeds back its own servo model (at rest here), not the inputs.
    c3 = LQRController(table)
    assert _step(c3, 1.0, delta=delta, **x) == pytest.approx(u2, abs=1e-15)
    assert np.array(u) - np.array(u2) == pytest.approx(-Ks @ delta, abs=1e-12)


def test_outputs_zero_before_start_time_and_below_enable_speed():
    c = LQRController(_crafted_table(K=(1.0, 0, 0, 0, 0, 0), k_i=1.0))
    assert _step(c, 0.5, altitude=0.0) == [0.0, 0.0, 0.0]
    assert _step(c, 2.0, altitude=0.0, U=0.3) == [0.0, 0.0, 0.0]
    assert c.integral == 0.0 and c.tracking_integral == 0.0 and not c.active
    _step(c, 2.0, altitude=0.9, U=1.0)
    assert c.active and c.integral == pytest.approx(0.1 * DT)


def test_saturation_at_20_degrees():
    c = LQRController(_crafted_table(K=(0.0, 100.0, 0, 0, 0, 0)))
    u = _step(c, 2.0, z_dot=1.0)  # v = -100 rad
    assert u == [-20 * DEG] * 3 and c.unsaturated[0] == pytest.approx(-100.0)


def test_depth_rate_command_is_limited_to_the_pitch_reference_limit(table):
    c = LQRController(table)
    _step(c, 2.0, altitude=0.0)  # 1 m too deep
    z_dot_max = table["pitch_reference_limit"] * 5.0 / abs(table["n_theta"][-1])
    assert c.z_dot_command == pytest.approx(-z_dot_max)
    for k in range(200):
        _step(c, 2.02 + DT * k, altitude=0.0)
    assert c.pitch_reference == pytest.approx(table["pitch_reference_limit"], rel=1e-6)


def test_outer_anti_windup_halts_while_the_depth_rate_command_saturates_and_resumes():
    c = LQRController(_crafted_table(k_p=10.0, k_i=1.0))
    for k in range(5):  # e = +1 m: command -10 m/s, far beyond the limit; the integral pushes the same way
        _step(c, 2.0 + DT * k, altitude=0.0)
        assert not c.integrating and c.integral == 0.0
    _step(c, 2.1, altitude=1.01)  # error changes sign: integration resumes at once
    assert c.integrating and c.integral == pytest.approx(-0.01 * DT)
    c2 = LQRController(_crafted_table(k_p=0.001, k_i=0.001))
    _step(c2, 2.0, altitude=0.99)  # inside the limits: integrates
    assert c2.integrating and c2.integral == pytest.approx(0.01 * DT)


def test_inner_anti_windup_halts_under_flap_saturation_with_same_sign_error_and_resumes():
    c = LQRController(_crafted_table(K=(50.0, 0, 0, 0, 0, 0)))
    c.tracking_integral = 0.1  # 10 cm deeper than the reference trajectory: v = -5 rad, saturated low
    for k in range(5):  # still sinking (ż > ż_r): the integral drives the flaps further down: frozen
        _step(c, 2.0 + DT * k, z_dot=0.2)
        assert c.command[0] == -20 * DEG and not c.tracking_integrating and c.tracking_integral == 0.1
    _step(c, 2.1, z_dot=-0.2)  # rising now: the error changed sign, integration resumes while still saturated
    assert c.command[0] == -20 * DEG and c.tracking_integrating
    assert c.tracking_integral < 0.1
    c2 = LQRController(_crafted_table(K=(0.01, 0, 0, 0, 0, 0)))
    _step(c2, 2.0, z_dot=0.2)  # back inside the limits: integrates whatever the sign
    assert c2.tracking_integrating and c2.tracking_integral == pytest.approx(0.2 * DT, rel=1e-3)


def test_any_step_size_integrates_with_that_step():
    c = LQRController(_crafted_table(k_p=0.001, k_i=0.001))
    c.update(2.0, 0.04, 0.9, 0, 0, 0, 0, 0, 5.0, 1.0, 0, 0, 0)
    assert c.integral == pytest.approx(0.1 * 0.04)


@pytest.mark.parametrize("name, value", [("max_speed", 6.0), ("enable_speed", 0.2)])
def test_speed_range_outside_the_grid_names_the_parameter(table, name, value):
    with pytest.raises(ParameterError, match=name):
        LQRController(table, LQRParameters(**{name: value}))


# -- closed loop ------------------------------------------------------------------------------

def test_ledges_course_segment_errors(ledges):
    """The paper's 21 s course (x = 5 ... 107.5 m), σ = 0 sensors: thresholds a regression would break."""
    r, e = ledges, np.abs(ledges.altitude_error)
    assert r.x[-1] == pytest.approx(107.5, abs=0.2)
    assert np.max(e[r.window(5.0, 11.6)]) < 0.005                 # flat start
    assert np.max(e[r.window(11.6, 43.1)]) < 0.12                 # 3.55° slope (was 0.58 m)
    assert np.max(e[r.window(55.0, 69.2)]) < 0.02                 # plateau, settled: the paper's < 2 cm
    assert np.max(e[r.window(69.2, 80.0)]) < 0.75                 # 1 m downward ledge (was 1.2 m)
    assert np.max(e[r.window(90.0, 107.5)]) < 0.02                # flat after the ledge, settled
    assert np.max(np.abs(r.theta)) < 5 * DEG and np.max(np.abs(r.phi)) < 1 * DEG
    assert np.max(np.abs(r.delta)) < 10 * DEG


def test_half_metre_step_settles_fast_at_every_speed_within_5_degrees(table):
    for U, limit in ((5.0, 1.5), (2.0, 3.5), (1.0, 7.0), (0.5, 20.0)):
        r = cl.simulate(LQRController(table), 5.0 + limit + 5.0, speed=cl.ramp_speed(U),
                        altitude_ref=cl.step_reference(1.0, 5.0, 0.5), sensors=cl.exact_sensors())
        assert cl.settling_time(r.time, r.altitude_error, 0.0, 0.05, 5.0) < limit, U
        assert np.max(np.abs(r.theta)) < 5 * DEG, U


def test_gain_scheduling_run_is_stable(table):
    """Paper Sec. V-D: flat, 0 -> 5 m/s at 5/160 m/s², five +0.5 m altitude steps at U = 1 ... 5 m/s."""
    env = EnvironmentModel(EnvironmentParameters(
        profile="flat", speed_mode="accelerate", acceleration=5.0 / 160.0, altitude_ref_start=1.5,
        altitude_steps="32:2.0;64:2.5;96:3.0;128:3.5;160:4.0"))
    r = cl.simulate(LQRController(table), 190.0, environment=env, sensors=cl.exact_sensors(), altitude0=1.5)
    for t_step in (32.0, 64.0, 96.0, 128.0, 160.0):
        upto = r.time < t_step + 30.0
        assert cl.settling_time(r.time[upto], r.altitude_error[upto], 0.0, 0.05, t_step) < 8.0, t_step
    assert np.max(np.abs(r.altitude_error[r.time > 175.0])) < 0.01
    assert np.max(np.abs(r.theta)) < 5 * DEG and np.max(np.abs(r.phi)) < 1 * DEG
    assert math.isfinite(float(np.max(np.abs(r.command))))


# -- ablations (parameters of the cascaded design; the defaults are the design) ---------------------
def test_the_ablation_defaults_are_the_design_bit_for_bit(table, ledges):
    explicit = cl.simulate_ledges(LQRController(table, LQRParameters(seabed_feedforward=True,
                                                                      flap_angle_feedback=True)))
    assert np.array_equal(explicit.altitude, ledges.altitude) and np.array_equal(explicit.command, ledges.command)


def test_without_seabed_feedforward_the_depth_rate_command_has_no_seabed_term(table, ledges):
    c = LQRController(table, LQRParameters(seabed_feedforward=False))
    r = cl.simulate_ledges(c)
    slope = r.window(15.0, 43.1)
    # The slope rises at 3.55° under 5 m/s: the outer PI alone lags behind it, the feedforward did not.
    worse = np.max(np.abs(r.altitude_error[slope])) - np.max(np.abs(ledges.altitude_error[ledges.window(15.0, 43.1)]))
    assert worse > 0.01


def test_without_flap_angle_feedback_the_flap_angles_are_not_read(table):
    """flap_angle_feedback = false: the previous commands replace the flap angles in the inner LQR."""
    inputs = (1.0, 0.9, 0.02, 0.01, -0.01, 0.002, -0.003, 4.2, 1.0)
    outputs = []
    for delta in ((0.0, 0.0, 0.0), (0.05, -0.02, 0.03)):
        c = LQRController(table, LQRParameters(flap_angle_feedback=False, flap_angle_source="sensors"))
        outputs.append([list(c.update(1.0 + 0.02 * k, 0.02, *inputs[1:], *delta)) for k in range(5)])
    assert outputs[0] == outputs[1]
    with_feedback = LQRController(table, LQRParameters(flap_angle_source="sensors"))
    assert list(with_feedback.update(1.0, 0.02, *inputs[1:], 0.05, -0.02, 0.03)) != outputs[0][0]
