"""The linearisation A(U), B(U) (components/seavis_design/linearise.py).

A and B are numerical Jacobians of the nonlinear model, mapped from the body
rates [z, w, φ, p, θ, q] to the paper's state [z, ż, φ, φ̇, θ, θ̇] with the
kinematic Jacobian T (deviation D10 in docs/MODEL.md). These tests check the
result against the nonlinear model itself: its trajectories, an independent
Jacobian taken directly in the paper's coordinates, its structure, and its
eigenvalues (which docs/MODEL.md quotes).
"""

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from seavis_design.linearise import INPUT_NAMES, LINEAR_STATE_NAMES, linearise
from seavis_core.units import DEG
from seavis_core.vehicle import VehicleModel, VehicleParameters

P = VehicleParameters()
SPEEDS = (1.0, 3.0, 5.0)
Z, ZD, PHI, PHID, TH, THD = range(6)


class PrintedThetaModel(VehicleModel):
    """Lift with the pitch angle θ, as printed, instead of α = atan2(w, U) (D1).

    The parent's lift is evaluated at w' = U tan θ, where atan2(w', U) = θ.
    """

    def force_terms(self, w, phi, p, theta, q, U, *flaps):
        _, damping, coriolis_rigid_body, M_munk, M_cable = super().force_terms(w, phi, p, theta, q, U, *flaps)
        lift = super().force_terms(U * math.tan(theta), phi, p, theta, q, U, *flaps)[0]
        return lift, damping, coriolis_rigid_body, M_munk, M_cable


