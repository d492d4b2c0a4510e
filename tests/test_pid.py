"""Scheduled PID baseline: allocation, integrator reset, closed loop matched to the LQR."""

import numpy as np
import pytest

from seavis_core import closed_loop as cl
from seavis_core import pid_design as pdz
from seavis_core.pid import PIDController
from seavis_core.units import DEG


@pytest.fixture(scope="module")
def table():
    return pdz.tune()


def test_settling_time_matches_the_lqr(table):
    tuning = table["tuning"]
    assert abs(tuning["pid_settling_time"] - tuning["lqr_settling_time"]) <= pdz.SETTLING_TOLERANCE
    # and it is reproduced by a fresh closed-loop run
    assert pdz.step_settling_time(PIDController(table)) == pytest.approx(tuning["pid_settling_time"])


def test_allocation_roll_antisymmetric_pitch_mostly_tail():
    T = pdz.allocation(5.0)
    roll = T[:, 1]
    assert roll[0] == pytest.approx(-roll[1], rel=0.02) and abs(roll[2]) < 0.01 * abs(roll[0])
    pitch = T[:, 2]
    assert abs(pitch[2]) > abs(pitch[0]) and abs(pitch[2]) > abs(pitch[1])


def test_integrator_resets_on_error_sign_change(table):
    c = PIDController(table)
    for k in range(10):
        c.update(2.0 + 0.02 * k, 0.02, 0.9, 0, 0, 0, 0, 0, 5.0, 1.0)   # e_z = +0.1 m
    assert c.integrals[0] == pytest.approx(10 * 0.1 * 0.02)
    c.update(2.2, 0.02, 1.05, 0, 0, 0, 0, 0, 5.0, 1.0)                 # e_z = -0.05 m: reset, then integrate
    assert c.integrals[0] == pytest.approx(-0.05 * 0.02)


def test_saturation_at_20_degrees(table):
    u = PIDController(table).update(2.0, 0.02, -50.0, 0, 0, 0, 0, 0, 5.0, 1.0)
    assert max(abs(v) for v in u) == pytest.approx(20 * DEG)


def test_closed_loop_within_5_degrees_and_recovers_from_a_seabed_step(table):
    r = cl.simulate(PIDController(table), 60.0, seabed=cl.step_seabed(29.84, 30.0, 0.5))
    t_step = r.time[np.argmax(r.x >= 30.0)]
    assert cl.settling_time(r.time, r.altitude_error, 0.0, 0.05, t_step) < 40.0
    assert np.max(np.abs(r.phi)) < 5 * DEG and np.max(np.abs(r.theta)) < 5 * DEG
