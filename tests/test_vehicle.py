"""Physics invariants of the nonlinear ROTV model (components/seavis_core/vehicle.py).

Each test states a property that follows from the paper's model (§III-A) and
the conventions of docs/MODEL.md, and checks it against the code with an
independent computation wherever one exists (numpy mass-matrix solve, the
paper's printed coefficients in degrees, Fossen's rotation matrices, a cross
product for the Coriolis terms).
"""

import math
from dataclasses import fields, replace

import numpy as np
import pytest
import scipy.linalg
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from seavis_core.errors import ParameterError
from seavis_core.units import DEG
from seavis_core.vehicle import (LIFT_SLOPE_PER_RAD, NON_NEGATIVE_PARAMETERS, POSITIVE_PARAMETERS, STATE_NAMES, VehicleModel,
                                 VehicleParameters)

P = VehicleParameters()
DT = 0.005  # the project's physics step (200 Hz)

# Hypothesis deadlines are off throughout (deadline=None): a shared machine's timing is not what is tested.
speeds = st.floats(min_value=0.0, max_value=5.0, allow_nan=False)
positive_speeds = st.floats(min_value=0.1, max_value=5.0, allow_nan=False)
small_angles = st.floats(min_value=-0.5, max_value=0.5, allow_nan=False)
flaps = st.floats(min_value=-20 * DEG, max_value=20 * DEG, allow_nan=False)


class PrintedThetaModel(VehicleModel):
    """The paper's lift as printed: pitch θ where the code uses α = atan2(w, U).

    Every other term is the implemented one. The lift is evaluated by the
    parent class at the heave velocity w' = U tan θ, for which
    atan2(w', U) = θ exactly, so this reuses the code's own coefficients and
    only swaps the angle (deviation D1 in docs/MODEL.md).
    """

    def force_terms(self, w, phi, p, theta, q, U, *flaps):
        _, damping, coriolis_rigid_body, M_munk, M_cable = super().force_terms(w, phi, p, theta, q, U, *flaps)
        level_w = U * math.tan(theta)
        lift = super().force_terms(level_w, phi, p, theta, q, U, *flaps)[0]
        return lift, damping, coriolis_rigid_body, M_munk, M_cable


def forces(model=None, w=0.0, phi=0.0, p=0.0, theta=0.0, q=0.0, U=5.0, port=0.0, stbd=0.0, tail=0.0):
    """Total (heave, roll, pitch) generalised force, and the named terms."""
    model = model or VehicleModel()
    terms = model.generalised_forces(w, phi, p, theta, q, U, port, stbd, tail)
    total = np.sum(np.array(list(terms.values())), axis=0)
    return total, terms


def simulate(model, duration, dt=DT):
    states = [list(model.state)]
    for _ in range(round(duration / dt)):
        states.append(list(model.step(dt)))
    return np.array(states)


# -- trim -------------------------------------------------------------------

