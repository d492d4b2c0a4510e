"""Build-time design and tuning of the scheduled PID baseline (paper §V), reproducible.

Allocation. The flap effectiveness on the accelerations [z̈, φ̈, θ̈] are the rows
1, 3, 5 of our B(U) (:func:`seavis_design.linearise.linearise`); T(U) is their
inverse (square and well conditioned, so the pseudo-inverse is the inverse):
a demand v = [z̈, φ̈, θ̈] becomes the flap demands T(U) v. At 5 m/s a pure roll
demand gives antisymmetric forward flaps and no tail, a pure pitch demand
mostly tail (see tests/test_pid.py and docs/CONTROLLERS.md for T).

Flap-angle loop. u = (1 + k_f)·T v − k_f·δ_meas (flap angles: servo model or Hall sensors), with
:data:`FLAP_LOOP_GAIN`: the discrete loop servo + one-step command delay +
this gain has its poles at z² − (1 − a)z + a·k_f = 0, a = Ts/τ_s; k_f = 8 puts
them at damping 0.59, time constant 0.04 s (:func:`flap_loop_poles`). Without
it the 0.2° servo dead band leaves the pitch uncontrolled (module doc of
:mod:`seavis_core.pid`).

Gains (acceleration units: P [1/s²], I [1/s³], D [1/s] per m or rad), at every
grid speed by loop shaping on the sampled design model of the LQR
(:func:`seavis_design.lqr_design.design_model`: vehicle, servo lag, command
delay) with the flap-angle loop closed and the 5 ms sensor delay:

* roll and pitch: PD (derivative on the measured rate), zero at ω_c/:data:`PD_RATIO`,
  the largest crossover ω_c with :data:`PHASE_MARGIN` and :data:`GAIN_MARGIN`
  (:func:`loop_shape_pd`); no integral, as the reference's baseline;
* altitude, with roll and pitch closed: PI by the same rule as the LQR's outer
  loop (:func:`seavis_design.lqr_design.loop_shape`), D = 0 (the heave damping
  of the vehicle supplies it).

The altitude demand is limited to ±v_max(U), where the altitude channel alone
deflects the largest flap by :data:`ALTITUDE_FLAP_SHARE`, so that roll and
pitch keep authority (without it a large altitude error saturates the tail and
the pitch is lost).

Tuning (the paper's rule). One scale factor s on the altitude channel (P, I
together, all speeds) is chosen from a scan of :data:`SCALE_BRACKET` so that
the 5 cm settling time of a 0.5 m altitude-reference step at 5 m/s on flat
terrain (:mod:`seavis_design.closed_loop`, servo model, σ = 0 sensors) matches the
LQR's within :data:`TOLERANCE` (10 %, relative). The bracket's upper end 1 keeps the
loop-shaped margins; if the LQR's settling time cannot be reached inside it,
the closest scale of the scan is kept and the tuning record says so (with the
whole scan, the pitch objective |θ| ≤ 5° and the same scan continued above the
cap, ``"uncapped"``). The reference plant's PID: :mod:`seavis_design.pid_reference_design`.
"""

import math

import control
import numpy as np

from seavis_core.lqr import LQRController
from seavis_core.pid import TABLE_FORMAT, PIDController
from seavis_core.units import DEG

from . import closed_loop
from . import lqr_design
from .linearise import linearise
from .lqr_design import DEFAULT_SPEEDS, SAMPLE_TIME, SENSOR_DELAY, design_model, gain_table

#: Gain of the flap-angle loop [1].
FLAP_LOOP_GAIN = 8.0
#: Largest flap deflection the altitude channel alone may ask for [rad].
ALTITUDE_FLAP_SHARE = 10.0 * DEG
#: Largest steady pitch the altitude channel alone may cause [rad] (the LQR's pitch-reference limit).
PITCH_LIMIT = lqr_design.PITCH_REFERENCE_LIMIT
#: The paper's attitude objective: rotations within ±5° [rad] (recorded by the tuning, not imposed).
PITCH_OBJECTIVE = 5.0 * DEG
#: Loop-shaping requirements of every channel: phase margin [deg], gain margin [dB].
PHASE_MARGIN = 50.0
GAIN_MARGIN = 6.0
#: Roll/pitch PD: crossover / zero frequency.
PD_RATIO = 2.0
#: Tuning experiment: speed [m/s], step [m] of the altitude reference at t = STEP_TIME [s], band [m].
TUNING_SPEED = 5.0
TUNING_STEP = 0.5
STEP_TIME = 5.0
SETTLING_BAND = 0.05
TUNING_DURATION = 30.0
#: The paper's rule: the PID's settling time within this fraction of the LQR's.
TOLERANCE = 0.10
#: Range of the altitude scale factor scanned by :func:`tune`.
SCALE_BRACKET = (0.25, 1.0)
#: Scales tried by :func:`tune`, geometrically spaced over the bracket.
SCAN_POINTS = 25
#: Scales tried above the bracket for the ``"uncapped"`` record (same spacing: up to 1.0·4^(12/24) = 2).
UNCAPPED_POINTS = 12


