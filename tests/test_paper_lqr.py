"""The paper's LQR as written (LQR FMU, design = "paper"): stable on the reference plant, diverging on ours.

Both facts are measured here, not assumed: the reference plant with the paper's LQR on its own model holds
the vehicle at 1–5 m/s and the ledges plateau within a few centimetres (the published figures come from this
loop, shared/reference/README.md); the same design on the nonlinear plant diverges, because its pitch loop
asks for more than the servos (τ_s = 0.43 s, one-step command delay) can give (docs/CONTROLLERS.md).
"""

import json

import control
import numpy as np
import pytest

from seavis_core.controller_parameters import LQRParameters
from seavis_core.errors import ParameterError
from seavis_core.lqr_designs import lqr_controller
from seavis_core.paper_lqr import PaperLQRController
from seavis_core.reference_plant import reference_matrices
from seavis_core.units import DEG
from seavis_design import closed_loop as cl
from seavis_design.gain_tables import write_design
from seavis_design.linearise import linearise
from seavis_design.lqr_design import DEFAULT_SPEEDS, design_model
from seavis_design.paper_lqr_design import design_matrices, paper_gain, paper_gain_table

SPEEDS = (1.0, 2.0, 3.0, 4.0, 5.0)


@pytest.fixture(scope="module")
def table():
    return paper_gain_table()


def paper(table, model):
    return PaperLQRController(table, LQRParameters(design="paper", design_model=model))


def sampled_spectral_radius(U, design, plant):
    """Largest |z| of the linear sampled loop: plant + servo lag + one-step command delay, u = −K x (deg units)."""
    K, _ = paper_gain(U, design)
    Phi, Gamma = design_model(U, matrices=design_matrices(U, plant))
    K_a = np.zeros((3, 12))
    K_a[:, :6] = K
    return float(np.max(np.abs(np.linalg.eigvals(Phi - Gamma @ K_a))))


# -- the design ------------------------------------------------------------------------
def test_the_gains_are_the_continuous_lqr_with_the_printed_weights(table):
    assert table["speeds"] == list(DEFAULT_SPEEDS)
    assert table["Q_deg"] == [500.0, 30.0, 20.0, 10.0, 50.0, 30.0] and table["R_deg"] == [11.0, 11.0, 19.0]
    for i, U in enumerate(table["speeds"]):
        A, B = reference_matrices(U)
        K, _, _ = control.lqr(np.array(A), np.array(B), np.diag(table["Q_deg"]), np.diag(table["R_deg"]))
        np.testing.assert_allclose(table["designs"]["reference"]["K"][i], K, rtol=1e-9, atol=1e-12)


def test_the_physical_design_model_is_our_linearisation_in_the_papers_units():
    A, B = design_matrices(5.0, "physical")
    A_si, B_si = linearise(5.0)
    # h = −z: the heave-from-pitch coefficient flips sign and gains the degree factor; the flaps' too.
    assert A[1, 4] == pytest.approx(-A_si[1, 4] * DEG)
    assert A[1, 1] == pytest.approx(A_si[1, 1]) and A[5, 4] == pytest.approx(A_si[5, 4])
    assert B[1, 0] == pytest.approx(-B_si[1, 0] * DEG) and B[5, 2] == pytest.approx(B_si[5, 2])
    assert B[3, 0] == pytest.approx(B_si[3, 0])


def test_the_control_law_is_minus_k_times_the_error_in_degrees_clamped(table):
    c = paper(table, "reference")
    K = np.array(table["designs"]["reference"]["K"][-1])
    u = c.update(2.0, 0.02, 1.2, 0.05, 1.0 * DEG, 0.5 * DEG, 2.0 * DEG, -1.0 * DEG, 5.0, 1.0)
    x = np.array([0.2, -0.05, 1.0, 2.0, 0.5, -1.0])
    np.testing.assert_allclose(u, -K @ x * DEG, rtol=1e-12)
    big = c.update(2.02, 0.02, 30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 1.0)
    assert max(abs(v) for v in big) == pytest.approx(20.0 * DEG)
    assert c.update(0.5, 0.02, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 1.0) == [0.0, 0.0, 0.0]  # before start_time


def test_cascaded_with_the_reference_model_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError) as info:
        LQRParameters(design="cascaded", design_model="reference").validate()
    assert info.value.name == "design_model"
    with pytest.raises(ParameterError) as info:
        LQRParameters(design="papers").validate()
    assert info.value.name == "design"


# -- the reference plant: stable, holds the plateau -----------------------------------------
@pytest.mark.parametrize("U", SPEEDS)
def test_on_the_reference_plant_the_sampled_loop_with_the_servo_lag_is_stable(U):
    assert sampled_spectral_radius(U, "reference", "reference") < 0.998


@pytest.mark.parametrize("U", SPEEDS)
def test_on_the_reference_plant_with_the_servo_model_the_vehicle_is_held(table, U):
    """A 0.5 m altitude step at 5 s: 30 s later the error stays within 10 cm and the pitch within 1°.

    Not within the 5 cm band everywhere: the servos' 0.2° dead band and 0.78 °/s minimum rate leave a limit
    cycle of about ±6 cm at 5 m/s around the lightly damped 0.9 Hz mode of this loop.
    """
    r = cl.simulate(paper(table, "reference"), 35.0, speed=cl.ramp_speed(U),
                    altitude_ref=cl.step_reference(1.0, 5.0, 0.5), plant="reference", sensors=cl.exact_sensors())
    late = r.time > 25.0
    assert np.max(np.abs(r.altitude_error[late])) < 0.10
    assert np.max(np.abs(r.theta)) < 1.0 * DEG


def test_on_the_reference_plant_the_ledges_plateau_is_held_within_a_few_centimetres(table):
    r = cl.simulate_ledges(paper(table, "reference"), plant="reference")
    plateau = r.window(50.0, 69.4)  # after the slope's transient, before the ledge
    assert np.max(np.abs(r.altitude_error[plateau])) < 0.05
    assert np.max(np.abs(r.theta)) < 1.0 * DEG


# -- the nonlinear plant: the paper's LQR diverges (a documented fact) ---------------------------
@pytest.mark.parametrize("U", (2.0, 3.0, 4.0, 5.0))
def test_on_the_physical_model_the_sampled_loop_is_unstable(U):
    """Designed on our linearisation as the paper designs (no servo, continuous), it is unstable from 2 m/s."""
    assert sampled_spectral_radius(U, "physical", "physical") > 1.02


@pytest.mark.parametrize("design", ["physical", "reference"])
def test_on_the_nonlinear_plant_the_papers_lqr_diverges(table, design):
    r = cl.simulate(paper(table, design), 20.0, speed=cl.ramp_speed(5.0), plant="physical",
                    altitude_ref=cl.step_reference(1.0, 5.0, 0.5), sensors=cl.exact_sensors())
    assert np.max(np.abs(r.theta)) > 20.0 * DEG
    assert np.max(np.abs(r.altitude_error[r.time > 15.0])) > 1.0


def test_the_fmu_core_factory_chooses_the_design(tmp_path, table):
    (tmp_path / "paper_lqr_gains.json").write_text(json.dumps(table), encoding="utf-8")
    write_design("lqr_gains.json", tmp_path)
    assert isinstance(lqr_controller(tmp_path, LQRParameters(design="paper", design_model="reference")),
                      PaperLQRController)
    assert type(lqr_controller(tmp_path, LQRParameters())).__name__ == "LQRController"
