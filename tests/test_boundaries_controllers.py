"""The controller cores' thresholds, on the threshold and either side (issue 25).

LQR (components/seavis_core/lqr.py): the outer integrator ξ halts while the depth-rate command saturates or
the reference prefilter slews *and* the error pushes further that way, in both directions; the inner
integrator ζ halts under flap saturation with a same-sign error, in both directions; the switch-on time and
speed. PID (pid.py): the integrator reset on a sign change, the altitude demand limit, the flap saturation.

The tables are crafted so that each tested quantity is computed without rounding (gains 0 or 1, U = 5 m/s on
the grid, no seabed feedforward): "either side" is then the next float.
"""

import math

import pytest

from seavis_core.controller_parameters import LQRParameters, PIDParameters
from seavis_core.lqr import LQRController
from seavis_core.pid import PIDController
from seavis_core.units import DEG

DT = 0.02
U = 5.0
LIMIT = 20.0 * DEG


def below(x):
    return math.nextafter(x, -math.inf)


def above(x):
    return math.nextafter(x, math.inf)


def lqr_table(K=(0.0,) * 6, k_p=0.0, k_i=0.0, pitch_rate_limit=1.0):
    """Identical gains for every flap and both speeds, no servo/delay feedback, n_u = 0."""
    rows = [list(K)] * 3
    zero = [[0.0] * 3] * 3
    return {"speeds": [0.5, 5.0], "K": [rows, rows], "K_servo": [zero, zero], "K_delay": [zero, zero],
            "n_u": [[0.0] * 3] * 2, "n_theta": [-0.64, -0.64], "k_p": [k_p, k_p], "k_i": [k_i, k_i],
            "pitch_rate_limit": [pitch_rate_limit] * 2, "pitch_reference_limit": 4.4 * DEG,
            "flap_reference_rate": 1.0, "servo_time_constant": 0.43, "prefilter_bandwidth": 16.0,
            "seabed_filter_time": 1e9}


def lqr(table, **params):
    return LQRController(table, LQRParameters(flap_angle_source="sensors", seabed_feedforward=False, **params))


def step(c, t=2.0, altitude=1.0, z_dot=0.0, phi=0.0, theta=0.0, p=0.0, q=0.0, speed=U, ref=1.0):
    return c.update(t, DT, altitude, z_dot, phi, theta, p, q, speed, ref, 0.0, 0.0, 0.0)


def z_dot_max(table):
    """ż_max as the core computes it: θ_max / |n_θ / U|."""
    return table["pitch_reference_limit"] / abs(table["n_theta"][-1] * (1.0 / U))


# -- LQR: ξ and the depth-rate command's saturation ------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_xi_integrates_with_the_depth_rate_command_on_its_limit_and_halts_beyond(sign):
    """k_p = 0, k_i = 1: ż_c = −ξ exactly. The error (0.1 m) pushes ż_c outwards: sign·action > 0."""
    table = lqr_table(k_i=1.0)
    limit = z_dot_max(table)
    altitude = 1.0 + sign * 0.1  # e = −sign·0.1: action = −k_i e = sign·0.1
    on, beyond, inside = lqr(table), lqr(table), lqr(table)
    on.integral, beyond.integral, inside.integral = -sign * limit, -sign * above(limit), -sign * below(limit)
    for c in (on, beyond, inside):
        step(c, altitude=altitude)
    assert on.z_dot_command == sign * limit and on.integrating
    assert on.integral == -sign * limit + (1.0 - altitude) * DT
    assert beyond.z_dot_command == sign * limit and not beyond.integrating
    assert beyond.integral == -sign * above(limit)  # halted
    assert inside.z_dot_command == sign * below(limit) and inside.integrating


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_xi_integrates_beyond_the_depth_rate_limit_when_the_error_pulls_back(sign):
    table = lqr_table(k_i=1.0)
    c = lqr(table)
    c.integral = -sign * 2.0 * z_dot_max(table)  # ż_c far beyond the limit, on the side of sign
    step(c, altitude=1.0 - sign * 0.1)           # action = −sign·0.1: back inside
    assert c.z_dot_command == sign * z_dot_max(table) and c.integrating
    assert c.integral == -sign * 2.0 * z_dot_max(table) + sign * 0.1 * DT


# -- LQR: ξ and the prefilter's rate limit (the lqr.py:461 'or slewing > 0' survivor) ----------------------------