@settings(deadline=None)
@given(U=speeds, x0=st.floats(-100, 100), depth0=st.floats(0, 100))
def test_zero_state_zero_flaps_is_an_equilibrium_for_every_speed(U, x0, depth0):
    model = VehicleModel(x0=x0, depth0=depth0)
    model.inputs = [U, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    d = model.derivatives(model.state, model.inputs)
    # Only x advances, at the tow speed (deviation D8: ẋ = U cos θ + w cos φ sin θ).
    assert d[0] == U
    assert d[1:] == (0.0,) * 7


@settings(deadline=None, max_examples=20)
@given(U=speeds)
def test_trim_stays_put_over_a_long_simulation(U):
    model = VehicleModel(x0=5.0, depth0=28.84)
    model.inputs = [U, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    n = 4000  # 20 s at 200 Hz
    states = simulate(model, n * DT)
    assert np.all(states[:, 1] == 28.84)
    assert np.all(states[:, 2:] == 0.0)
    assert states[-1, 0] == pytest.approx(5.0 + U * n * DT, rel=1e-12, abs=1e-12)


# -- restoring behaviour and stability (deviation D1) -----------------------

def test_perturbed_heave_velocity_decays_at_5_m_s():
    model = VehicleModel(depth0=10.0)
    model.inputs = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    model.state[2] = 0.2  # w
    states = simulate(model, 40.0)
    w, theta, q = states[:, 2], states[:, 5], states[:, 6]
    # The lift damping −k U² α ≈ −k U w kills w within a fraction of a second ...
    assert abs(w[round(0.2 / DT)]) < 0.05 * 0.2
    # ... and the slow, lightly damped heave/pitch mode (−0.21 ± 0.47j rad/s) dies out too.
    assert np.max(np.abs(states[-200:, [2, 4, 5, 6]])) < 1e-3 * 0.2
    assert np.all(np.isfinite(states))
    assert np.max(np.abs(theta)) < 0.1 and np.max(np.abs(q)) < 0.1


def test_printed_theta_lift_is_open_loop_unstable():
    """With θ in the lift (as printed) the same perturbation grows: e^{7 t} (D1)."""
    model = PrintedThetaModel(depth0=10.0)
    model.inputs = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    model.state[2] = 1e-4
    states = simulate(model, 1.0)
    size = np.max(np.abs(states[:, [2, 5, 6]]), axis=1)
    assert size[-1] > 100 * 1e-4
    # and the growing mode is the oscillatory one: w changes sign on the way
    assert np.any(np.diff(np.sign(states[:, 2])) != 0)


def test_printed_theta_helper_swaps_only_the_angle():
    on_level_path = dict(w=5.0 * math.tan(0.03), theta=0.03, U=5.0, port=0.01)
    implemented, _ = forces(**on_level_path)
    printed, _ = forces(PrintedThetaModel(), **on_level_path)
    np.testing.assert_allclose(printed, implemented, rtol=1e-12)
    off_path = dict(w=0.02, theta=0.03, U=5.0)
    assert not np.allclose(forces(PrintedThetaModel(), **off_path)[0], forces(**off_path)[0])


@settings(deadline=None)
@given(U=positive_speeds, theta=st.floats(-1.2, 1.2).filter(lambda t: abs(t) > 1e-6))
def test_cable_moment_opposes_pitch(U, theta):
    _, terms = forces(theta=theta, U=U)
    heave, roll, pitch = terms["cable"]
    assert heave == 0.0 and roll == 0.0
    assert pitch * theta < 0.0
    # Paper Eqs. (Restoring moment, drag equation) with the restoring sign (D4).
    expected = -0.5 * P.water_density * P.drag_area * U ** 2 * math.sin(theta) * P.cable_arm
    assert pitch == pytest.approx(expected, rel=1e-12)


def test_no_gravity_or_roll_restoring_moment():
    """D9: weight = buoyancy, r_G = r_B = 0: a roll angle alone produces nothing."""
    model = VehicleModel()
    for U in (0.0, 5.0):
        d = model.derivatives([0.0, 3.0, 0.0, 0.4, 0.0, 0.0, 0.0], [U, 0, 0, 0, 0, 0, 0])
        assert d[2:7] == (0.0, 0.0, 0.0, 0.0, 0.0)


# -- energy -----------------------------------------------------------------

@settings(deadline=None, max_examples=60)
@given(
    w=st.floats(-2.0, 2.0), p=st.floats(-3.0, 3.0), q=st.floats(-3.0, 3.0),
    phi=small_angles, theta=small_angles, port=flaps, stbd=flaps, tail=flaps,
)
def test_damping_dissipates_kinetic_energy_at_zero_speed(w, p, q, phi, theta, port, stbd, tail):
    assume(abs(w) + abs(p) + abs(q) > 1e-3)
    model = VehicleModel()
    model.state = [0.0, 1.0, w, phi, p, theta, q]
    model.inputs = [0.0, port, stbd, tail, 0.0, 0.0, 0.0]  # U = 0: no lift, Munk or cable
    energies = [model.kinetic_energy()]
    for _ in range(200):
        model.step(DT)
        energies.append(model.kinetic_energy())
    energies = np.array(energies)
    assert np.all(np.diff(energies) < 0.0)  # strictly decreasing, step by step
    # dE/dt = −νᵀ D(ν) ν ≤ −2 λ_min E, λ_min the smallest generalised eigenvalue
    # of the linear damping D = diag(Z_w, K_p, M_q) against M_total.
    damping = np.diag([P.damping_heave, P.damping_roll, P.damping_pitch])
    slowest = scipy.linalg.eigh(damping, mass_matrix(P), eigvals_only=True).min()
    assert energies[-1] <= energies[0] * math.exp(-2.0 * slowest * 200 * DT) * (1 + 1e-9)


def test_kinetic_energy_is_half_nu_M_nu():
    model = VehicleModel()
    model.state = [0.0, 0.0, 0.3, 0.0, -0.7, 0.0, 1.1]
    nu = np.array([0.3, -0.7, 1.1])
    assert model.kinetic_energy() == pytest.approx(0.5 * nu @ mass_matrix(P) @ nu, rel=1e-14)


def test_rigid_body_coriolis_does_no_work():
    """p·K_C + q·M_C = 0: the rigid-body Coriolis moments are workless (D5)."""
    rng = np.random.default_rng(1)
    for p, q in rng.normal(size=(50, 2)):
        _, terms = forces(p=p, q=q, U=0.0)
        _, roll, pitch = terms["coriolis_rigid_body"]
        assert p * roll + q * pitch == pytest.approx(0.0, abs=1e-15)


# -- lift: signs, coefficients, scaling -------------------------------------

def test_positive_port_flap_pushes_down_and_rolls_port_down():
    total, terms = forces(U=5.0, port=5 * DEG)
    heave, roll, pitch = terms["lift"]
    assert heave > 0.0          # less lift: force towards +z (down)
    assert roll < 0.0           # port side loses lift: port goes down, φ < 0
    assert pitch < 0.0          # flaps sit d2 = 0.04 m ahead of the CoM: less lift there, nose down
    assert total[0] > 0.0 and total[1] < 0.0
    d = VehicleModel().derivatives([0.0] * 7, [5.0, 5 * DEG, 0, 0, 0, 0, 0])
    assert d[2] > 0.0 and d[4] < 0.0  # ẇ > 0 (down), ṗ < 0


def test_positive_stbd_flap_mirrors_the_port_flap():
    _, port = forces(U=5.0, port=5 * DEG)
    _, stbd = forces(U=5.0, stbd=5 * DEG)
    assert stbd["lift"][0] == port["lift"][0]
    assert stbd["lift"][1] == -port["lift"][1]
    assert stbd["lift"][2] == port["lift"][2]


def test_positive_tail_flap_pitches_nose_up():
    _, terms = forces(U=5.0, tail=5 * DEG)
    heave, roll, pitch = terms["lift"]
    assert pitch > 0.0 and heave > 0.0 and roll == 0.0
    d = VehicleModel().derivatives([0.0] * 7, [5.0, 0, 0, 5 * DEG, 0, 0, 0])
    assert d[6] > 0.0


@settings(deadline=None)
@given(U=positive_speeds, delta=flaps, w=st.floats(-0.3, 0.3))
def test_symmetric_flap_deflection_gives_no_roll(U, delta, w):
    _, terms = forces(w=w, U=U, port=delta, stbd=delta)
    assert terms["lift"][1] == 0.0


def test_lift_matches_the_printed_coefficients_in_degrees():
    """D2 and D7: the paper's 1/8 and 1/16 factors with C_L = α/8, α in degrees."""
    rho, U = P.water_density, 4.0
    u1, u2, u3 = 3 * DEG, -2 * DEG, 4 * DEG
    deg = 180.0 / math.pi
    _, terms = forces(U=U, port=u1, stbd=u2, tail=u3)
    heave, roll, pitch = terms["lift"]
    # β = α − u with α = 0: the paper's τ terms with β in degrees; lift up is −heave.
    beta_l, beta_r, beta_t = -u1 * deg, -u2 * deg, -u3 * deg
    lift_up = rho * U ** 2 * (P.area_flap * (beta_l + beta_r) / 16 + P.area_tail * beta_t / 8)
    assert heave == pytest.approx(-lift_up, rel=1e-12)
    assert roll == pytest.approx(rho * U ** 2 * P.area_flap * P.flap_lateral_arm * (beta_l - beta_r) / 16, rel=1e-12)
    assert pitch == pytest.approx(
        rho * U ** 2 * (P.area_flap * P.arm_flap * (beta_l + beta_r) / 16 + P.arm_tail * P.area_tail * beta_t / 8),
        rel=1e-12)
    # Fixed wing sections: angle of attack only (θ in print, α here).
    alpha = 0.02
    _, terms = forces(w=U * math.tan(alpha), U=U)
    a = alpha * deg
    assert terms["lift"][0] == pytest.approx(
        -rho * U ** 2 * a * ((P.area_wing_inner + P.area_wing_outer) / 8 + P.area_flap / 8 + P.area_tail / 8), rel=1e-12)
    assert terms["lift"][2] == pytest.approx(
        rho * U ** 2 * a * ((P.area_wing_inner * P.arm_wing_inner + P.area_wing_outer * P.arm_wing_outer) / 8
                            + P.area_flap * P.arm_flap / 8 + P.arm_tail * P.area_tail / 8), rel=1e-12)
    assert LIFT_SLOPE_PER_RAD == pytest.approx(deg / 8, rel=1e-15)


def test_every_lift_term_carries_the_water_density():
    """D4: the printed pitch flap term misses ρ; here all lift scales with ρ."""
    args = dict(w=0.05, U=3.0, port=0.1, stbd=-0.05, tail=0.07)
    base = np.array(forces(**args)[1]["lift"])
    doubled = np.array(forces(VehicleModel(replace(P, water_density=2 * P.water_density)), **args)[1]["lift"])
    np.testing.assert_allclose(doubled, 2 * base, rtol=1e-12)


@settings(deadline=None)
@given(U=positive_speeds, w=st.floats(-0.5, 0.5), port=flaps, stbd=flaps, tail=flaps)
def test_lift_scales_with_speed_squared(U, w, port, stbd, tail):
    # Same angle of attack at both speeds (w scales with U), so only U² changes.
    one = np.array(forces(w=w, U=U, port=port, stbd=stbd, tail=tail)[1]["lift"])
    two = np.array(forces(w=2 * w, U=2 * U, port=port, stbd=stbd, tail=tail)[1]["lift"])
    np.testing.assert_allclose(two, 4 * one, rtol=1e-12, atol=1e-12)


def test_lift_damps_heave_through_the_angle_of_attack():
    """D1: a downward w raises α, so the wings lift: the lift opposes w."""
    for w in (-0.1, 0.1):
        assert forces(w=w, U=5.0)[1]["lift"][0] * w < 0.0


def test_heave_coriolis_and_munk_signs():
    """D3: +m U q in heave (from m(ẇ − U q) = Z); D6: Munk moment +Z_ẇ w U in pitch."""
    _, terms = forces(q=0.2, U=4.0)
    assert terms["coriolis_rigid_body"][0] == pytest.approx(P.mass * 4.0 * 0.2, rel=1e-15)
    _, terms = forces(w=0.1, U=4.0)
    assert terms["coriolis_added_mass"] == (0.0, 0.0, pytest.approx(P.added_mass_heave * 0.1 * 4.0, rel=1e-15))


def test_damping_terms():
    _, terms = forces(w=0.3, p=-0.2, q=0.5, U=0.0)
    assert terms["damping"] == pytest.approx((
        -(P.damping_heave + P.damping_heave_quadratic * 0.3) * 0.3,
        -(P.damping_roll + P.damping_roll_quadratic * 0.2) * -0.2,
        -(P.damping_pitch + P.damping_pitch_quadratic * 0.5) * 0.5,
    ), rel=1e-15)


def test_rigid_body_coriolis_is_minus_omega_cross_I_omega():
    """D5, derived independently: −ω × (I ω) for ω = (p, q, 0), I the full 3×3 tensor."""
    inertia = np.array([
        [P.inertia_roll, -P.inertia_xy, -P.inertia_xz],
        [-P.inertia_xy, P.inertia_pitch, -P.inertia_yz],
        [-P.inertia_xz, -P.inertia_yz, 5.0],  # I_z: any value, r = 0 removes it
    ])
    rng = np.random.default_rng(0)
    for p, q in rng.normal(size=(20, 2)):
        omega = np.array([p, q, 0.0])
        expected = -np.cross(omega, inertia @ omega)
        _, terms = forces(p=p, q=q, U=0.0)
        _, roll, pitch = terms["coriolis_rigid_body"]
        assert roll == pytest.approx(expected[0], rel=1e-12, abs=1e-15)
        assert pitch == pytest.approx(expected[1], rel=1e-12, abs=1e-15)
    # The paper prints q(I_yz q − I_xz p) for roll: differs in the I_xz p q sign.
    p, q = 0.7, 0.4
    _, terms = forces(p=p, q=q, U=0.0)
    printed_roll = q * (P.inertia_yz * q - P.inertia_xz * p)
    assert terms["coriolis_rigid_body"][1] != pytest.approx(printed_roll)


# -- mass matrix ------------------------------------------------------------

def mass_matrix(params):
    """Paper Eq. (Total_mass) restricted to ν_a = [w, p, q]."""
    return np.array([
        [params.mass + params.added_mass_heave, 0.0, 0.0],
        [0.0, params.inertia_roll + params.added_inertia_roll, -params.inertia_xy],
        [0.0, -params.inertia_xy, params.inertia_pitch + params.added_inertia_pitch],
    ])


def test_accelerations_solve_the_mass_matrix_for_applied_forces():
    model = VehicleModel()
    M = mass_matrix(P)
    rng = np.random.default_rng(2)
    for n in rng.normal(scale=10.0, size=(20, 3)):
        # U = 0 and zero rates: the disturbance is the only generalised force.
        d = model.derivatives([0.0, 1.0, 0.0, 0.1, 0.0, -0.1, 0.0], [0.0, 0.1, 0.2, 0.3, *n])
        np.testing.assert_allclose(d[2:7:2], np.linalg.solve(M, n), rtol=1e-12)


@settings(deadline=None)
@given(w=st.floats(-1, 1), p=st.floats(-2, 2), q=st.floats(-2, 2), theta=small_angles,
       U=speeds, port=flaps, stbd=flaps, tail=flaps)
def test_accelerations_solve_the_mass_matrix_in_any_state(w, p, q, theta, U, port, stbd, tail):
    model = VehicleModel()
    total, _ = forces(model, w=w, p=p, theta=theta, q=q, U=U, port=port, stbd=stbd, tail=tail)
    d = model.derivatives([0.0, 0.0, w, 0.0, p, theta, q], [U, port, stbd, tail, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(d[2:7:2], np.linalg.solve(mass_matrix(P), total), rtol=1e-10, atol=1e-12)


def test_pitch_moment_couples_into_roll_only_through_I_xy():
    coupled = VehicleModel().derivatives([0.0] * 7, [0.0, 0, 0, 0, 0.0, 0.0, 10.0])
    assert coupled[4] != 0.0
    assert coupled[4] == pytest.approx(np.linalg.solve(mass_matrix(P), [0, 0, 10.0])[1], rel=1e-12)
    uncoupled = VehicleModel(replace(P, inertia_xy=0.0)).derivatives([0.0] * 7, [0.0, 0, 0, 0, 0.0, 0.0, 10.0])
    assert uncoupled[4] == 0.0
    assert uncoupled[6] == pytest.approx(10.0 / (P.inertia_pitch + P.added_inertia_pitch), rel=1e-15)


# -- kinematics and outputs --------------------------------------------------

@settings(deadline=None)
@given(w=st.floats(-1, 1), phi=small_angles, p=st.floats(-1, 1), theta=small_angles, q=st.floats(-1, 1), U=speeds)
def test_kinematics_match_fossens_rotation_matrices(w, phi, p, theta, q, U):
    """D8 and the depth rate: η̇ = J(η) ν with ψ = 0, v = r = 0."""
    cf, sf, ct, st_ = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    R_y = np.array([[ct, 0, st_], [0, 1, 0], [-st_, 0, ct]])
    R_x = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    x_dot, _, z_dot = R_y @ R_x @ np.array([U, 0.0, w])
    T = np.array([[1, sf * math.tan(theta), cf * math.tan(theta)], [0, cf, -sf], [0, sf / ct, cf / ct]])
    phi_dot, theta_dot, _ = T @ np.array([p, q, 0.0])
    d = VehicleModel().derivatives([0.0, 0.0, w, phi, p, theta, q], [U, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose([d[0], d[1], d[3], d[5]], [x_dot, z_dot, phi_dot, theta_dot], rtol=1e-12, atol=1e-14)


@settings(deadline=None)
@given(w=st.floats(-1, 1), phi=small_angles, p=st.floats(-1, 1), theta=small_angles, q=st.floats(-1, 1),
       U=speeds, port=flaps, stbd=flaps, tail=flaps)
def test_a_z_is_w_dot_minus_U_q(w, phi, p, theta, q, U, port, stbd, tail):
    model = VehicleModel()
    model.state = [0.0, 2.0, w, phi, p, theta, q]
    model.inputs = [U, port, stbd, tail, 1.0, -2.0, 3.0]
    d = model.derivatives(model.state, model.inputs)
    assert d[7] == d[2] - U * q
    assert model.outputs() == (d[1], d[7])


def test_state_names_follow_the_state_vector():
    assert STATE_NAMES == ("x", "z", "w", "phi", "p", "theta", "q")
    assert len(VehicleModel().state) == len(STATE_NAMES)


# -- integration ------------------------------------------------------------

def _rk4_run(params, dt, U, duration=1.0):
    model = VehicleModel(params)
    model.state = [0.0, 1.0, 0.3, 0.1, 0.5, 0.05, -0.4]
    model.inputs = [U, 0.1, -0.05, 0.08, 5.0, 1.0, -2.0]
    for _ in range(round(duration / dt)):
        model.step(dt)
    return np.array(model.state)


@pytest.mark.parametrize("U", [3.0, 5.0])
def test_rk4_is_fourth_order(U):
    # The quadratic damping |w|w is only C¹ at w = 0, which costs RK4 its
    # order whenever a rate crosses zero inside a step; with it switched off the
    # right-hand side is smooth and the global error must fall as h⁴.
    smooth = replace(P, damping_heave_quadratic=0.0, damping_roll_quadratic=0.0, damping_pitch_quadratic=0.0)
    reference = _rk4_run(smooth, 2.5e-4, U)
    errors = [np.max(np.abs(_rk4_run(smooth, dt, U) - reference)) for dt in (0.02, 0.01, 0.005)]
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    assert all(12.0 < r < 20.0 for r in ratios), (errors, ratios)


def test_substeps_equal_smaller_steps():
    one = VehicleModel(substeps=4)
    many = VehicleModel(substeps=1)
    for model in (one, many):
        model.state = [0.0, 1.0, 0.3, 0.1, 0.5, 0.05, -0.4]
        model.inputs = [5.0, 0.1, -0.05, 0.08, 5.0, 1.0, -2.0]
    one.step(0.02)
    for _ in range(4):
        many.step(0.005)
    np.testing.assert_allclose(one.state, many.state, rtol=1e-13, atol=1e-15)


# -- parameter validation ---------------------------------------------------

@pytest.mark.parametrize("name", [f.name for f in fields(VehicleParameters)])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_parameter_is_rejected_by_name(name, bad):
    with pytest.raises(ParameterError) as info:
        VehicleModel(replace(P, **{name: bad}))
    assert info.value.name == name
    assert f"'{name}'" in str(info.value)


@pytest.mark.parametrize("name", [*POSITIVE_PARAMETERS, *NON_NEGATIVE_PARAMETERS])
def test_negative_parameter_is_rejected_by_name(name):
    with pytest.raises(ParameterError) as info:
        VehicleModel(replace(P, **{name: -1.0}))
    assert info.value.name == name
    assert name in str(info.value)


@pytest.mark.parametrize("name", POSITIVE_PARAMETERS)
def test_zero_is_rejected_where_a_positive_value_is_needed(name):
    with pytest.raises(ParameterError, match=name):
        VehicleModel(replace(P, **{name: 0.0}))


def test_negative_mass_message():
    with pytest.raises(ParameterError, match=r"parameter 'mass': must be a finite number > 0, got -1"):
        VehicleModel(VehicleParameters(mass=-1.0))


@pytest.mark.parametrize("substeps", [0, -1, 1.5])
def test_bad_substeps_rejected_by_name(substeps):
    with pytest.raises(ParameterError) as info:
        VehicleModel(substeps=substeps)
    assert info.value.name == "substeps"


def test_indefinite_roll_pitch_inertia_rejected():
    with pytest.raises(ParameterError) as info:
        VehicleModel(replace(P, inertia_xy=20.0))  # (8 + 2.3)(19 + 12) < 20²
    assert info.value.name == "inertia_xy"


def test_signed_parameters_accept_negative_values():
    # Arms and products of inertia are signed quantities, not errors.
    VehicleModel(replace(P, arm_tail=-0.6, arm_wing_outer=-0.2, inertia_xy=-0.1, inertia_xz=-0.2, inertia_yz=-0.01))


def test_disturbance_accelerations_enter_as_the_forces_that_give_them():
    """VehicleModel.disturbance_forces: M_total·[a, α_roll, α_pitch] added; ẇ, ṗ, q̇ grow by exactly those."""
    model = VehicleModel(VehicleParameters())
    model.state = [0.0, 0.0, 0.1, 0.02, -0.05, 0.03, 0.04]
    base = model.derivatives(model.state, [4.0, 0.05, -0.02, 0.03, 1.0, -0.5, 0.2])
    forces = model.disturbance_forces(1.0, -0.5, 0.2, 0.7, -0.3, 0.25)
    moved = model.derivatives(model.state, [4.0, 0.05, -0.02, 0.03, *forces])
    assert moved[2] - base[2] == pytest.approx(0.7, rel=1e-12)
    assert moved[4] - base[4] == pytest.approx(-0.3, rel=1e-12)
    assert moved[6] - base[6] == pytest.approx(0.25, rel=1e-12)
    # Zero accelerations: the forces come back as they are (the same objects, so the same bits, -0.0 included).
    assert model.disturbance_forces(-0.0, 1.5, 2.5, 0.0, 0.0, 0.0) == (-0.0, 1.5, 2.5)
    assert math.copysign(1.0, model.disturbance_forces(-0.0, 0.0, 0.0, 0.0, 0.0, 0.0)[0]) == -1.0
