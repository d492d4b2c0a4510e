"""Build-time design and tuning of the scheduled PID baseline (paper §V), reproducible.

Allocation. The flap effectiveness on the accelerations [z̈, φ̈, θ̈] are the rows
1, 3, 5 of our B(U) (:func:`seavis_core.linearise.linearise`); T(U) is their
inverse (square and well conditioned, so the pseudo-inverse is the inverse):
a demand v = [z̈, φ̈, θ̈] becomes the flaps u = T(U) v. At 5 m/s a pure roll
demand gives antisymmetric forward flaps and no tail, a pure pitch demand
mostly tail (see tests/test_pid.py and docs/CONTROLLERS.md for T).

Gains (acceleration units: P [1/s²], I [1/s³], D [1/s] per m or rad). At every
grid speed they are read off the shipped LQR (:mod:`seavis_core.lqr_design`):
the LQR's servo feedback is folded in statically, K_eq = (I + K_δ)⁻¹ [K | K_i],
mapped to demand space G = B_eff K_eq, and each channel keeps its own diagonal
terms (altitude: G[z], G[ż], G[ξ]; roll: G[φ], G[φ̇]; pitch: G[θ̇]) — the PID
cannot have the LQR's cross terms. Two exceptions, found by closed-loop
simulation: the LQR uses pitch to change depth, so its pitch-angle term is
near zero or negative at speed, and a decoupled PID needs a restoring pitch
P instead; it is set to :data:`PITCH_STIFFNESS_FRACTION` of the vehicle's own
pitch stiffness −A(U)[θ̈, θ] (∝ U²). The integral terms of roll and pitch are
0, as in the reference's baseline.

Tuning. One scale factor s on the altitude channel (P, I, D together, all
speeds) is found by bisection so that the 5 cm settling time of a 0.5 m
altitude-reference step at 5 m/s on flat terrain (:mod:`seavis_core.closed_loop`,
servo model included) matches the LQR's within :data:`SETTLING_TOLERANCE`.
"""

import json
from pathlib import Path

import numpy as np

from . import closed_loop
from .linearise import linearise
from .lqr import LQRController
from .lqr_design import DEFAULT_SPEEDS, gain_table
from .pid import TABLE_FORMAT, PIDController

#: Pitch P as a fraction of the vehicle's pitch stiffness −A[θ̈, θ] (found by simulation, see module doc).
PITCH_STIFFNESS_FRACTION = 0.4
#: Tuning experiment: speed [m/s], step [m] of the altitude reference at t = STEP_TIME [s], band [m].
TUNING_SPEED = 5.0
TUNING_STEP = 0.5
STEP_TIME = 5.0
SETTLING_BAND = 0.05
TUNING_DURATION = 45.0
#: Settling times of PID and LQR must agree within this [s].
SETTLING_TOLERANCE = 1.0
#: Bisection bracket for the altitude scale factor.
SCALE_BRACKET = (0.5, 1.0)


def allocation(U, params=None):
    """T(U) (3×3): flap deflections [rad] per acceleration demand [z̈ m/s², φ̈ rad/s², θ̈ rad/s²]."""
    _, B = linearise(U, params)
    return np.linalg.inv(B[[1, 3, 5], :])


def base_gains(U, lqr_table, params=None):
    """Unscaled channel gains ``(P, I, D)`` at one grid speed of ``lqr_table`` (see module doc)."""
    i = lqr_table["speeds"].index(U)
    K = np.hstack([np.array(lqr_table["K"][i]), np.array(lqr_table["K_integral"][i])[:, None]])
    K_eq = np.linalg.solve(np.eye(3) + np.array(lqr_table["K_servo"][i]), K)
    A, B = linearise(U, params)
    G = B[[1, 3, 5], :] @ K_eq  # columns: z, ż, φ, φ̇, θ, θ̇, ξ
    P = [G[0, 0], G[1, 2], -PITCH_STIFFNESS_FRACTION * A[5, 4]]
    I = [G[0, 6], 0.0, 0.0]
    D = [G[0, 1], G[1, 3], G[2, 5]]
    return P, I, D


def pid_table(scale, speeds=DEFAULT_SPEEDS, lqr_table=None, params=None):
    """The PID table (JSON-ready dict) for altitude scale factor ``scale``."""
    lqr_table = lqr_table or gain_table(speeds, params=params)
    T_list, P_list, I_list, D_list = [], [], [], []
    for U in [float(s) for s in speeds]:
        P, I, D = base_gains(U, lqr_table, params)
        P[0], I[0], D[0] = scale * P[0], scale * I[0], scale * D[0]
        T_list.append(allocation(U, params).tolist())
        P_list.append([float(v) for v in P])
        I_list.append([float(v) for v in I])
        D_list.append([float(v) for v in D])
    return {
        "format": TABLE_FORMAT,
        "channels": ["altitude", "roll", "pitch"],
        "units": {"T": "rad per (m/s2, rad/s2, rad/s2)", "P": "1/s2", "I": "1/s3", "D": "1/s",
                  "speeds": "m/s", "errors": "m, rad, rad"},
        "speeds": [float(s) for s in speeds],
        "T": T_list, "P": P_list, "I": I_list, "D": D_list,
        "altitude_scale": float(scale),
        "pitch_stiffness_fraction": PITCH_STIFFNESS_FRACTION,
    }


def step_settling_time(controller):
    """5 cm settling time [s] of the tuning experiment (0.5 m reference step at 5 m/s, flat seabed)."""
    result = closed_loop.simulate(controller, TUNING_DURATION, speed=closed_loop.ramp_speed(TUNING_SPEED),
                                  altitude_ref=closed_loop.step_reference(1.0, STEP_TIME, TUNING_STEP))
    return closed_loop.settling_time(result.time, result.altitude_error, 0.0, SETTLING_BAND, STEP_TIME)


def tune(speeds=DEFAULT_SPEEDS, params=None, iterations=12):
    """Bisect the altitude scale until the PID's settling time matches the LQR's.

    Returns
    -------
    dict
        The PID table, with ``"tuning"`` recording both settling times [s].
    """
    lqr_table = gain_table(speeds, params=params)
    target = step_settling_time(LQRController(lqr_table))
    lo, hi = SCALE_BRACKET  # settling time falls as the scale grows
    best = None
    for _ in range(iterations):
        scale = 0.5 * (lo + hi)
        table = pid_table(scale, speeds, lqr_table, params)
        achieved = step_settling_time(PIDController(table))
        if best is None or abs(achieved - target) < abs(best[1] - target):
            best = (table, achieved)
        if abs(achieved - target) <= SETTLING_TOLERANCE:
            break
        if achieved > target:
            lo = scale
        else:
            hi = scale
    table, achieved = best
    table["tuning"] = {"experiment": f"{TUNING_STEP} m altitude-reference step at t = {STEP_TIME} s, "
                                     f"{TUNING_SPEED} m/s, flat seabed, {SETTLING_BAND} m band",
                       "lqr_settling_time": target, "pid_settling_time": achieved,
                       "tolerance": SETTLING_TOLERANCE}
    return table


def write_pid_table(path, **kwargs):
    """Write :func:`tune` (``kwargs`` passed on) as JSON to ``path``; return the path."""
    path = Path(path)
    path.write_text(json.dumps(tune(**kwargs), indent=1), encoding="utf-8")
    return path
