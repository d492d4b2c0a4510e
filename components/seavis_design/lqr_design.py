"""Build-time design of the cascaded, gain-scheduled LQR (paper §IV), with python-control.

Architecture (paper §IV-A: "the LQR within an inner attitude stabilization loop
alongside an outer depth reference tracking loop"; docs/CONTROLLERS.md):

* **Inner loop: the LQR.** ``control.dlqr`` with the paper's Q and R (unchanged,
  converted to SI once) at the 50 Hz sample time, on a sampled model of the
  vehicle linearisation plus what stands between a command and the flaps in the
  co-simulation: the servo's proportional range (first-order lag τ_s, whose
  rate is held between the servo's 50 Hz duty updates, so the flap angle ramps
  during a step) and the one-controller-step transport delay of the Jacobi
  exchange (the servos' duty update at t_k sees the command of t_k − Ts).
  State of the design model (:func:`design_model`, 12 states):
  ``[x (6), δ (3), d (3)]`` with x = [z, ż, φ, φ̇, θ, θ̇], δ the flap angles
  (predicted by the controller's servo model, or the Hall sensors) and d the command the servos currently act on
  (the controller's previous output). Weights: Q on x, 0 on δ and d, R on u.
  The LQR regulates the deviation from a reference trajectory
  ``x_r = [z_r, ż_r, 0, 0, θ_r, θ̇_r]`` with ``δ_r = u_r``: all six of the
  paper's weights act, the depth weight on z − z_r = ∫(ż − ż_r) dt.
* **Reference map** (:func:`steady_state_map`): a depth rate ż_r is flown in
  steady state at the pitch θ_r = N_θ(U)·ż_r with flaps u_r = N_u(U)·ż_r, the
  steady state (ż̈ = φ̈ = θ̈ = 0) of least LQ cost θ_rᵀQ_θθ_r + u_rᵀRu_r. With the
  paper's weights it flies 64 % of a depth change on pitch (ż = −Uθ) and the
  rest on flap lift, at every speed.
* **Outer loop** (altitude, ours): ż_c = ṡ̂ − k_p(U)·e − k_i(U)·∫e with
  e = altitude_ref − altitude, limited to the pitch reference limit
  (:data:`PITCH_REFERENCE_LIMIT`), then a critically damped second-order
  prefilter (:data:`PREFILTER_BANDWIDTH`) with rate limits (:data:`PITCH_RATE_PER_SPEED`,
  :data:`FLAP_REFERENCE_RATE`) gives ż_r and its rate. ṡ̂ is the seabed rate
  (terrain feedforward) estimated from the altitude and the integrated depth
  rate; it does not depend on the vehicle's motion, so it does not change the
  loop's stability. k_p, k_i come from loop shaping (:func:`loop_shape`): for
  each grid speed the largest crossover frequency at which the sampled loop
  (inner loop closed, prefilter, 5 ms sensor delay) keeps a phase margin of
  :data:`PHASE_MARGIN` and a gain margin of :data:`GAIN_MARGIN`, with the PI
  zero :data:`INTEGRAL_RATIO` below crossover.

The paper states Q and R in degree units (depth in m, angles in deg, rates in
deg/s, flaps in deg). They are converted to SI here, once, with
:data:`seavis_core.units.DEG`: a cost x_degᵀ Q x_deg equals x_SIᵀ (D Q D) x_SI with
D = diag(1, 1, 1/DEG, 1/DEG, 1/DEG, 1/DEG).

Rejected designs, kept for the comparison tests: the literal continuous
``control.lqr(A, B, Q, R)`` (:func:`paper_continuous_gain`, unstable under the
50 Hz zero-order hold above ~3 m/s) and ``control.dlqr`` on (A, B) alone
(:func:`vehicle_only_discrete_gain`, asks the 2.3 rad/s servos for a ~10 rad/s
pitch loop). ``docs/CONTROLLERS.md`` has the numbers.

This module needs numpy, scipy and python-control; it runs when the FMUs are
built, never inside one.
"""

import math

import control
import numpy as np
from scipy.linalg import expm

from seavis_core.lqr import TABLE_FORMAT
from seavis_core.servo import ServoParameters
from seavis_core.units import DEG