SLOW = 0.01  # pitch_rate_limit [rad/s]: ż̈_max = 0.01 / 0.128 = 0.078 m/s², the first step slews


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_xi_halts_while_the_reference_slews_the_way_the_error_pushes(sign):
    """ż_c = ±0.1 m/s, well inside ±ż_max (0.6 m/s), but the prefilter's rate 0.512 m/s² is cut to 0.078."""
    table = lqr_table(k_p=1.0, k_i=1.0, pitch_rate_limit=SLOW)
    c = lqr(table)
    step(c, altitude=1.0 + sign * 0.1)  # e = −sign·0.1: ż_c = sign·0.1, action = sign·0.1
    assert c.z_dot_command == pytest.approx(sign * 0.1) and abs(c.z_dot_command) < z_dot_max(table)
    assert c.z_dot_reference_rate == sign * SLOW / abs(-0.64 * (1.0 / U))  # slewing at ±ż̈_max
    assert not c.integrating and c.integral == 0.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_xi_integrates_while_the_reference_slews_against_the_error(sign):
    table = lqr_table(k_p=1.0, k_i=1.0, pitch_rate_limit=SLOW)
    c = lqr(table)
    c.integral = -sign * 0.5           # ż_c = −k_p e − ξ = −sign·0.1 + sign·0.5 = sign·0.4: slews that way
    step(c, altitude=1.0 - sign * 0.1)  # e = sign·0.1: action = −sign·0.1, against the slew
    assert c.z_dot_reference_rate == pytest.approx(sign * SLOW / 0.128)
    assert c.integrating and c.integral == pytest.approx(-sign * 0.5 + sign * 0.1 * DT, abs=1e-15)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_xi_integrates_when_the_reference_does_not_slew(sign):
    table = lqr_table(k_p=1.0, k_i=1.0)  # ż̈_max = 7.8 m/s²: the first step's 0.512 m/s² is not cut
    c = lqr(table)
    step(c, altitude=1.0 + sign * 0.1)
    assert abs(c.z_dot_reference_rate) < 1.0 / 0.128
    assert c.integrating and c.integral == pytest.approx(-sign * 0.1 * DT, abs=1e-15)


def test_a_zero_error_while_slewing_neither_halts_nor_moves_xi():
    table = lqr_table(k_p=1.0, k_i=1.0, pitch_rate_limit=SLOW)
    c = lqr(table)
    c.integral = -0.5  # ż_c = 0.5: slewing up; e = 0: action 0, not > 0
    step(c, altitude=1.0)
    assert c.z_dot_reference_rate > 0 and c.integrating and c.integral == -0.5


# -- LQR: ζ and the flap saturation ---------------------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_zeta_integrates_with_a_command_on_the_flap_limit_and_halts_beyond(sign):
    """K = (1, 0, …): v = −ζ exactly. The depth-rate error −sign·0.2 m/s drives v further out (same sign)."""
    table = lqr_table(K=(1.0, 0, 0, 0, 0, 0))
    z_dot = -sign * 0.2  # ż − ż_r with ż_r = 0: inner push −K_z·(ż − ż_r) = sign·0.2
    on, beyond, inside = lqr(table), lqr(table), lqr(table)
    on.tracking_integral, beyond.tracking_integral, inside.tracking_integral = (
        -sign * LIMIT, -sign * above(LIMIT), -sign * below(LIMIT))
    for c in (on, beyond, inside):
        step(c, z_dot=z_dot)
    assert on.command == [sign * LIMIT] * 3 and on.unsaturated == [sign * LIMIT] * 3 and on.tracking_integrating
    assert on.tracking_integral == -sign * LIMIT + z_dot * DT
    assert beyond.command == [sign * LIMIT] * 3 and beyond.unsaturated == [sign * above(LIMIT)] * 3
    assert not beyond.tracking_integrating and beyond.tracking_integral == -sign * above(LIMIT)
    assert inside.command == [sign * below(LIMIT)] * 3 and inside.tracking_integrating


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_zeta_integrates_under_flap_saturation_when_the_error_pulls_back(sign):
    table = lqr_table(K=(1.0, 0, 0, 0, 0, 0))
    c = lqr(table)
    c.tracking_integral = -sign * 2.0 * LIMIT  # saturated on the side of sign
    step(c, z_dot=sign * 0.2)                   # push −sign·0.2: back inside
    assert c.command == [sign * LIMIT] * 3 and c.tracking_integrating
    assert c.tracking_integral == -sign * 2.0 * LIMIT + sign * 0.2 * DT


# -- switch-on time and speed (LQR and PID share them) ---------------------------------------------------------

def pid_table(P=(1.0, 1.0, 1.0), I=(0.0, 0.0, 0.0), D=(0.0, 0.0, 0.0), demand_limit=0.25):
    identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    return {"speeds": [0.5, 5.0], "T": [identity, identity], "P": [list(P)] * 2, "I": [list(I)] * 2,
            "D": [list(D)] * 2, "demand_limit": [demand_limit] * 2, "altitude_scale": 1.0, "flap_loop_gain": 0.0}


