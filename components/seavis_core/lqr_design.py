"""Build-time design of the scheduled LQR gains (paper §IV-A, §IV-B), with python-control.

For each grid speed U:

1. the vehicle is linearised (:func:`seavis_core.linearise.linearise`, SI units);
2. the three servos are appended as first-order lags δ̇ = (u − δ)/τ_s, with τ_s
   from the servo data of :mod:`seavis_core.servo` (:func:`servo_time_constant`,
   0.43 s), and the depth-error integral ξ̇ = z;
3. the 10-state model [x, δ, ξ] is discretised with a zero-order hold at the
   controller's 50 Hz sample time (ξ[k+1] = ξ[k] + Ts·z[k]);
4. ``control.dlqr`` with the paper's Q on x, zero weight on δ,
   :data:`INTEGRAL_WEIGHT` on ξ and the paper's R on u gives
   u = −K x − K_δ δ − K_i ξ.

Why not the paper's continuous LQR on (A, B) alone: its closed-loop poles reach
−318 rad/s at 5 m/s; in the 50 Hz sampled loop it is unstable above ~3 m/s
(spectral radius 5.4 at 5 m/s), and with the servos it diverges at every
speed above 2 m/s. A discrete LQR on (A, B) alone is stable in the sampled loop
but still asks the pitch-rate loop for a ~10 rad/s crossover that the 2.3 rad/s
servos cannot follow: the rate limit turns that into a growing tail/pitch
oscillation after large transients. Including the servo lag in the design
model, with the same Q and R, removes it. ``docs/CONTROLLERS.md`` has the
numbers; :func:`paper_continuous_gain` and :func:`vehicle_only_discrete_gain`
keep the two rejected designs for the comparison tests.

The paper states Q and R in degree units (depth in m, angles in deg, rates in
deg/s, flaps in deg). They are converted to SI here, once, with
:data:`seavis_core.units.DEG`: a cost x_degᵀ Q x_deg equals x_SIᵀ (D Q D) x_SI with
D = diag(1, 1, 1/DEG, 1/DEG, 1/DEG, 1/DEG).

This module needs numpy and python-control; it runs when the FMUs are built,
never inside one.
"""

import json
from pathlib import Path

import control
import numpy as np

from .linearise import INPUT_NAMES, LINEAR_STATE_NAMES, linearise
from .lqr import TABLE_FORMAT
from .servo import ServoParameters
from .units import DEG

#: Paper Q, diagonal, for x = [z, ż, φ, φ̇, θ, θ̇] in m, m/s, deg, deg/s, deg, deg/s.
PAPER_Q_DEG = (500.0, 30.0, 20.0, 10.0, 50.0, 30.0)
#: Paper R, diagonal, for u = [port, stbd, tail] in deg.
PAPER_R_DEG = (11.0, 11.0, 19.0)
#: Weight on the depth-error integral ξ [1/(m·s)^2] (ours: the paper gives none; docs/CONTROLLERS.md).
INTEGRAL_WEIGHT = 20.0
#: Controller sample time [s] (50 Hz, paper §V-A).
SAMPLE_TIME = 0.02
#: Scheduling grid [m/s] (the reference's 0.5, 1.0, …, 5.0).
DEFAULT_SPEEDS = tuple(0.5 * k for k in range(1, 11))

_ANGLE_SCALE = np.array([1.0, 1.0, 1.0 / DEG, 1.0 / DEG, 1.0 / DEG, 1.0 / DEG])


def weights_si(Q_deg=PAPER_Q_DEG, R_deg=PAPER_R_DEG):
    """Convert diagonal weights from the paper's degree units to SI.

    Parameters
    ----------
    Q_deg : sequence of 6 float
        State weights for [m, m/s, deg, deg/s, deg, deg/s].
    R_deg : sequence of 3 float
        Input weights for deflections in deg.

    Returns
    -------
    Q, R : ndarray
        ``diag(Q_deg)·D²`` (6×6) and ``diag(R_deg)/DEG²`` (3×3) for SI states and inputs.
    """
    Q = np.diag(np.asarray(Q_deg, dtype=float) * _ANGLE_SCALE ** 2)
    R = np.diag(np.asarray(R_deg, dtype=float)) / DEG ** 2
    return Q, R