from .linearise import INPUT_NAMES, LINEAR_STATE_NAMES, linearise

#: Paper Q, diagonal, for x = [z, ż, φ, φ̇, θ, θ̇] in m, m/s, deg, deg/s, deg, deg/s.
PAPER_Q_DEG = (500.0, 30.0, 20.0, 10.0, 50.0, 30.0)
#: Paper R, diagonal, for u = [port, stbd, tail] in deg.
PAPER_R_DEG = (11.0, 11.0, 19.0)
#: Controller sample time [s] (50 Hz, paper §V-A).
SAMPLE_TIME = 0.02
#: Scheduling grid [m/s] (the reference's 0.5, 1.0, …, 5.0).
DEFAULT_SPEEDS = tuple(0.5 * k for k in range(1, 11))
#: Delay between a sensor sample and the controller reading it in the co-simulation (one base step) [s].
SENSOR_DELAY = 0.005

# -- outer loop and reference shaping (ours; docs/CONTROLLERS.md) -----------------
#: Required phase margin of the altitude loop [deg] (45° plus 5° for the unmodelled nonlinearity).
PHASE_MARGIN = 50.0
#: Required gain margin of the altitude loop [dB].
GAIN_MARGIN = 6.0
#: Crossover frequency / PI zero frequency (k_p/k_i·ω_c).
INTEGRAL_RATIO = 4.0
#: Largest pitch the reference asks for [rad] (paper: rotations within ±5°; 0.6° left for regulation).
PITCH_REFERENCE_LIMIT = 4.4 * DEG
#: Pitch-reference rate limit per unit speed [rad/s per m/s], at most :data:`PITCH_RATE_LIMIT`.
PITCH_RATE_PER_SPEED = 2.0 * DEG
PITCH_RATE_LIMIT = 10.0 * DEG
#: Rate limit of the flap reference [rad/s] (the servos' top rate is 12 °/s).
FLAP_REFERENCE_RATE = 10.0 * DEG
#: Natural frequency of the critically damped second-order depth-rate reference prefilter, in units of the
#: servos' bandwidth 1/τ_s: a faster reference only passes sensor noise (above all the sonar's) to flap
#: commands the servos cannot follow; at 16 rad/s the default sensor noise made the flaps travel 1.9x as far
#: on a settled flat, 3.45 against 2.37 rad over the ledges course (docs/CONTROLLERS.md).
#: :data:`PREFILTER_BANDWIDTH` [rad/s] follows from it.
PREFILTER_SERVO_RATIO = 5.0
#: Time constant of each of the two first-order stages of the seabed-rate estimator [s].
SEABED_FILTER_TIME = 0.15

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


#: Natural frequency of the depth-rate reference prefilter [rad/s] (11.7 with the reference servo data).
PREFILTER_BANDWIDTH = PREFILTER_SERVO_RATIO / servo_time_constant()


def discretise(A, B, sample_time=SAMPLE_TIME):
    """Zero-order-hold discretisation ``(Φ, Γ)`` of ``ẋ = A x + B u``."""
    n, m = B.shape
    sys = control.c2d(control.ss(A, B, np.eye(n), np.zeros((n, m))), sample_time, method="zoh")
    return np.asarray(sys.A), np.asarray(sys.B)


