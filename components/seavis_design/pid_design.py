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

Tuning (the paper's rule, :mod:`seavis_design.pid_tuning`). One scale factor s on the altitude
channel (P, I together, all speeds) is chosen from a scan of :data:`SCALE_BRACKET` so that
the 5 cm settling time of a 0.5 m altitude-reference step at 5 m/s on flat
terrain (:data:`seavis_design.pid_tuning.PHYSICAL`, servo model, σ = 0 sensors) matches the
cascaded LQR's within :data:`seavis_design.pid_tuning.TOLERANCE` (10 %, relative). The bracket's
upper end 1 keeps the loop-shaped margins; if the LQR's settling time cannot be reached inside it,
the closest scale of the scan is kept and the tuning record says so (with the
whole scan, the pitch objective |θ| ≤ 5° and the same scan continued above the
cap, ``"uncapped"``). The reference plant's PID: :mod:`seavis_design.pid_reference_design`.
"""

import math

import control
import numpy as np

from seavis_core.lqr import LQRController
from seavis_core.pid import TABLE_FORMAT
from seavis_core.units import DEG

from . import lqr_design
from .linearise import linearise
from .lqr_design import DEFAULT_SPEEDS, SAMPLE_TIME, SENSOR_DELAY, design_model, gain_table
from .pid_tuning import (PHYSICAL, PITCH_OBJECTIVE, SCAN_POINTS, closest, finite, matches, scan, scan_rows,
                         tune_altitude_scale, tuning_record)

#: Gain of the flap-angle loop [1].
FLAP_LOOP_GAIN = 8.0
#: Largest flap deflection the altitude channel alone may ask for [rad].
ALTITUDE_FLAP_SHARE = 10.0 * DEG
#: Largest steady pitch the altitude channel alone may cause [rad] (the LQR's pitch-reference limit).
PITCH_LIMIT = lqr_design.PITCH_REFERENCE_LIMIT
#: Loop-shaping requirements of every channel: phase margin [deg], gain margin [dB].
PHASE_MARGIN = 50.0
GAIN_MARGIN = 6.0
#: Roll/pitch PD: crossover / zero frequency.
PD_RATIO = 2.0
#: Range of the altitude scale factor scanned by :func:`tune`.
SCALE_BRACKET = (0.25, 1.0)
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


def tune(speeds=DEFAULT_SPEEDS, params=None, scan_points=SCAN_POINTS, lqr_table=None):
    """The paper's rule (:func:`seavis_design.pid_tuning.tune_altitude_scale`) against the cascaded LQR.

    The same scan is continued above the bracket's upper end (``"uncapped"``: the loop-shaped
    margins no longer hold there) to show what removing that bound would give.

    Returns
    -------
    dict
        The PID table, with ``"tuning"``: both settling times [s], the rule's relative tolerance,
        whether they match, the pitch objective, and the uncapped scan.
    """
    lqr_table = lqr_table or gain_table(speeds, params=params)
    points = [design_point(float(U), params) for U in speeds]

    def make_table(scale):
        return pid_table(scale, speeds, points, params)

    tuning = tune_altitude_scale(PHYSICAL, LQRController(lqr_table), make_table, SCALE_BRACKET, scan_points)
    lo, hi = SCALE_BRACKET
    ratio = (hi / lo) ** (1.0 / (scan_points - 1))
    uncapped = scan(PHYSICAL, make_table, [hi * ratio ** k for k in range(1, UNCAPPED_POINTS + 1)], tuning.target)
    best, beyond = tuning.best, closest(uncapped + [tuning.best])
    reason = ""
    if not tuning.matched:
        faster = [c.settling_time for c in uncapped if math.isfinite(c.settling_time)]
        reason = (f"no altitude scale in {lo:g}..{hi:g} (the cap keeps the loop-shaped 50 deg / 6 dB margins) "
                  f"matches: the closest, {best.scale:.3g}, settles in {best.settling_time:.2f} s against the "
                  f"LQR's {tuning.target:.2f} s; above the cap (to {uncapped[-1].scale:.3g}) the altitude demand "
                  f"limit makes the step overshoot the band and settle later"
                  + (f" ({min(faster):.2f} s at best)" if faster else "")
                  + "; the demand limit and the flap-angle loop (the structure) set the pace")
    table = best.table
    table["tuning"] = tuning_record(tuning, "cascaded servo-aware LQR (design cascaded)", reason, after_scan={
        "uncapped": {"scale": beyond.scale, "pid_settling_time_s": finite(beyond.settling_time),
                     "matched": matches(beyond.settling_time, tuning.target),
                     "max_abs_pitch_rad": beyond.max_abs_pitch,
                     "pitch_within_objective": bool(beyond.max_abs_pitch <= PITCH_OBJECTIVE),
                     "scan": scan_rows(uncapped)}})
    return table
