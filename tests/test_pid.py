"""Scheduled PID baseline: allocation, flap-angle loop, loop-shaped gains, tuning against the LQR, closed loop."""

import numpy as np
import pytest

from seavis_core.controller_parameters import PIDParameters
from seavis_core.lqr import LQRController
from seavis_core.pid import PIDController
from seavis_core.units import DEG
from seavis_design import closed_loop as cl
from seavis_design import lqr_design as ld
from seavis_design import pid_design as pdz
from seavis_design.pid_tuning import PHYSICAL, SCAN_POINTS

DT = 0.02


@pytest.fixture(scope="module")
def lqr_table():
    return ld.gain_table()


@pytest.fixture(scope="module")
def table(lqr_table):
    return pdz.tune(lqr_table=lqr_table)


def _step(c, t, altitude=1.0, z_dot=0.0, phi=0.0, theta=0.0, p=0.0, q=0.0, U=5.0, ref=1.0, delta=(0.0, 0.0, 0.0)):
    return c.update(t, DT, altitude, z_dot, phi, theta, p, q, U, ref, *delta)


def test_tuning_follows_the_papers_rule_and_is_reproducible(table, lqr_table):
    tuning = table["tuning"]
    assert tuning["lqr_settling_time_s"] == pytest.approx(PHYSICAL.measure(LQRController(lqr_table)).settling_time)
    assert PHYSICAL.measure(PIDController(table)).settling_time == pytest.approx(tuning["pid_settling_time_s"])
    assert pdz.SCALE_BRACKET[0] <= table["altitude_scale"] <= pdz.SCALE_BRACKET[1]
    assert (tuning["step_m"], tuning["band_m"], tuning["speed_m_s"], tuning["tolerance"]) == (0.5, 0.05, 5.0, 0.10)
    miss = abs(tuning["pid_settling_time_s"] - tuning["lqr_settling_time_s"])
    assert tuning["matched"] == (miss <= 0.10 * tuning["lqr_settling_time_s"])
    if not tuning["matched"]:
        # Not reachable inside the loop-shaped margins (docs/CONTROLLERS.md): the PID is the slower one,
        # and the scale kept is the closest of the whole scan; the record says why.
        assert tuning["pid_settling_time_s"] > tuning["lqr_settling_time_s"]
        assert tuning["structure_limited"] and tuning["reason"]
    misses = [abs(settling - tuning["lqr_settling_time_s"]) for _, settling, _ in tuning["scan"]]
    assert miss == pytest.approx(min(misses), abs=1e-6)
    assert len(tuning["scan"]) == SCAN_POINTS
    assert tuning["pid_settling_time_s"] < 3.0  # regression bound
    assert tuning["pitch_within_objective"] == (tuning["max_abs_pitch_rad"] <= 5.0 * DEG)


def test_the_uncapped_scan_continues_above_the_cap(table):
    uncapped = table["tuning"]["uncapped"]
    assert len(uncapped["scan"]) == pdz.UNCAPPED_POINTS
    assert min(scale for scale, *_ in uncapped["scan"]) > pdz.SCALE_BRACKET[1]
    assert set(uncapped) >= {"scale", "pid_settling_time_s", "matched", "max_abs_pitch_rad"}
    best = min([row for row in uncapped["scan"] if row[1] is not None] + [[table["altitude_scale"],
               table["tuning"]["pid_settling_time_s"]]], key=lambda row: abs(row[1] - table["tuning"]["lqr_settling_time_s"]))
    assert uncapped["pid_settling_time_s"] == pytest.approx(best[1], abs=1e-6)


def test_the_ablation_defaults_are_the_tuned_pid_bit_for_bit(table):
    tuned = cl.simulate_ledges(PIDController(table))
    explicit = cl.simulate_ledges(PIDController(table, PIDParameters(demand_limit=True, altitude_scale=0.0)))
    assert np.array_equal(tuned.altitude, explicit.altitude) and np.array_equal(tuned.command, explicit.command)


def test_without_the_demand_limit_the_altitude_demand_is_not_limited(table):
    limited, free = PIDController(table), PIDController(table, PIDParameters(demand_limit=False))
    for c in (limited, free):
        _step(c, 1.0, altitude=0.2)
    assert abs(free.demand[0]) > abs(limited.demand[0])
    assert abs(limited.demand[0]) == pytest.approx(limited.limit_schedule.interpolate(5.0)[0][0])


def test_a_positive_altitude_scale_replaces_the_tuned_one(table):
    tuned = PIDController(table)
    doubled = PIDController(table, PIDParameters(altitude_scale=2.0 * table["altitude_scale"], demand_limit=False))
    plain = PIDController(table, PIDParameters(demand_limit=False))
    for c in (tuned, doubled, plain):
        _step(c, 1.0, altitude=0.99)  # small error: inside the demand limit
    assert doubled.demand[0] == pytest.approx(2.0 * plain.demand[0])
    assert tuned.demand[0] == plain.demand[0]