def design_model(U, sample_time=SAMPLE_TIME, tau=None, params=None, matrices=None):
    """Sampled design model ``(Φ, Γ)``, state ``[x (6), δ (3), d (3)]``, input u (3).

    Over a step the servo rate r = (d − δ)/τ_s is constant (the duty is held
    between updates), so δ ramps: the vehicle is discretised exactly for a
    ramping δ. d is the command the servos act on, the controller's previous
    output (one step of transport delay): d[k+1] = u[k].

    Parameters
    ----------
    U : float
        Flow speed [m/s].
    sample_time : float
        Controller period [s] (= the servos' duty update period).
    tau : float, optional
        Servo time constant [s]; default :func:`servo_time_constant`.
    params : VehicleParameters, optional
        Vehicle parameters for the linearisation.
    matrices : tuple of ndarray, optional
        ``(A, B)`` of another plant (e.g. the reference's, in its own units) instead of the linearisation.
    """
    tau = servo_time_constant() if tau is None else tau
    Ts = sample_time
    A, B = linearise(U, params) if matrices is None else (np.asarray(matrices[0]), np.asarray(matrices[1]))
    M = np.zeros((12, 12))  # [x, δ, r]: ẋ = A x + B δ, δ̇ = r, ṙ = 0
    M[:6, :6] = A
    M[:6, 6:9] = B
    M[6:9, 9:12] = np.eye(3)
    E = expm(M * Ts)
    Pxx, Pxd, Gxr = E[:6, :6], E[:6, 6:9], E[:6, 9:12]
    Phi = np.zeros((12, 12))
    Phi[:6, :6] = Pxx
    Phi[:6, 6:9] = Pxd - Gxr / tau
    Phi[:6, 9:12] = Gxr / tau
    Phi[6:9, 6:9] = np.eye(3) * (1.0 - Ts / tau)
    Phi[6:9, 9:12] = np.eye(3) * (Ts / tau)
    Gamma = np.zeros((12, 3))
    Gamma[9:12, :] = np.eye(3)
    return Phi, Gamma


def inner_gain(U, Q=None, R=None, sample_time=SAMPLE_TIME, tau=None, params=None):
    """The inner-loop LQR gain at one flow speed.

    Returns
    -------
    ndarray, shape (3, 12)
        ``[K | K_δ | K_d]`` for u = −K x̃ − K_δ δ̃ − K_d d̃ (SI: rad per m, m/s,
        rad, rad/s; rad/rad), from ``control.dlqr`` on :func:`design_model`
        with Q (default the paper's) on x, 0 on δ and d, R on u.
    """
    Q0, R0 = weights_si()
    Q = Q0 if Q is None else Q
    R = R0 if R is None else R
    Q_a = np.zeros((12, 12))
    Q_a[:6, :6] = Q
    K, _, _ = control.dlqr(*design_model(U, sample_time, tau, params), Q_a, R)
    return np.asarray(K)


def steady_state_map(U, Q=None, R=None, params=None):
    """The cheapest steady flight at depth rate ż = 1 m/s: ``(N_θ [rad per m/s], N_u [rad per m/s])``.

    Minimises ``Q_θ θ² + uᵀ R u`` over (θ, u) subject to ż̈ = φ̈ = θ̈ = 0 at
    ż = 1 m/s, φ = φ̇ = θ̇ = 0 in the linearisation (linear, so it scales with ż).
    """
    Q0, R0 = weights_si()
    Q = Q0 if Q is None else Q
    R = R0 if R is None else R
    A, B = linearise(U, params)
    rows = [1, 3, 5]
    Ay = np.column_stack([A[rows, 4], B[rows, :]])
    b = -A[rows, 1]
    Wi = np.linalg.inv(np.diag([Q[4, 4], R[0, 0], R[1, 1], R[2, 2]]))
    y = Wi @ Ay.T @ np.linalg.solve(Ay @ Wi @ Ay.T, b)
    return float(y[0]), y[1:].copy()


def pitch_rate_limit(U):
    """Rate limit of the pitch reference at speed U [rad/s]: min(:data:`PITCH_RATE_PER_SPEED`·U, :data:`PITCH_RATE_LIMIT`)."""
    return min(PITCH_RATE_PER_SPEED * U, PITCH_RATE_LIMIT)


def reference_limits(U, N_theta, N_u):
    """Limits of the depth-rate reference at speed U: ``(ż_max [m/s], ż̈_max [m/s²])``.

    ż_max: the depth rate flown at the pitch :data:`PITCH_REFERENCE_LIMIT`;
    ż̈_max: the pitch reference changes at most :func:`pitch_rate_limit` and every
    flap reference at most :data:`FLAP_REFERENCE_RATE`. (The run-time core
    computes the same from the table.)
    """
    z_dot_max = PITCH_REFERENCE_LIMIT / abs(N_theta)
    z_ddot_max = min(pitch_rate_limit(U) / abs(N_theta), FLAP_REFERENCE_RATE / float(np.max(np.abs(N_u))))
    return z_dot_max, z_ddot_max


