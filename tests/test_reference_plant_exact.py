"""The reference plant's core to the value, in the test's process (issue 25: reference_plant's mutation survivors).

What tests/test_reference_plant.py checks to a tolerance or through the FMU, checked here exactly on
:class:`seavis_core.reference_plant.ReferencePlant`: B's kinematic rows, the state and inputs before the first
``set_inputs``, the disturbance forces and moments divided by their inertias, the matrices kept while U is
unchanged, the along-track position from a start other than 0, and the heave acceleration ``a_z`` at a state
where every term of its row counts.
"""

import pytest

from seavis_core.reference_plant import ReferencePlant, reference_matrices
from seavis_core.units import DEG, RAD_TO_DEG


def test_the_kinematic_rows_of_b_are_zero():
    """ḣ, φ̇, ϑ̇ are states: the flaps accelerate them and never move h, φ, ϑ directly."""
    for U in (0.5, 2.0, 5.0):
        _, B = reference_matrices(U)
        assert [B[0], B[2], B[4]] == [[0.0, 0.0, 0.0]] * 3


def test_a_deflection_alone_moves_the_angles_only_through_their_rates():
    """From rest, one short RK4 step with the port flap held at 1°: h = ½ dt² ḧ up to the couplings' dt³ terms
    (0.2 % here), and the same for φ, ϑ; a kinematic row of B other than 0 would add dt·δ, 1e-4 against 1e-9."""
    plant = ReferencePlant()
    plant.set_inputs(2.0, 1.0 * DEG, 0.0, 0.0)
    dt = 1e-4
    plant.step(dt)
    _, B = reference_matrices(2.0)
    for state, rate_row in ((1, 1), (3, 3), (5, 5)):
        acceleration = B[rate_row][0]  # δ = 1° on the port flap
        assert plant.state[state] == pytest.approx(0.5 * dt * dt * acceleration, rel=0.01)


def test_a_new_plant_is_at_rest_at_its_start_with_no_inputs():
    assert ReferencePlant().state == [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert ReferencePlant(x0=5.0, depth0=2.0).state == [5.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    plant = ReferencePlant(x0=5.0, depth0=2.0)
    assert (plant.U, plant.deflections_deg, plant.disturbance) == (0.0, [0.0, 0.0, 0.0], [0.0] * 6)


def test_a_plant_stepped_before_any_input_stays_where_it_is():
    """Before the first ``set_inputs`` the tow speed, the deflections and the disturbances are 0: nothing moves."""
    plant = ReferencePlant(x0=5.0, depth0=2.0)
    plant.step(0.1)
    assert plant.state == [5.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    out = plant.outputs()
    assert (out["x"], out["z"], out["w"], out["a_z"]) == (5.0, 2.0, 0.0, 0.0)


@pytest.mark.parametrize("forces, accelerations, inertias", [
    ((3.0, 2.0, 6.0), (0.0, 0.0, 0.0), (2.0, 4.0, 8.0)),
    ((3.0, 2.0, 6.0), (0.25, 0.1, -0.2), (2.0, 4.0, 8.0)),
    ((-1.0, -3.0, 0.5), (0.5, 0.25, 0.125), (116.3, 10.3, 31.0)),
])
def test_disturbance_forces_and_moments_are_divided_by_their_inertias_and_added(forces, accelerations, inertias):
    """n = [0, −(a + F/m), 0, (α_φ + M_φ/I_φ)·180/π, 0, (α_ϑ + M_ϑ/I_ϑ)·180/π] (heave down positive, h up)."""
    (F, M_roll, M_pitch), (a, alpha_roll, alpha_pitch), (m, I_roll, I_pitch) = forces, accelerations, inertias
    plant = ReferencePlant(heave_inertia=m, roll_inertia=I_roll, pitch_inertia=I_pitch)
    plant.set_inputs(0.0, 0.0, 0.0, 0.0, forces=forces, accelerations=accelerations)
    expected = [0.0, -(a + F / m), 0.0, (alpha_roll + M_roll / I_roll) * RAD_TO_DEG,
                0.0, (alpha_pitch + M_pitch / I_pitch) * RAD_TO_DEG]
    assert plant.disturbance == pytest.approx(expected, rel=1e-15, abs=0.0)
    assert plant.outputs()["a_z"] == pytest.approx(a + F / m, rel=1e-15)  # at rest: z̈ is the disturbance


def test_the_matrices_are_kept_while_u_is_unchanged_and_made_again_when_it_changes():
    """``matrices`` computes A(U), B(U) only when U changes (its docstring): the same objects while it does not."""
    for rows, factor in (("as written", 1.0), ("as simulated", RAD_TO_DEG)):
        plant = ReferencePlant(angular_rows=rows)
        plant.set_inputs(2.0, 0.0, 0.0, 0.0)
        first = plant.matrices()
        plant.step(0.01)
        plant.set_inputs(2.0, 0.01, 0.0, 0.0)
        assert plant.matrices() is first
        plant.set_inputs(3.0, 0.0, 0.0, 0.0)
        A, B = plant.matrices()
        A3, B3 = reference_matrices(3.0)
        assert A[1] == A3[1] and B[1] == B3[1]
        assert A[5] == [factor * a for a in A3[5]] and B[3] == [factor * b for b in B3[3]]


def test_x_advances_by_u_dt_from_its_start():
    plant = ReferencePlant(x0=5.0, depth0=2.0)
    plant.set_inputs(3.0, 0.0, 0.0, 0.0)
    plant.step(0.25)
    assert plant.state[0] == 5.0 + 3.0 * 0.25
    plant.step(0.25)
    assert plant.state[0] == 5.0 + 3.0 * 0.25 + 3.0 * 0.25


def test_a_z_is_minus_the_heave_row_at_the_state_and_inputs():
    """z̈ = −ḧ = −(−0.0344 ḣ + 0.228 U² ϑ − 0.252 U ϑ̇ − 0.0506 U² (δ_p + δ_s) − 0.0471 U² δ_t − a_heave)."""
    U, h_rate, pitch, pitch_rate = 4.0, 0.2, 1.5, 0.7
    port, stbd, tail, a_heave = 1.2, -0.4, 0.8, 0.05  # deg, deg, deg, m/s²
    plant = ReferencePlant()
    plant.state = [3.0, -1.0, h_rate, 0.5, -0.4, pitch, pitch_rate]
    plant.set_inputs(U, port * DEG, stbd * DEG, tail * DEG, accelerations=(a_heave, 0.0, 0.0))
    h_acceleration = (-0.0344 * h_rate + 0.228 * U * U * pitch - 0.252 * U * pitch_rate
                      - 0.0506 * U * U * (port + stbd) - 0.0471 * U * U * tail - a_heave)
    assert plant.outputs()["a_z"] == pytest.approx(-h_acceleration, rel=1e-12)
