"""Linearisation of the nonlinear ROTV model at level trim (paper §III-C, Eq. state_equation).

A(U) and B(U) are obtained from :class:`~seavis_core.vehicle.VehicleModel`
itself, by central differences, never typed in. The paper's state is

    x = [z, ż, φ, φ̇, θ, θ̇]   and   u = [u1, u2, u3] (port, starboard, tail),

whereas the model integrates the body rates [z, w, φ, p, θ, q]. At level trim
(all states and inputs zero, which is an equilibrium for every U) the two are
related by the Jacobian T of the kinematics, so A = T A_body T⁻¹, B = T B_body.
This module uses numpy; it runs at design time (LQR/PID gain tables), not
inside an FMU's ``do_step``.
"""

import numpy as np

from seavis_core.vehicle import VehicleModel, VehicleParameters

#: Paper state names, SI units: m, m/s, rad, rad/s, rad, rad/s.
LINEAR_STATE_NAMES = ("z", "z_dot", "phi", "phi_dot", "theta", "theta_dot")
INPUT_NAMES = ("delta_port", "delta_stbd", "delta_tail")

_BODY_INDEX = (1, 2, 3, 4, 5, 6)  # z, w, phi, p, theta, q in VehicleModel.state


def _body_derivative(model, body, controls, U):
    state = [0.0, *body]
    inputs = [U, *controls, 0.0, 0.0, 0.0]
    d = model.derivatives(state, inputs)
    return np.array([d[i] for i in _BODY_INDEX])


def _paper_state(model, body, U):
    """Map body states [z, w, φ, p, θ, q] to the paper's [z, ż, φ, φ̇, θ, θ̇]."""
    d = model.derivatives([0.0, *body], [U, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    z, _, phi, _, theta, _ = body
    return np.array([z, d[1], phi, d[3], theta, d[5]])


def linearise(U, params=None, step=1e-6):
    """Continuous-time A(U), B(U) of the paper's state at level trim.

    Parameters
    ----------
    U : float
        Flow speed along the body x axis [m/s].
    params : VehicleParameters, optional
        Vehicle parameters (defaults from the reference).
    step : float
        Central-difference step [SI units of each state/input].

    Returns
    -------
    A : ndarray, shape (6, 6)
    B : ndarray, shape (6, 3)
        With SI units (state in m, m/s, rad, rad/s; inputs in rad).
    """
    model = VehicleModel(params or VehicleParameters())
    n, m = 6, 3
    zero_x, zero_u = np.zeros(n), np.zeros(m)
    A_body = np.zeros((n, n))
    B_body = np.zeros((n, m))
    T = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = step
        A_body[:, j] = (_body_derivative(model, zero_x + e, zero_u, U)
                        - _body_derivative(model, zero_x - e, zero_u, U)) / (2 * step)
        T[:, j] = (_paper_state(model, zero_x + e, U) - _paper_state(model, zero_x - e, U)) / (2 * step)
    for j in range(m):
        e = np.zeros(m)
        e[j] = step
        B_body[:, j] = (_body_derivative(model, zero_x, zero_u + e, U)
                        - _body_derivative(model, zero_x, zero_u - e, U)) / (2 * step)
    T_inv = np.linalg.inv(T)
    return T @ A_body @ T_inv, T @ B_body