def loop_plant(U, K=None, N=None, sample_time=SAMPLE_TIME, tau=None, params=None, prefilter_bandwidth=None):
    """The outer loop's plant: depth z per depth-rate command ż_c, inner loop closed (discrete ss).

    Exactly the run-time equations of :class:`seavis_core.lqr.LQRController`
    without limits: prefilter ρ_k = ρ + Ts (ω_r² (ż_c − s) − 2 ω_r ρ), s_k = s + Ts ρ_k,
    references θ_r = N_θ s_k, θ̇_r = N_θ ρ_k, u_r = N_u s_k, servo-lead feedforward
    u_ff = N_u (s_k + (τ_s + Ts) ρ_k), and u = u_ff − K[ζ, ż − s_k, φ, φ̇, θ − θ_r, θ̇ − θ̇_r]
    − K_δ (δ − u_r) − K_d (d − u_ff,prev), ζ ← ζ + Ts (ż − s_k).
    State ``[X (12), ζ, s, ρ, u_ff,prev (3)]``; output z.
    """
    Ts = sample_time
    tau = servo_time_constant() if tau is None else tau
    w = PREFILTER_BANDWIDTH if prefilter_bandwidth is None else prefilter_bandwidth
    K = inner_gain(U, sample_time=sample_time, tau=tau, params=params) if K is None else np.asarray(K)
    N_theta, N_u = steady_state_map(U, params=params) if N is None else N
    N_u = np.asarray(N_u, dtype=float)
    Phi, Gamma = design_model(U, sample_time, tau, params)
    lead = tau + Ts
    n = 18  # X (0..11), ζ (12), s (13), ρ (14), u_ff,prev (15..17); input c (column 18)
    m = n + 1
    rho = np.zeros(m)
    rho[13], rho[14], rho[18] = -Ts * w * w, 1.0 - 2.0 * Ts * w, Ts * w * w
    s_k = np.zeros(m)
    s_k[13] = 1.0
    s_k = s_k + Ts * rho
    u_ff = np.outer(N_u, s_k + lead * rho)  # 3 × m
    u_r = np.outer(N_u, s_k)
    X = np.zeros((12, m))
    X[:, :12] = np.eye(12)
    zeta = np.zeros(m)
    zeta[12] = 1.0
    x_err = np.vstack([zeta, X[1] - s_k, X[2], X[3], X[4] - N_theta * s_k, X[5] - N_theta * rho])
    d_err = X[9:12] - np.hstack([np.zeros((3, 15)), np.eye(3), np.zeros((3, 1))])
    u = u_ff - K[:, :6] @ x_err - K[:, 6:9] @ (X[6:9] - u_r) - K[:, 9:12] @ d_err
    F = np.zeros((n, m))
    F[:12] = Phi @ X + Gamma @ u
    F[12] = zeta + Ts * (X[1] - s_k)
    F[13] = s_k
    F[14] = rho
    F[15:18] = u_ff
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    return control.ss(F[:, :n], F[:, n:], C, np.zeros((1, 1)), Ts)


def _frequency_response(system, omega):
    response = control.frequency_response(system, omega)
    data = response.frdata if hasattr(response, "frdata") else response.fresp
    return np.asarray(data)[0, 0]