def allocation(U, params=None):
    """T(U) (3×3): flap deflections [rad] per acceleration demand [z̈ m/s², φ̈ rad/s², θ̈ rad/s²]."""
    _, B = linearise(U, params)
    return np.linalg.inv(B[[1, 3, 5], :])


def flap_loop_poles(gain=FLAP_LOOP_GAIN, sample_time=SAMPLE_TIME):
    """z-plane poles of one flap under the flap-angle loop (linear servo range, one-step delay)."""
    a = sample_time / lqr_design.servo_time_constant()
    return np.roots([1.0, -(1.0 - a), a * gain])


def _boosted_model(U, params=None):
    """Design model with the flap-angle loop closed: input = flap demand T v (rad)."""
    Phi, Gamma = design_model(U, params=params)
    C_delta = np.zeros((3, 12))
    C_delta[:, 6:9] = np.eye(3)
    return Phi - Gamma @ (FLAP_LOOP_GAIN * C_delta), Gamma * (1.0 + FLAP_LOOP_GAIN)


def frequency_response(A, B, C, omega, sample_time=SAMPLE_TIME):
    """Frequency response C (zI − A)⁻¹ B of a single-input system at ``omega`` (rows: outputs)."""
    n = A.shape[0]
    out = np.empty((C.shape[0], len(omega)), dtype=complex)
    for k, w in enumerate(omega):
        out[:, k] = C @ np.linalg.solve(np.exp(1j * w * sample_time) * np.eye(n) - A, B)
    return out


def loop_shape_pd(position, rate, omega, ratio=PD_RATIO, phase_margin=PHASE_MARGIN, gain_margin=GAIN_MARGIN,
                  delay=SENSOR_DELAY):
    """PD gains by loop shaping: v = −(P y + D ẏ) on a plant with responses ``position`` (y/v) and ``rate`` (ẏ/v).

    For each candidate crossover ω_c: P = D·ω_c/``ratio``, D makes |L(ω_c)| = 1
    with L = (P·position + D·rate)·e^{−jω·delay}; the result is the largest ω_c
    whose loop crosses 0 dB once with the margins.

    Returns
    -------
    dict
        ``crossover`` [rad/s], ``P``, ``D``, ``phase_margin`` [deg], ``gain_margin`` [dB].
    """
    best = None
    lag = np.exp(-1j * omega * delay)
    for i, wc in enumerate(omega):
        base = (wc / ratio * position + rate) * lag
        D = 1.0 / abs(base[i])
        mag = D * np.abs(base)
        if np.any(mag[:i] < 1.0) or np.any(mag[i + 1:] > 1.0):
            continue
        phase = np.unwrap(np.angle(base))
        pm = 180.0 + math.degrees(phase[i])
        below = np.nonzero(phase[i:] < -math.pi)[0]
        gm = -20.0 * math.log10(mag[i + below[0]]) if len(below) else math.inf
        if pm >= phase_margin and gm >= gain_margin:
            best = {"crossover": float(wc), "P": float(D * wc / ratio), "D": float(D),
                    "phase_margin": float(pm), "gain_margin": float(gm)}
    if best is None:
        raise ValueError("loop_shape_pd: no crossover meets the margins")
    return best