def servo_time_constant(params=None):
    """Time constant τ_s [s] of the servo's proportional range.

    Between the error dead band and duty saturation (0.2°…~4.8° of error) the
    flap rate is ``rate_per_duty·(dead_zone_duty + (duty_gain·e − remap_duty_min)·slope) − rate_offset``,
    i.e. an offset plus ``duty_gain·slope·rate_per_duty·e``; τ_s is the inverse
    of that slope (2.33 1/s with the reference data: 0.43 s).
    """
    P = params or ServoParameters()
    slope = (P.duty_limit - P.dead_zone_duty) / (P.duty_limit - P.remap_duty_min)
    return 1.0 / (P.duty_gain * slope * P.rate_per_duty)


def discretise(A, B, sample_time=SAMPLE_TIME):
    """Zero-order-hold discretisation ``(Φ, Γ)`` of ``ẋ = A x + B u``."""
    n, m = B.shape
    sys = control.c2d(control.ss(A, B, np.eye(n), np.zeros((n, m))), sample_time, method="zoh")
    return np.asarray(sys.A), np.asarray(sys.B)


def design_model(U, sample_time=SAMPLE_TIME, tau=None, params=None):
    """Sampled design model ``(Φ, Γ)`` with state [x (6), δ (3), ξ] and input u (3).

    Parameters
    ----------
    U : float
        Flow speed [m/s].
    sample_time : float
        Controller period [s].
    tau : float, optional
        Servo time constant [s]; default :func:`servo_time_constant`.
    params : VehicleParameters, optional
        Vehicle parameters for the linearisation.
    """
    tau = servo_time_constant() if tau is None else tau
    A, B = linearise(U, params)
    Ac = np.zeros((9, 9))
    Ac[:6, :6] = A
    Ac[:6, 6:] = B
    Ac[6:, 6:] = -np.eye(3) / tau
    Bc = np.zeros((9, 3))
    Bc[6:, :] = np.eye(3) / tau
    Phi9, Gamma9 = discretise(Ac, Bc, sample_time)
    Phi = np.zeros((10, 10))
    Phi[:9, :9] = Phi9
    Phi[9, 0] = sample_time
    Phi[9, 9] = 1.0
    Gamma = np.vstack([Gamma9, np.zeros((1, 3))])
    return Phi, Gamma


def design_gain(U, Q=None, R=None, integral_weight=INTEGRAL_WEIGHT, sample_time=SAMPLE_TIME,
                tau=None, params=None):
    """Scheduled-LQR gain at one flow speed (the shipped design).

    Parameters
    ----------
    U : float
        Flow speed [m/s].
    Q, R : ndarray, optional
        SI state (6×6) and input (3×3) weights; default the paper's, via :func:`weights_si`.
    integral_weight : float
        Weight on the depth-error integral ξ [1/(m·s)^2].
    sample_time : float
        Controller period [s].
    tau : float, optional
        Servo time constant [s] of the design model.
    params : VehicleParameters, optional
        Vehicle parameters for the linearisation.

    Returns
    -------
    ndarray, shape (3, 10)
        ``[K | K_δ | K_i]`` for u = −K x − K_δ δ − K_i ξ (SI: rad per m, m/s,
        rad, rad/s; rad/rad; rad/(m·s)).
    """
    Q0, R0 = weights_si()
    Q = Q0 if Q is None else Q
    R = R0 if R is None else R
    Q_a = np.zeros((10, 10))
    Q_a[:6, :6] = Q
    Q_a[9, 9] = integral_weight
    K, _, _ = control.dlqr(*design_model(U, sample_time, tau, params), Q_a, R)
    return np.asarray(K)