def loop_shape(plant, phase_margin=PHASE_MARGIN, gain_margin=GAIN_MARGIN, ratio=INTEGRAL_RATIO,
               delay=SENSOR_DELAY, omega=None):
    """Outer PI gains by loop shaping.

    The controller is ż_c = −k_p e − k_i ξ, ξ[k+1] = ξ[k] + Ts e[k], i.e.
    C(z) = k_p (1 + ω_i Ts/(z − 1)) with ω_i = ω_c/``ratio``. For every
    candidate crossover ω_c on a log grid, k_p makes |L(ω_c)| = 1 for
    L = C·P·e^{−jω·delay}; the result is the largest ω_c whose loop crosses 0 dB
    once and has at least ``phase_margin`` and ``gain_margin``.

    Returns
    -------
    dict
        ``crossover`` [rad/s], ``k_p`` [1/s], ``k_i`` [1/s²], ``phase_margin`` [deg],
        ``gain_margin`` [dB] (inf if the phase never reaches −180°).
    """
    Ts = plant.dt
    omega = np.logspace(-2, math.log10(0.9 * math.pi / Ts), 800) if omega is None else omega
    h = _frequency_response(plant, omega)
    plant_mag = np.abs(h)
    # The plant's phase from −90° (its integrator) on, continuous, plus the sensor delay.
    plant_phase = np.unwrap(np.angle(h)) - omega * delay
    z = np.exp(1j * omega * Ts)
    best = None
    for i, wc in enumerate(omega):
        pi_factor = 1.0 + (wc / ratio) * Ts / (z - 1.0)  # real part > 0: its angle needs no unwrapping
        mag = plant_mag * np.abs(pi_factor)
        k_p = 1.0 / mag[i]
        mag = k_p * mag
        if np.any(mag[:i] < 1.0) or np.any(mag[i + 1:] > 1.0):
            continue
        phase = plant_phase + np.angle(pi_factor)
        pm = 180.0 + math.degrees(phase[i])
        below = np.nonzero(phase < -math.pi)[0]
        gm = -20.0 * math.log10(mag[below[0]]) if len(below) else math.inf
        if pm >= phase_margin and gm >= gain_margin:
            best = {"crossover": float(wc), "k_p": float(k_p), "k_i": float(k_p * wc / ratio),
                    "phase_margin": float(pm), "gain_margin": float(gm)}
    if best is None:
        raise ValueError("loop_shape: no crossover meets the margins")
    return best


def closed_loop_poles(U, K, N, k_p, k_i, sample_time=SAMPLE_TIME, tau=None, params=None):
    """Eigenvalues (z-plane) of the whole sampled loop: inner LQR, reference path and outer PI, linear."""
    plant = loop_plant(U, K, N, sample_time, tau, params)
    A, B, C = np.asarray(plant.A), np.asarray(plant.B), np.asarray(plant.C)
    n = A.shape[0]
    # ż_c = −k_p z − k_i ξ;  ξ[k+1] = ξ[k] + Ts z[k]
    F = np.zeros((n + 1, n + 1))
    F[:n, :n] = A - k_p * B @ C
    F[:n, n] = -k_i * B[:, 0]
    F[n, :n] = sample_time * C[0]
    F[n, n] = 1.0
    return np.linalg.eigvals(F)


def inner_bandwidth(U, K=None, N=None, sample_time=SAMPLE_TIME):
    """−3 dB bandwidth [rad/s] of the depth rate ż per command ż_c with the inner loop closed."""
    plant = loop_plant(U, K, N, sample_time)
    rate = control.ss(plant.A, plant.B, np.eye(plant.A.shape[0])[1:2], np.zeros((1, 1)), sample_time)
    omega = np.logspace(-2, math.log10(0.9 * math.pi / sample_time), 800)
    mag = np.abs(_frequency_response(rate, omega))
    return float(omega[np.argmax(mag < 1.0 / math.sqrt(2.0))])


def paper_continuous_gain(U, params=None):
    """The literal reading, for comparison only: ``control.lqr(A, B, Q, R)`` (3×6), no servo, no delay."""
    A, B = linearise(U, params)
    K, _, _ = control.lqr(A, B, *weights_si())
    return np.asarray(K)


def vehicle_only_discrete_gain(U, sample_time=SAMPLE_TIME, params=None):
    """For comparison only: ``control.dlqr`` on the ZOH model of (A, B) alone (3×6)."""
    A, B = linearise(U, params)
    K, _, _ = control.dlqr(*discretise(A, B, sample_time), *weights_si())
    return np.asarray(K)


def design_point(U, Q_deg=PAPER_Q_DEG, R_deg=PAPER_R_DEG, sample_time=SAMPLE_TIME, params=None):
    """Everything the table holds for one grid speed (dict of numpy values)."""
    Q, R = weights_si(Q_deg, R_deg)
    tau = servo_time_constant()
    K = inner_gain(U, Q, R, sample_time, tau, params)
    N_theta, N_u = steady_state_map(U, Q, R, params)
    plant = loop_plant(U, K, (N_theta, N_u), sample_time, tau, params)
    outer = loop_shape(plant)
    return {"K": K, "N_theta": N_theta, "N_u": N_u, "outer": outer}


