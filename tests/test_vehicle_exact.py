"""The vehicle core's inertia check on its threshold, its defaults, the disturbance accelerations one axis at a
time and the named force terms, with exact values and texts (issue 25, survivors of its mutation run)."""

import math

import pytest

from seavis_core.errors import ParameterError
from seavis_core.vehicle import VehicleModel, VehicleParameters

#: Roll inertia 2 + 2 = 4, pitch 5 + 4 = 9 kg·m²: the inertia matrix is singular at |I_xy| = 6.
SMALL = dict(inertia_roll=2.0, added_inertia_roll=2.0, inertia_pitch=5.0, added_inertia_pitch=4.0)


@pytest.mark.parametrize("inertia_xy", [6.0, -6.0, 7.0])
def test_a_product_of_inertia_that_makes_the_matrix_singular_or_indefinite_is_refused(inertia_xy):
    with pytest.raises(ParameterError) as caught:
        VehicleParameters(inertia_xy=inertia_xy, **SMALL).validate()
    assert caught.value.name == "inertia_xy"
    assert str(caught.value) == "parameter 'inertia_xy': makes the roll/pitch inertia matrix singular or indefinite"


@pytest.mark.parametrize("inertia_xy", [math.nextafter(6.0, 0.0), -math.nextafter(6.0, 0.0), 5.0, 0.0])
def test_a_product_of_inertia_just_inside_is_accepted(inertia_xy):
    params = VehicleParameters(inertia_xy=inertia_xy, **SMALL)
    assert params.validate() is params


def test_a_model_starts_at_rest_at_the_origin_with_one_substep():
    model = VehicleModel()
    assert model.substeps == 1 and model.state == [0.0] * 7 and model.inputs == [0.0] * 7


@pytest.mark.parametrize("accelerations", [(0.0, 0.0, 0.5), (0.0, 0.25, 0.0), (0.5, 0.0, 0.0)])
def test_each_disturbance_acceleration_alone_becomes_its_force(accelerations):
    model = VehicleModel(VehicleParameters(inertia_xy=-1.0, **SMALL))
    P = model.params
    a_heave, alpha_roll, alpha_pitch = accelerations
    assert model.disturbance_forces(1.0, 2.0, 4.0, *accelerations) == (
        1.0 + (P.mass + P.added_mass_heave) * a_heave,
        2.0 + 4.0 * alpha_roll + 1.0 * alpha_pitch,
        4.0 + 1.0 * alpha_roll + 9.0 * alpha_pitch)


def test_without_disturbance_accelerations_the_forces_pass_bit_for_bit():
    assert VehicleModel().disturbance_forces(-0.0, 2.0, 4.0, 0.0, 0.0, 0.0) == (-0.0, 2.0, 4.0)
    assert math.copysign(1.0, VehicleModel().disturbance_forces(-0.0, 2.0, 4.0, 0.0, 0.0, 0.0)[0]) == -1.0


def test_the_named_terms_include_the_disturbance_given():
    terms = VehicleModel().generalised_forces(0.1, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0, 2.0, 4.0)
    assert sorted(terms) == ["cable", "coriolis_added_mass", "coriolis_rigid_body", "damping", "disturbance", "lift"]
    assert terms["disturbance"] == (1.0, 2.0, 4.0)


@pytest.mark.parametrize("substeps", [0, 1.5, -1])
def test_substeps_that_are_not_a_whole_number_of_at_least_one_are_refused(substeps):
    with pytest.raises(ParameterError) as caught:
        VehicleModel(substeps=substeps)
    assert caught.value.name == "substeps"
    assert str(caught.value) == f"parameter 'substeps': must be a whole number >= 1, got {substeps!r}"


def test_a_variant_s_force_terms_get_the_roll_angle_of_the_state_in_the_forces_and_the_step():
    """The base terms do not use φ, but a variant's may (a roll-restoring cable, say): each caller passes it."""
    seen = []

    class RollProbe(VehicleModel):
        def force_terms(self, w, phi, p, theta, q, U, delta_port, delta_stbd, delta_tail):
            seen.append(phi)
            return super().force_terms(w, phi, p, theta, q, U, delta_port, delta_stbd, delta_tail)

    model = RollProbe()
    state, inputs = [0.0, 3.0, 0.1, 0.25, -0.1, 0.2, 0.05], [5.0, 0.01, -0.02, 0.03, 0.0, 0.0, 0.0]
    model.generalised_forces(*state[2:], *inputs)
    assert seen == [0.25]
    model.state, model.inputs = list(state), list(inputs)
    seen.clear()
    model.step(0.005)
    assert seen and seen[0] == 0.25 and all(isinstance(phi, float) for phi in seen)