def sampled_loop_poles(U, gain, sample_time=SAMPLE_TIME, tau=None, params=None):
    """Eigenvalues (z-plane) of the sampled closed loop Φ − Γ·gain of :func:`design_model`."""
    Phi, Gamma = design_model(U, sample_time, tau, params)
    return np.linalg.eigvals(Phi - Gamma @ gain)


def paper_continuous_gain(U, params=None):
    """The literal reading, for comparison only: ``control.lqr(A, B, Q, R)`` (3×6), no servo, no integral."""
    A, B = linearise(U, params)
    K, _, _ = control.lqr(A, B, *weights_si())
    return np.asarray(K)


def vehicle_only_discrete_gain(U, sample_time=SAMPLE_TIME, params=None):
    """For comparison only: ``control.dlqr`` on the ZOH model of (A, B) alone (3×6)."""
    A, B = linearise(U, params)
    K, _, _ = control.dlqr(*discretise(A, B, sample_time), *weights_si())
    return np.asarray(K)


def gain_table(speeds=DEFAULT_SPEEDS, Q_deg=PAPER_Q_DEG, R_deg=PAPER_R_DEG,
               integral_weight=INTEGRAL_WEIGHT, sample_time=SAMPLE_TIME, params=None):
    """The scheduled gains as a JSON-ready dict (format :data:`seavis_core.lqr.TABLE_FORMAT`).

    Parameters
    ----------
    speeds : sequence of float
        Strictly increasing grid speeds [m/s].
    Q_deg, R_deg : sequence of float
        Diagonal weights in the paper's degree units.
    integral_weight : float
        Weight on ξ [1/(m·s)^2].
    sample_time : float
        Controller period [s].
    params : VehicleParameters, optional
        Vehicle parameters for the linearisation.
    """
    speeds = [float(s) for s in speeds]
    if any(b <= a for a, b in zip(speeds, speeds[1:])):
        raise ValueError("speeds must be strictly increasing")
    Q, R = weights_si(Q_deg, R_deg)
    tau = servo_time_constant()
    gains = [design_gain(U, Q, R, integral_weight, sample_time, tau, params) for U in speeds]
    return {
        "format": TABLE_FORMAT,
        "design": "control.dlqr on the ZOH (sample_time) model of the vehicle linearisation plus first-order "
                  "servo lags (servo_time_constant) plus the depth-error integral xi[k+1] = xi[k] + "
                  "sample_time*z[k]; weights Q on x, 0 on delta, integral_weight on xi, R on u; "
                  "u = -K x - K_servo delta - K_integral xi",
        "state": list(LINEAR_STATE_NAMES),
        "inputs": list(INPUT_NAMES),
        "units": {
            "state": ["m", "m/s", "rad", "rad/s", "rad", "rad/s"],
            "inputs": "rad",
            "K": "rad per state unit",
            "K_servo": "rad/rad",
            "K_integral": "rad/(m.s)",
            "speeds": "m/s",
            "sample_time": "s",
            "servo_time_constant": "s",
            "Q_deg": "paper units: m, m/s, deg, deg/s, deg, deg/s",
            "R_deg": "paper units: deg",
            "Q_si": "SI", "R_si": "SI",
            "integral_weight": "1/(m.s)^2",
        },
        "speeds": speeds,
        "K": [g[:, :6].tolist() for g in gains],
        "K_servo": [g[:, 6:9].tolist() for g in gains],
        "K_integral": [g[:, 9].tolist() for g in gains],
        "Q_deg": list(Q_deg),
        "R_deg": list(R_deg),
        "Q_si": np.diag(Q).tolist(),
        "R_si": np.diag(R).tolist(),
        "integral_weight": float(integral_weight),
        "sample_time": float(sample_time),
        "servo_time_constant": float(tau),
    }


def write_gain_table(path, **kwargs):
    """Write :func:`gain_table` (``kwargs`` passed on) as JSON to ``path``; return the path."""
    path = Path(path)
    path.write_text(json.dumps(gain_table(**kwargs), indent=1), encoding="utf-8")
    return path