def design_point(U, params=None):
    """Loop-shaped gains at one speed: ``{"T", "roll", "pitch", "altitude", "demand_limit"}``."""
    T = allocation(U, params)
    Phi, Gamma = _boosted_model(U, params)
    omega = np.logspace(-2, math.log10(0.9 * math.pi / SAMPLE_TIME), 500)
    channels = {}
    for name, column, angle in (("roll", 1, 2), ("pitch", 2, 4)):
        C = np.zeros((2, 12))
        C[0, angle] = C[1, angle + 1] = 1.0
        H = frequency_response(Phi, Gamma @ T[:, column], C, omega)
        channels[name] = loop_shape_pd(H[0], H[1], omega)
    K = np.zeros((3, 12))
    K[1, 2], K[1, 3] = channels["roll"]["P"], channels["roll"]["D"]
    K[2, 4], K[2, 5] = channels["pitch"]["P"], channels["pitch"]["D"]
    closed = Phi - Gamma @ T @ K
    C = np.zeros((1, 12))
    C[0, 0] = 1.0
    plant = control.ss(closed, (Gamma @ T[:, 0])[:, None], C, np.zeros((1, 1)), SAMPLE_TIME)
    channels["altitude"] = lqr_design.loop_shape(plant)
    channels["T"] = T
    # Steady pitch per unit altitude demand with roll and pitch closed (z, the one integrator, left out).
    keep = list(range(1, 12))
    b = (Gamma @ T[:, 0])[keep]
    steady = np.linalg.solve(np.eye(11) - closed[np.ix_(keep, keep)], b)
    channels["pitch_per_demand"] = float(steady[3])  # θ is state 4 of the 12, index 3 without z
    channels["demand_limit"] = float(min(ALTITUDE_FLAP_SHARE / np.max(np.abs(T[:, 0])),
                                         PITCH_LIMIT / abs(channels["pitch_per_demand"])))
    return channels


def pid_table(scale, speeds=DEFAULT_SPEEDS, points=None, params=None):
    """The PID table (JSON-ready dict) for altitude scale factor ``scale``."""
    speeds = [float(s) for s in speeds]
    points = points or [design_point(U, params) for U in speeds]
    T_list, P_list, I_list, D_list = [], [], [], []
    for point in points:
        alt, roll, pitch = point["altitude"], point["roll"], point["pitch"]
        T_list.append(point["T"].tolist())
        P_list.append([scale * alt["k_p"], roll["P"], pitch["P"]])
        I_list.append([scale * alt["k_i"], 0.0, 0.0])
        D_list.append([0.0, roll["D"], pitch["D"]])
    return {
        "format": TABLE_FORMAT,
        "channels": ["altitude", "roll", "pitch"],
        "units": {"T": "rad per (m/s2, rad/s2, rad/s2)", "P": "1/s2", "I": "1/s3", "D": "1/s",
                  "speeds": "m/s", "errors": "m, rad, rad", "demand_limit": "m/s2", "flap_loop_gain": "1",
                  "crossover": "rad/s", "phase_margin": "deg", "gain_margin": "dB"},
        "speeds": speeds,
        "T": T_list, "P": P_list, "I": I_list, "D": D_list,
        "demand_limit": [p["demand_limit"] for p in points],
        "flap_loop_gain": FLAP_LOOP_GAIN,
        "altitude_scale": float(scale),
        # Margins of the loop-shaped gains themselves (altitude scale 1), before the tuning scale.
        "loop_shaping_note": "margins of the loop-shaped gains at altitude scale 1, before altitude_scale",
        "loop_shaping": {name: {key: [p[name][key] if math.isfinite(p[name][key]) else None for p in points]
                                for key in ("crossover", "phase_margin", "gain_margin")}
                         for name in ("altitude", "roll", "pitch")},
    }


def tuning_run(controller):
    """The tuning experiment (0.5 m reference step at 5 m/s, flat seabed): ``(5 cm settling time [s], max |θ| [rad])``."""
    result = closed_loop.simulate(controller, TUNING_DURATION, speed=closed_loop.ramp_speed(TUNING_SPEED),
                                  altitude_ref=closed_loop.step_reference(1.0, STEP_TIME, TUNING_STEP),
                                  sensors=closed_loop.exact_sensors())
    return (closed_loop.settling_time(result.time, result.altitude_error, 0.0, SETTLING_BAND, STEP_TIME),
            float(np.max(np.abs(result.theta))))


def step_settling_time(controller):
    """5 cm settling time [s] of the tuning experiment (see :func:`tuning_run`)."""
    return tuning_run(controller)[0]


def _finite(value):
    return value if math.isfinite(value) else None