def pid(table, **params):
    return PIDController(table, PIDParameters(flap_angle_source="sensors", **params))


CORES = {"lqr": lambda: lqr(lqr_table(K=(0.0, 1.0, 0, 0, 0, 0))), "pid": lambda: pid(pid_table())}


@pytest.mark.parametrize("core", sorted(CORES))
def test_the_controller_switches_on_at_its_start_time_within_1e_9_s(core):
    start = LQRParameters().start_time - 1e-9  # 1 s, less the tolerance for the master's float times
    early, on = CORES[core](), CORES[core]()
    assert step(early, t=below(start), z_dot=0.1, theta=0.1) == [0.0, 0.0, 0.0] and not early.active
    step(on, t=start, z_dot=0.1, theta=0.1)
    assert on.active and on.command != [0.0, 0.0, 0.0]


@pytest.mark.parametrize("core", sorted(CORES))
def test_the_controller_switches_on_at_its_enable_speed(core):
    enable = LQRParameters().enable_speed  # 0.5 m/s
    slow, on = CORES[core](), CORES[core]()
    assert step(slow, speed=below(enable), z_dot=0.1, theta=0.1) == [0.0, 0.0, 0.0] and not slow.active
    step(on, speed=enable, z_dot=0.1, theta=0.1)
    assert on.active and on.command != [0.0, 0.0, 0.0]


# -- PID: integrator reset, demand limit, flap saturation ------------------------------------------------------

def test_the_pid_integrator_resets_on_a_sign_change_and_only_then():
    c = pid(pid_table(I=(1.0, 1.0, 1.0), demand_limit=1e9))
    step(c, altitude=0.9)                     # e = +0.1
    step(c, t=2.02, altitude=0.8)             # e = +0.2: same sign, no reset
    assert c.integrals[0] == pytest.approx(0.3 * DT)
    before = c.integrals[0]
    step(c, t=2.04, altitude=1.0)             # e = 0: the product is 0, not a sign change: kept
    assert c.integrals[0] == before
    c2 = pid(pid_table(I=(1.0, 1.0, 1.0), demand_limit=1e9))
    step(c2, altitude=0.9)
    step(c2, t=2.02, altitude=1.05)           # e = −0.05: reset, then integrate
    assert c2.integrals[0] == pytest.approx(-0.05 * DT)
    assert c2.demand[0] == pytest.approx(-(1.0 * -0.05 + 1.0 * 0.0))  # the demand used the reset integral


def test_the_pid_roll_and_pitch_integrators_reset_on_their_own_sign_changes():
    c = pid(pid_table(I=(1.0, 1.0, 1.0), demand_limit=1e9))
    step(c, phi=0.1, theta=0.1)
    step(c, t=2.02, phi=-0.1, theta=0.2)
    assert c.integrals[1] == pytest.approx(-0.1 * DT) and c.integrals[2] == pytest.approx(0.3 * DT)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_pid_altitude_demand_is_limited_on_and_beyond_v_max(sign):
    """P = 1, I = D = 0, reference 0: the altitude demand is −e = altitude exactly; v_max = 0.25 m/s²."""
    on, beyond, inside = pid(pid_table()), pid(pid_table()), pid(pid_table())
    step(on, altitude=sign * 0.25, ref=0.0)
    step(beyond, altitude=sign * above(0.25), ref=0.0)
    step(inside, altitude=sign * below(0.25), ref=0.0)
    assert on.demand[0] == sign * 0.25 and on.command[0] == sign * 0.25
    assert beyond.demand[0] == sign * 0.25
    assert inside.demand[0] == sign * below(0.25)


def test_without_the_demand_limit_the_altitude_demand_passes():
    c = pid(pid_table(), demand_limit=False)
    step(c, altitude=0.3, ref=0.0)
    assert c.demand[0] == 0.3


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_pid_flap_command_saturates_on_and_beyond_20_degrees(sign):
    """The roll channel: demand −φ, allocation identity, k_f = 0: u_stbd = −φ exactly."""
    on, beyond, inside = pid(pid_table()), pid(pid_table()), pid(pid_table())
    step(on, phi=-sign * LIMIT)
    step(beyond, phi=-sign * above(LIMIT))
    step(inside, phi=-sign * below(LIMIT))
    assert on.command[1] == sign * LIMIT and on.unsaturated[1] == sign * LIMIT
    assert beyond.command[1] == sign * LIMIT and beyond.unsaturated[1] == sign * above(LIMIT)
    assert inside.command[1] == sign * below(LIMIT)