def gain_table(speeds=DEFAULT_SPEEDS, Q_deg=PAPER_Q_DEG, R_deg=PAPER_R_DEG, sample_time=SAMPLE_TIME, params=None):
    """The scheduled design as a JSON-ready dict (format :data:`seavis_core.lqr.TABLE_FORMAT`).

    Parameters
    ----------
    speeds : sequence of float
        Strictly increasing grid speeds [m/s].
    Q_deg, R_deg : sequence of float
        Diagonal weights in the paper's degree units.
    sample_time : float
        Controller period [s].
    params : VehicleParameters, optional
        Vehicle parameters for the linearisation.
    """
    speeds = [float(s) for s in speeds]
    if any(b <= a for a, b in zip(speeds, speeds[1:])):
        raise ValueError("speeds must be strictly increasing")
    Q, R = weights_si(Q_deg, R_deg)
    points = [design_point(U, Q_deg, R_deg, sample_time, params) for U in speeds]
    return {
        "format": TABLE_FORMAT,
        "design": "inner loop: control.dlqr on the sampled vehicle linearisation + servo lag (rate held between "
                  "duty updates) + one-step command delay, state [x, delta, d], Q on x, 0 on delta and d, R on u; "
                  "reference x_r = [z_r, zdot_r, 0, 0, N_theta zdot_r, N_theta zdot_r'], u_r = N_u zdot_r "
                  "(least-cost steady state); outer loop: zdot_c = seabed_rate - k_p e - k_i int(e), PI by loop "
                  "shaping (largest crossover with the phase and gain margins); see seavis_design.lqr_design",
        "state": list(LINEAR_STATE_NAMES),
        "inputs": list(INPUT_NAMES),
        "units": {
            "state": ["m", "m/s", "rad", "rad/s", "rad", "rad/s"],
            "inputs": "rad",
            "K": "rad per state unit", "K_servo": "rad/rad", "K_delay": "rad/rad",
            "n_theta": "rad/rad (pitch per flight-path angle zdot/U)", "n_u": "rad/rad",
            "k_p": "1/s", "k_i": "1/s2", "pitch_reference_limit": "rad", "pitch_rate_limit": "rad/s",
            "flap_reference_rate": "rad/s",
            "crossover": "rad/s", "phase_margin": "deg", "gain_margin": "dB",
            "speeds": "m/s", "sample_time": "s", "servo_time_constant": "s",
            "prefilter_bandwidth": "rad/s", "seabed_filter_time": "s",
            "Q_deg": "paper units: m, m/s, deg, deg/s, deg, deg/s", "R_deg": "paper units: deg",
            "Q_si": "SI", "R_si": "SI",
        },
        "speeds": speeds,
        "K": [p["K"][:, :6].tolist() for p in points],
        "K_servo": [p["K"][:, 6:9].tolist() for p in points],
        "K_delay": [p["K"][:, 9:12].tolist() for p in points],
        "n_theta": [p["N_theta"] * U for p, U in zip(points, speeds)],
        "n_u": [(p["N_u"] * U).tolist() for p, U in zip(points, speeds)],
        "k_p": [p["outer"]["k_p"] for p in points],
        "k_i": [p["outer"]["k_i"] for p in points],
        "pitch_rate_limit": [pitch_rate_limit(U) for U in speeds],
        "crossover": [p["outer"]["crossover"] for p in points],
        "phase_margin": [p["outer"]["phase_margin"] for p in points],
        "gain_margin": [p["outer"]["gain_margin"] if math.isfinite(p["outer"]["gain_margin"]) else None
                        for p in points],
        "Q_deg": list(Q_deg),
        "R_deg": list(R_deg),
        "Q_si": np.diag(Q).tolist(),
        "R_si": np.diag(R).tolist(),
        "sample_time": float(sample_time),
        "servo_time_constant": float(servo_time_constant()),
        "pitch_reference_limit": PITCH_REFERENCE_LIMIT,
        "flap_reference_rate": FLAP_REFERENCE_RATE,
        "prefilter_bandwidth": PREFILTER_BANDWIDTH,
        "seabed_filter_time": SEABED_FILTER_TIME,
    }
