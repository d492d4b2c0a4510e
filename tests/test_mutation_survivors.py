"""Tests written for mutants that survived a mutation run (`make mutants`, docs/TESTING.md): each names what it
protects, and the mutant it was written against is in docs/TESTING.md."""

import numpy as np
import pytest
import scipy.linalg

# At module level, not in the tests: a test that ran an FMU in this process can leave an FMU's partial
# seavis_core in sys.modules, and a lazy import then fails (ModuleNotFoundError).
from seavis_core.reference_plant import ReferencePlant, reference_matrices
from seavis_core.sensors import CHANNELS, NOISE_BLOCK, SensorParameters, SensorSuite
from seavis_core.servo import ServoBank
from seavis_core.units import DEG


def test_one_reference_plant_step_is_the_exact_solution_to_rk4_accuracy():
    """x' = A x + B u with u held: one 0.02 s RK4 step is within 1e-7 of expm (its error here is 9e-9; an RK4
    with its last stage at half the step is 5e-4 off, which the first-order check of test_reference_plant.py
    allows)."""
    plant = ReferencePlant()
    plant.state = [0.0, 0.0, 0.05, 0.5, 0.0, -0.3, 0.2]
    plant.set_inputs(3.0, 1.0 * DEG, 2.0 * DEG, -1.0 * DEG)
    A, B = (np.array(m) for m in reference_matrices(3.0))
    x0, u = np.array(plant.state[1:]), np.array([1.0, 2.0, -1.0])
    n = len(x0)
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n], augmented[:n, n] = A, B @ u
    flow = scipy.linalg.expm(augmented * 0.02)
    exact = flow[:n, :n] @ x0 + flow[:n, n]
    plant.step(0.02)
    assert np.max(np.abs(np.array(plant.state[1:]) - exact)) < 1e-7
    assert plant.state[0] == pytest.approx(3.0 * 0.02)


# -- sensors (docs/TESTING.md, sensors survivors) ------------------------------------------------------------------

def test_the_noise_of_sample_k_channel_i_is_element_k_i_of_the_seeded_stream():
    """The module's promise, checked on the draws themselves, sign included: reading = truth + bias + σ·n[k, i]."""

    sigma = 0.25
    suite = SensorSuite(SensorParameters(seed=7, sonar_sigma=sigma, depth_sigma=sigma, z_dot_sigma=sigma,
                                         imu_angle_sigma=sigma, imu_rate_sigma=sigma, imu_accel_sigma=sigma,
                                         flap_sigma=sigma, adc_bits=0.0, sonar_bias=0.5))
    stream = np.random.Generator(np.random.PCG64(7)).standard_normal((2 * NOISE_BLOCK, len(CHANNELS)))
    for k in range(NOISE_BLOCK + 3):  # into the second block
        readings = suite.measure(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0)
        expected = [10.0 + (0.5 + sigma * stream[k, 0])] + [0.0 + (0.0 + sigma * stream[k, i])
                                                             for i in range(1, len(CHANNELS))]
        assert readings == expected, k
        assert suite.samples == k + 1


def test_a_fresh_suite_has_taken_no_sample_and_reads_zero():

    suite = SensorSuite()
    assert suite.samples == 0 and suite.readings == [0.0] * len(CHANNELS)


# -- servo ---------------------------------------------------------------------------------------------------------

def test_a_first_servo_step_shorter_than_the_time_tolerance_moves_nothing():
    """A step of 1e-9 s ends before the first update instant less the tolerance (2e-8 s): no update, no motion,
    whatever the commands (the rates before the first update are zero)."""

    bank = ServoBank()
    bank.commands[:] = [0.3, -0.3, 0.3]
    bank.step(1e-9, 0.0)
    assert bank.updates == 0 and bank.angles == [0.0] * 3 and bank.duties == [0.0] * 3
    bank.step(0.005, 1e-9)  # the next step makes the first update, at t = 0
    assert bank.updates == 1 and all(angle != 0.0 for angle in bank.angles)