def test_allocation_roll_antisymmetric_pitch_mostly_tail():
    T = pdz.allocation(5.0)
    roll = T[:, 1]
    assert roll[0] == pytest.approx(-roll[1], rel=0.02) and abs(roll[2]) < 0.01 * abs(roll[0])
    pitch = T[:, 2]
    assert abs(pitch[2]) > abs(pitch[0]) and abs(pitch[2]) > abs(pitch[1])


def test_flap_angle_loop_is_stable_and_well_damped():
    z = pdz.flap_loop_poles()
    assert np.max(np.abs(z)) < 0.7
    s = np.log(z.astype(complex)) / DT
    assert np.min(-s.real / np.abs(s)) > 0.55  # damping ratio


def test_channels_are_loop_shaped_with_margins(table):
    shaping = table["loop_shaping"]
    for name in ("altitude", "roll", "pitch"):
        assert min(shaping[name]["phase_margin"]) >= pdz.PHASE_MARGIN
        assert all(g is None or g >= pdz.GAIN_MARGIN for g in shaping[name]["gain_margin"])
    assert table["D"][-1][0] == 0.0 and table["I"][-1][1:] == [0.0, 0.0]


def test_integrator_resets_on_error_sign_change(table):
    c = PIDController(table)
    for k in range(10):
        _step(c, 2.0 + DT * k, altitude=0.9)                  # e_z = +0.1 m
    assert c.integrals[0] == pytest.approx(10 * 0.1 * DT)
    _step(c, 2.2, altitude=1.05)                               # e_z = -0.05 m: reset, then integrate
    assert c.integrals[0] == pytest.approx(-0.05 * DT)


def test_flap_angle_loop_uses_the_measured_angles(table):
    sensors = PIDParameters(flap_angle_source="sensors")
    a, b = PIDController(table, sensors), PIDController(table, sensors)
    kw = dict(altitude=0.98, theta=0.001, p=0.001)
    ua = list(_step(a, 2.0, **kw))
    ub = list(_step(b, 2.0, delta=(0.001, -0.002, 0.0005), **kw))
    assert a.allocated == pytest.approx(b.allocated)
    k_f = table["flap_loop_gain"]
    assert np.array(ub) - np.array(ua) == pytest.approx(-k_f * np.array([0.001, -0.002, 0.0005]), abs=1e-12)
    assert ua == pytest.approx(list((1 + k_f) * np.array(a.allocated)), abs=1e-12)
    # By default the loop closes on the controller's own servo model (at rest here), not on the inputs.
    assert list(_step(PIDController(table), 2.0, delta=(0.001, -0.002, 0.0005), **kw)) == pytest.approx(ua)


def test_altitude_demand_limit_keeps_the_induced_pitch_and_the_flaps_in_bounds(table):
    for i, U in enumerate(table["speeds"]):
        point = pdz.design_point(U) if U in (0.5, 5.0) else None
        if point is None:
            continue
        assert table["demand_limit"][i] == pytest.approx(point["demand_limit"])
        assert table["demand_limit"][i] * abs(point["pitch_per_demand"]) <= pdz.PITCH_LIMIT * (1 + 1e-9)
        assert table["demand_limit"][i] * np.max(np.abs(point["T"][:, 0])) <= pdz.ALTITUDE_FLAP_SHARE * (1 + 1e-9)


def test_altitude_demand_is_limited_and_outputs_saturate_at_20_degrees(table):
    c = PIDController(table)
    u = _step(c, 2.0, altitude=-50.0)
    assert abs(c.demand[0]) == pytest.approx(table["demand_limit"][-1])
    u = _step(PIDController(table), 2.0, theta=0.5)
    assert max(abs(v) for v in u) == pytest.approx(20 * DEG)


def test_outputs_zero_before_start_time_and_below_enable_speed(table):
    c = PIDController(table)
    assert _step(c, 0.5, altitude=0.0) == [0.0, 0.0, 0.0]
    assert _step(c, 2.0, altitude=0.0, U=0.3) == [0.0, 0.0, 0.0]
    assert c.integrals == [0.0, 0.0, 0.0] and not c.active


def test_ledges_course_stays_bounded_past_the_upward_ledge(table):
    """The whole profile (40 s, to x = 202 m); the previous PID diverged here after ~25 s."""
    r = cl.simulate_ledges(PIDController(table), 40.0)
    e = np.abs(r.altitude_error)
    assert np.max(e[r.window(11.6, 43.1)]) < 0.45                  # slope
    assert np.max(e[r.window(55.0, 69.2)]) < 0.02                  # plateau, settled
    assert np.max(e[r.window(69.2, 110.0)]) < 1.0                  # downward ledge
    assert np.max(e[r.window(150.0, 205.0)]) < 0.02                # final flat, settled
    assert np.max(np.abs(r.theta)) < 5 * DEG and np.max(np.abs(r.phi)) < 2 * DEG


def test_half_metre_step_at_low_speed(table):
    for U in (1.0, 2.0):
        r = cl.simulate(PIDController(table), 25.0, speed=cl.ramp_speed(U),
                        altitude_ref=cl.step_reference(1.0, 5.0, 0.5), sensors=cl.exact_sensors())
        assert cl.settling_time(r.time, r.altitude_error, 0.0, 0.05, 5.0) < 10.0, U
        assert np.max(np.abs(r.theta)) < 5 * DEG, U