def body_jacobian(model, U, h=1e-6):
    """Central-difference A of the body state [z, w, φ, p, θ, q] at level trim."""
    def f(s):
        d = model.derivatives([0.0, *s], [U, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        return np.array(d[1:7])
    A = np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        A[:, j] = (f(e) - f(-e)) / (2 * h)
    return A


def kinematic_T(U):
    """∂[z, ż, φ, φ̇, θ, θ̇]/∂[z, w, φ, p, θ, q] at trim: ż = w − U θ to first order."""
    T = np.eye(6)
    T[ZD, TH] = -U
    return T


def paper_state(model, s, U):
    """Paper state of the body state s = [z, w, φ, p, θ, q] (inputs do not enter the kinematics)."""
    d = model.derivatives([0.0, *s], [U, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    return np.array([s[0], d[1], s[2], d[3], s[4], d[5]])


def body_state(x, U):
    """Inverse of :func:`paper_state`: the exact kinematics solved for w, p, q."""
    z, z_dot, phi, phi_dot, theta, theta_dot = x
    q = theta_dot / math.cos(phi)
    p = phi_dot - q * math.sin(phi) * math.tan(theta)
    w = (z_dot + U * math.sin(theta)) / (math.cos(phi) * math.cos(theta))
    return np.array([z, w, phi, p, theta, q])


def paper_vector_field(model, x, u, U, h=1e-6):
    """ẋ in the paper's coordinates, without T: d/dt of paper_state along the flow."""
    s = body_state(x, U)
    d = np.array(model.derivatives([0.0, *s], [U, *u, 0.0, 0.0, 0.0])[1:7])
    return (paper_state(model, s + h * d, U) - paper_state(model, s - h * d, U)) / (2 * h)


# -- the Jacobian mapping -------------------------------------------------------

@pytest.mark.parametrize("U", SPEEDS)
def test_kinematic_jacobian_is_exact_at_trim(U):
    model = VehicleModel()
    T = np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-6
        T[:, j] = (paper_state(model, e, U) - paper_state(model, -e, U)) / 2e-6
    np.testing.assert_allclose(T, kinematic_T(U), atol=1e-9)
    x = np.array([0.3, -0.02, 0.1, 0.05, 0.04, -0.03])
    np.testing.assert_allclose(paper_state(model, body_state(x, U), U), x, atol=1e-15)


@pytest.mark.parametrize("U", SPEEDS)
def test_A_is_the_similarity_transform_of_the_body_jacobian(U):
    A, _ = linearise(U)
    T = kinematic_T(U)
    np.testing.assert_allclose(A, T @ body_jacobian(VehicleModel(), U) @ np.linalg.inv(T), rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("U", SPEEDS)
def test_A_B_match_a_jacobian_taken_directly_in_paper_coordinates(U):
    """Independent of T: differentiate the paper-coordinate vector field itself."""
    model = VehicleModel()
    A, B = linearise(U)
    h = 1e-5
    A_direct = np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        A_direct[:, j] = (paper_vector_field(model, e, (0, 0, 0), U)
                          - paper_vector_field(model, -e, (0, 0, 0), U)) / (2 * h)
    B_direct = np.zeros((6, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        B_direct[:, j] = (paper_vector_field(model, np.zeros(6), e, U)
                          - paper_vector_field(model, np.zeros(6), -e, U)) / (2 * h)
    scale = np.abs(A).max()
    np.testing.assert_allclose(A_direct, A, atol=1e-6 * scale)
    np.testing.assert_allclose(B_direct, B, atol=1e-6 * np.abs(B).max())


@pytest.mark.parametrize("U", SPEEDS)
def test_kinematic_rows_are_exact(U):
    A, B = linearise(U)
    for row, col in ((Z, ZD), (PHI, PHID), (TH, THD)):
        expected = np.zeros(6)
        expected[col] = 1.0
        np.testing.assert_allclose(A[row], expected, atol=1e-9)
        assert np.all(B[row] == 0.0)
    # z̈ = ẇ − U θ̇: the ż row is the heave row minus U times the θ̇ integrator
    A_body = body_jacobian(VehicleModel(), U)
    T = kinematic_T(U)
    np.testing.assert_allclose((T @ A_body)[ZD], A_body[1] - U * A_body[4], atol=1e-9)


def test_names():
    assert LINEAR_STATE_NAMES == ("z", "z_dot", "phi", "phi_dot", "theta", "theta_dot")
    assert INPUT_NAMES == ("delta_port", "delta_stbd", "delta_tail")


# -- linear model tracks the nonlinear one -------------------------------------

def nonlinear_paper_trajectory(U, x0, u, times, dt=1e-3):
    model = VehicleModel(substeps=1)
    model.state = [0.0, *body_state(x0, U)]
    model.inputs = [U, *u, 0.0, 0.0, 0.0]
    out, k = [], 0
    for target in times:
        while k * dt < target - 1e-12:
            model.step(dt)
            k += 1
        out.append(paper_state(model, model.state[1:], U))
    return np.array(out)


def linear_trajectory(A, B, x0, u, times):
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    out = []
    for t in times:
        E = scipy.linalg.expm(M * t)
        out.append(E[:n, :n] @ x0 + E[:n, n:] @ u)
    return np.array(out)


def tracking_error(U, eps):
    A, B = linearise(U)
    x0 = eps * np.array([0.05, 0.02, 2 * DEG, 1 * DEG, 1 * DEG, -1 * DEG])
    u = eps * np.array([1 * DEG, -0.5 * DEG, 1.5 * DEG]) / U ** 2  # same lift at every speed
    times = np.linspace(0.0, 1.0, 21)
    nonlinear = nonlinear_paper_trajectory(U, x0, u, times)
    linear = linear_trajectory(A, B, x0, u, times)
    scale = np.max(np.abs(linear), axis=0)  # per state, SI units differ
    return np.max(np.abs(nonlinear - linear) / scale)


@pytest.mark.parametrize("U", SPEEDS)
def test_linear_model_tracks_the_nonlinear_one_for_small_perturbations(U):
    error = tracking_error(U, 1.0)
    assert error < 1e-2
    # The mismatch is the nonlinearity, second order in the perturbation, so
    # the *relative* error halves with the perturbation (≈ 1.8–1.9 here: the
    # quadratic damping dominates, cubic kinematic terms add a little). A wrong
    # Jacobian would leave an O(1) relative error that does not shrink (ratio ≈ 1).
    ratio = error / tracking_error(U, 0.5)
    assert 1.6 < ratio < 2.4, ratio


# -- structure ----------------------------------------------------------------

@pytest.mark.parametrize("U", SPEEDS)
def test_structural_zeros(U):
    A, B = linearise(U)
    assert np.all(np.abs(A[:, Z]) < 1e-12)        # nothing depends on the depth
    assert np.all(np.abs(A[:, PHI]) < 1e-12)      # no roll restoring moment (D9)
    # antisymmetric flap deflection does not heave or pitch the vehicle
    assert B[ZD, 0] == pytest.approx(B[ZD, 1], rel=1e-9)
    assert B[THD, 0] != pytest.approx(B[THD, 1], rel=1e-3)  # ... except through I_xy (below)


@pytest.mark.parametrize("U", SPEEDS)
def test_roll_decoupled_from_heave_and_pitch_without_I_xy(U):
    A, B = linearise(U, replace(P, inertia_xy=0.0))
    heave_pitch, roll = [Z, ZD, TH, THD], [PHI, PHID]
    assert np.all(np.abs(A[np.ix_(roll, heave_pitch)]) < 1e-9)
    assert np.all(np.abs(A[np.ix_(heave_pitch, roll)]) < 1e-9)
    assert abs(B[PHID, 2]) < 1e-9                       # tail: no roll
    assert B[PHID, 0] == pytest.approx(-B[PHID, 1], rel=1e-9)
    assert B[THD, 0] == pytest.approx(B[THD, 1], rel=1e-9)


@pytest.mark.parametrize("U", SPEEDS)
def test_roll_coupling_is_exactly_the_I_xy_term(U):
    """With I_xy ≠ 0, φ̈ picks up (i12/i22) × the pitch row, nothing else."""
    A, B = linearise(U)
    # M = [[a, −I_xy], [−I_xy, d]], a = I_x + K_ṗ: M⁻¹ has i12 = I_xy/det, i22 = a/det.
    # Heave/pitch states and the tail make no roll moment, so ṗ = i12 M_y, q̇ = i22 M_y.
    ratio = P.inertia_xy / (P.inertia_roll + P.added_inertia_roll)
    for col in (ZD, TH, THD):
        assert A[PHID, col] == pytest.approx(ratio * A[THD, col], rel=1e-6, abs=1e-12)
    assert B[PHID, 2] == pytest.approx(ratio * B[THD, 2], rel=1e-6)
    assert B[PHID, 2] != 0.0


@pytest.mark.parametrize("U", [0.5, *SPEEDS])
def test_B_scales_with_speed_squared(U):
    _, B1 = linearise(1.0)
    _, B = linearise(U)
    np.testing.assert_allclose(B, U ** 2 * B1, rtol=1e-6, atol=1e-9)


def test_B_signs_follow_the_flap_convention():
    _, B = linearise(5.0)
    assert np.all(B[ZD] > 0)         # any flap trailing edge up: less lift, vehicle goes down
    assert B[PHID, 0] < 0 < B[PHID, 1]
    assert B[THD, 2] > 0             # tail up: nose up


def test_zero_speed_has_no_control_authority():
    _, B = linearise(0.0)
    assert np.all(B == 0.0)


# -- eigenvalues: the implemented model is stable, the printed one is not (D1) --

#: Eigenvalues quoted in docs/MODEL.md [rad/s]: heave/pitch modes; the roll mode
#: −K_p/(I_x + K_ṗ) ≈ −0.291 and the two zeros (z and φ integrators) at every U.
IMPLEMENTED = {1.0: (-13.048, -0.0932 + 0.0432j), 3.0: (-39.077, -0.1502 + 0.2692j), 5.0: (-65.106, -0.2072 + 0.4701j)}
PRINTED = {1.0: (-2.8725, 1.3545 + 3.3174j), 3.0: (-8.5127, 4.1747 + 9.9567j), 5.0: (-14.153, 6.9949 + 16.5957j)}


def _check_spectrum(eigenvalues, real_pole, pair):
    ev = sorted(eigenvalues, key=lambda z: (round(z.real, 6), z.imag))
    assert sum(abs(e) < 1e-6 for e in ev) == 2
    assert any(abs(e - real_pole) < 1e-3 * abs(real_pole) for e in ev), ev
    assert any(abs(e - pair) < 1e-3 * abs(pair) for e in ev), ev
    assert any(abs(e - pair.conjugate()) < 1e-3 * abs(pair) for e in ev), ev
    roll = -P.damping_roll / (P.inertia_roll + P.added_inertia_roll)
    assert any(abs(e - roll) < 2e-3 for e in ev), ev


@pytest.mark.parametrize("U", SPEEDS)
def test_implemented_model_is_open_loop_stable(U):
    A, _ = linearise(U)
    ev = np.linalg.eigvals(A)
    assert np.all(ev.real < 1e-9)
    _check_spectrum(ev, *IMPLEMENTED[U])


@pytest.mark.parametrize("U", SPEEDS)
def test_printed_theta_lift_is_open_loop_unstable(U):
    ev = np.linalg.eigvals(body_jacobian(PrintedThetaModel(), U))
    assert np.max(ev.real) > 1.0
    _check_spectrum(ev, *PRINTED[U])


def test_printed_instability_is_the_munk_moment_on_undamped_heave():
    """D1: without the Munk moment the printed form is no longer unstable."""
    class PrintedWithoutMunk(PrintedThetaModel):
        def force_terms(self, *args):
            lift, damping, coriolis_rigid_body, _, M_cable = super().force_terms(*args)
            return lift, damping, coriolis_rigid_body, 0.0, M_cable

    for U in SPEEDS:
        assert np.max(np.linalg.eigvals(body_jacobian(PrintedWithoutMunk(), U)).real) < 1e-9
    # whereas with α in the lift the vehicle tolerates the full Munk moment
    assert np.max(np.linalg.eigvals(body_jacobian(VehicleModel(), 5.0)).real) < 1e-9


class LiterallyPrintedModel(PrintedThetaModel):
    """τ exactly as printed (with ρ restored and the cable as a moment, D4):
    θ in the lift, the lift added with + in heave (D11), −m U q in heave (D3),
    and the printed roll/pitch Coriolis terms q(I_yz q − I_xz p), p(I_yz q + I_xz p) (D5)."""

    def force_terms(self, w, phi, p, theta, q, U, *flaps):
        (heave, roll, pitch), damping, _, M_munk, M_cable = super().force_terms(w, phi, p, theta, q, U, *flaps)
        P_ = self.params
        coriolis_rigid_body = (-P_.mass * U * q,
                               q * (P_.inertia_yz * q - P_.inertia_xz * p),
                               p * (P_.inertia_yz * q + P_.inertia_xz * p))
        return (-heave, roll, pitch), damping, coriolis_rigid_body, M_munk, M_cable


@pytest.mark.parametrize("U, pole", [(1.0, 2.635), (3.0, 8.002), (5.0, 13.369)])
def test_literally_printed_model_is_unstable_too(U, pole):
    ev = np.linalg.eigvals(body_jacobian(LiterallyPrintedModel(), U))
    unstable = ev[ev.real > 1e-6]
    assert len(unstable) == 1 and abs(unstable[0].imag) < 1e-9
    assert unstable[0].real == pytest.approx(pole, rel=1e-3)