def tune(speeds=DEFAULT_SPEEDS, params=None, scan_points=SCAN_POINTS, lqr_table=None):
    """Scan the altitude scale for the PID settling time closest to the LQR's.

    A scan, not a bisection: the settling time is not monotonic in the scale
    (past ~0.6 the step overshoots the 5 cm band and settles later), so a
    bisection can stop on the wrong side of the best scale. The same scan is
    continued above the bracket's upper end (``"uncapped"``: the loop-shaped
    margins no longer hold there) to show what removing that bound would give.

    Returns
    -------
    dict
        The PID table, with ``"tuning"``: both settling times [s], the rule's relative tolerance,
        whether they match, the pitch objective, and the uncapped scan.
    """
    lqr_table = lqr_table or gain_table(speeds, params=params)
    target, lqr_pitch = tuning_run(LQRController(lqr_table))
    points = [design_point(float(U), params) for U in speeds]
    lo, hi = SCALE_BRACKET
    scan = []
    for k in range(scan_points):
        scale = lo * (hi / lo) ** (k / (scan_points - 1))  # geometric grid, both ends included
        table = pid_table(scale, speeds, points, params)
        settling, pitch = tuning_run(PIDController(table))
        scan.append((abs(settling - target), scale, table, settling, pitch))
    miss, scale, table, achieved, pitch = min(scan, key=lambda entry: entry[:2])  # closest; gentler on a tie
    matched = bool(math.isfinite(achieved) and miss <= TOLERANCE * target)
    ratio = (hi / lo) ** (1.0 / (scan_points - 1))
    uncapped = []
    for k in range(1, UNCAPPED_POINTS + 1):
        up = hi * ratio ** k
        settling, up_pitch = tuning_run(PIDController(pid_table(up, speeds, points, params)))
        uncapped.append((abs(settling - target), up, settling, up_pitch))
    u_miss, u_scale, u_settling, u_pitch = min(uncapped + [(miss, scale, achieved, pitch)], key=lambda e: e[:2])
    reason = ""
    if not matched:
        faster = [st for _, _, st, _ in uncapped if math.isfinite(st)]
        reason = (f"no altitude scale in {lo:g}..{hi:g} (the cap keeps the loop-shaped 50 deg / 6 dB margins) "
                  f"matches: the closest, {scale:.3g}, settles in {achieved:.2f} s against the LQR's "
                  f"{target:.2f} s; above the cap (to {uncapped[-1][1]:.3g}) the altitude demand limit makes "
                  f"the step overshoot the band and settle later"
                  + (f" ({min(faster):.2f} s at best)" if faster else "")
                  + "; the demand limit and the flap-angle loop (the structure) set the pace")
    table["tuning"] = {
        "rule": "PID settling time within tolerance (relative) of the LQR's, same plant, same experiment",
        "plant": "physical", "lqr": "cascaded servo-aware LQR (design cascaded)",
        "experiment": f"{TUNING_STEP} m altitude-reference step at t = {STEP_TIME} s, {TUNING_SPEED} m/s, "
                      f"flat seabed, {SETTLING_BAND} m band, servo model, exact sensors",
        "speed_m_s": TUNING_SPEED, "step_m": TUNING_STEP, "band_m": SETTLING_BAND, "tolerance": TOLERANCE,
        "lqr_settling_time_s": target, "pid_settling_time_s": _finite(achieved), "matched": matched,
        "altitude_scale": scale, "bracket": list(SCALE_BRACKET),
        "max_abs_pitch_rad": pitch, "pitch_objective_rad": PITCH_OBJECTIVE,
        "pitch_within_objective": bool(pitch <= PITCH_OBJECTIVE), "lqr_max_abs_pitch_rad": lqr_pitch,
        "structure_limited": not matched, "reason": reason,
        "scan": [[round(sc, 6), round(st, 6) if math.isfinite(st) else None, round(pi, 6)]
                 for _, sc, _, st, pi in scan],
        "scan_columns": ["altitude_scale", "pid_settling_time_s", "max_abs_pitch_rad"],
        "uncapped": {"scale": u_scale, "pid_settling_time_s": _finite(u_settling),
                     "matched": bool(math.isfinite(u_settling) and u_miss <= TOLERANCE * target),
                     "max_abs_pitch_rad": u_pitch, "pitch_within_objective": bool(u_pitch <= PITCH_OBJECTIVE),
                     "scan": [[round(sc, 6), round(st, 6) if math.isfinite(st) else None, round(pi, 6)]
                              for _, sc, st, pi in uncapped]},
    }
    return table
