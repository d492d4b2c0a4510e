"""Build-time design and tuning of the PID on the reference plant, in the reference's structure (paper §V).

The reference's PID (shared/reference/README.md, "Controllers"): per channel
[altitude, roll, pitch] a PID on errors in m and degrees, the three outputs
("forces") mapped to flap angles in degrees by the reference's allocation
:data:`REFERENCE_T_DEG`, the integrator reset when the error changes sign and no
other anti-windup. It runs in the PID core (:class:`seavis_core.pid.PIDController`)
with the degree units folded into the SI table (:func:`reference_structure_table`),
no flap-angle loop (k_f = 0) and no demand limit.

Gains. The reference's own gains (:data:`REFERENCE_GAINS`) were tuned in its
simulator; on the reference plant with the servo model they are measured here
(:func:`reference_gains_result`) and recorded, not used (their sampled linear loop
is unstable: spectral radius 1.01–1.05 at 1–5 m/s). Ours are designed at every
grid speed on the sampled reference plant with the servo lag and the one-step
command delay (:func:`seavis_design.lqr_design.design_model` on
:func:`seavis_core.reference_plant.reference_matrices`, degree units): starting
from the paper LQR's gains projected on the PID's channels
(:func:`projected_gains`), the channel gains that minimise the spectral radius of
that linear loop (:func:`design_point`; the altitude I keeps the reference's I/P
ratio, roll and pitch have no I, as the reference's). SISO loop shaping, as for
the physical PID, does not apply: this plant is open-loop unstable (a real pole
at +2.8 1/s at 5 m/s from the heave–pitch coupling 2.81 U ḣ), and the pitch
channel alone never crosses 0 dB once.

Tuning (the paper's rule, :mod:`seavis_design.pid_tuning`): one scale factor s on the altitude
channel, scanned over :data:`SCALE_BRACKET` (geometric, ``pid_tuning.SCAN_POINTS``), so that the
settling time of a 0.5 m altitude-reference step at 5 m/s on flat terrain matches the paper
LQR's (design ``reference``) on the same plant within ``pid_tuning.TOLERANCE`` (relative). Band:
10 cm (:data:`seavis_design.pid_tuning.REFERENCE`). The 5 cm band of the
physical tuning cannot be used here: on this plant the paper LQR never settles
into it (the servos' dead band leaves it in a ±6.2 cm limit cycle, recorded as
``lqr_limit_cycle_m``), so no settling time exists to match; 10 cm is the
smallest round band above that cycle. The closest scale is kept; the record
says whether it matched, and the pitch objective (|θ| ≤ 5° in the run).
"""

import math
from functools import lru_cache

import numpy as np
from scipy.optimize import minimize

from seavis_core.controller_parameters import LQRParameters
from seavis_core.paper_lqr import PaperLQRController
from seavis_core.pid import PIDController, TABLE_FORMAT
from seavis_core.reference_plant import reference_matrices
from seavis_core.units import DEG, RAD_TO_DEG

from .lqr_design import DEFAULT_SPEEDS, SAMPLE_TIME, design_model
from .paper_lqr_design import paper_gain, paper_gain_table
from .pid_tuning import (PITCH_OBJECTIVE, REFERENCE, TUNING_DURATION, TUNING_SPEED, finite, tune_altitude_scale,
                         tuning_record)

#: The reference's allocation: flap angles [deg] per channel output [altitude, roll, pitch].
REFERENCE_T_DEG = ((-0.10, -0.357, -0.195), (-0.10, 0.357, -0.195), (-0.014, 0.0, 0.165))
#: The reference's own gains per channel [altitude, roll, pitch] (errors in m and deg): at 5 m/s, and below.
REFERENCE_GAINS = {"5 m/s": {"P": (39.0, 1.6, 94.0), "I": (3.1, 0.0, 0.0), "D": (10.9, 0.125, 0.6)},
                   "lower speeds": {"P": (40.0, 5.0, 100.0), "I": (0.0, 0.0, 0.0), "D": (4.4, 0.2, 0.6)}}
#: Altitude scale factors scanned (geometric, both ends included).
SCALE_BRACKET = (0.25, 4.0)


def reference_structure_table(speeds, T_deg, P, I, D, scale=1.0, extra=None):
    """A PID-core table (SI) for the reference's structure: errors in m and deg, T in deg, no flap loop, no limit.

    Parameters
    ----------
    speeds : sequence of float
        Grid [m/s].
    T_deg : sequence of 3×3
        Allocation per speed, flap deg per channel output.
    P, I, D : sequence of 3-sequences
        Gains per speed on [altitude (m), roll (deg), pitch (deg)] errors, in the reference's units.
    scale : float
        Factor on the altitude channel's P, I, D (recorded as ``altitude_scale``).

    Notes
    -----
    The core computes v = −(P e + I ∫e + D ė) on SI errors e = [altitude_ref − altitude, φ, θ] with
    ė = [ż, p, q] and u = T v. The reference's altitude output is up positive (f = P e + I ∫e + D ż
    climbs), ours is ``v = −f``, so T's altitude column changes sign; the angle gains take the degree
    factor (P_SI = P_deg·180/π) and T the inverse (T_SI = T_deg·π/180), so u is the reference's.
    """
    table_T, table_P, table_I, table_D = [], [], [], []
    for T, p, i, d in zip(T_deg, P, I, D):
        T = np.array(T, dtype=float) * DEG
        T[:, 0] = -T[:, 0]
        table_T.append(T.tolist())
        factor = np.array([scale, RAD_TO_DEG, RAD_TO_DEG])
        table_P.append((np.array(p) * factor).tolist())
        table_I.append((np.array(i) * factor).tolist())
        table_D.append((np.array(d) * factor).tolist())
    return {"format": TABLE_FORMAT, "plant": "reference", "channels": ["altitude", "roll", "pitch"],
            "structure": "the reference's: per channel PID on errors in m and deg, allocation T of the "
                         "reference, integrator reset on error sign change, no other anti-windup, no flap-angle "
                         "loop, no demand limit; stored in SI (angle gains times 180/pi, T times pi/180, T's "
                         "altitude column negated for the core's down-positive demand)",
            "units": {"T": "rad per channel output", "P": "channel output per m, rad", "I": "per m.s, rad.s",
                      "D": "per m/s, rad/s", "speeds": "m/s", "errors": "m, rad, rad"},
            "speeds": [float(s) for s in speeds], "T": table_T, "P": table_P, "I": table_I, "D": table_D,
            "flap_loop_gain": 0.0, "altitude_scale": float(scale), **(extra or {})}


#: Channel of each state of x = [h, ḣ, φ, φ̇, θ, θ̇]: the PID's P acts on the angle, D on its rate.
_CHANNEL_OF_STATE = (0, 0, 1, 1, 2, 2)
#: Altitude I/P ratio [1/s]: the reference's own (3.1/39 at 5 m/s); the LQR has no integrator to take it from.
INTEGRAL_RATIO = 3.1 / 39.0
#: Evaluations of the spectral-radius minimisation per grid speed (Nelder–Mead, deterministic).
MAX_EVALUATIONS = 300


@lru_cache(maxsize=None)
def _plant(U):
    """The sampled reference plant with the servo lag and the command delay at speed ``U`` (deg units)."""
    return design_model(U, matrices=tuple(np.array(m) for m in reference_matrices(U)))


def _sampled_loop(U, gains):
    """Closed-loop transition matrix (13×13) of the sampled reference plant + servo lag + delay + PID, linear.

    ``gains`` = (P_alt, I_alt, D_alt, P_roll, D_roll, P_pitch, D_pitch) in the reference's units; the
    channel outputs f = −(P x + D ẋ) (altitude: also −I ∫h), flaps u = T f [deg].
    """
    P_a, I_a, D_a, P_r, D_r, P_p, D_p = gains
    Phi, Gamma = _plant(U)
    T = np.array(REFERENCE_T_DEG)
    K = np.zeros((3, 12))
    K[0, 0], K[0, 1], K[1, 2], K[1, 3], K[2, 4], K[2, 5] = P_a, D_a, P_r, D_r, P_p, D_p
    F = np.zeros((13, 13))
    F[:12, :12] = Phi - Gamma @ T @ K
    F[:12, 12] = -(Gamma @ T[:, 0]) * I_a
    F[12, 0], F[12, 12] = SAMPLE_TIME, 1.0
    return F


def spectral_radius(U, gains):
    """Largest |z| of :func:`_sampled_loop` (< 1: the linear sampled loop is stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(_sampled_loop(U, gains)))))


def projected_gains(U, lqr_table=None):
    """The paper LQR's K(U) (design ``reference``) projected on the PID's channels: (P_a, D_a, P_r, D_r, P_p, D_p).

    Each column j of K (the flap angles per state x_j) is approximated by T's column of x_j's
    channel times one gain, in the least-squares sense: g_j = T_cᵀ K_j / |T_c|².
    """
    K, _ = paper_gain(U, "reference")
    T = np.array(REFERENCE_T_DEG)
    return tuple(float(T[:, c] @ K[:, j] / (T[:, c] @ T[:, c])) for j, c in enumerate(_CHANNEL_OF_STATE))


def design_point(U):
    """Gains at speed ``U``: the channel gains minimising the sampled loop's spectral radius (dict).

    Nelder–Mead on the logarithms of (P_a, D_a, P_r, D_r, P_p, D_p), I_a = :data:`INTEGRAL_RATIO`·P_a,
    from :func:`projected_gains`, :data:`MAX_EVALUATIONS` evaluations: the fastest-decaying linear
    loop the reference's structure gives on this plant with the servo lag and the command delay.
    """
    def full(g):
        P_a, D_a, P_r, D_r, P_p, D_p = g
        return (P_a, INTEGRAL_RATIO * P_a, D_a, P_r, D_r, P_p, D_p)

    start = np.array(projected_gains(U))
    result = minimize(lambda log_g: spectral_radius(U, full(np.exp(log_g))), np.log(start), method="Nelder-Mead",
                      options={"maxfev": MAX_EVALUATIONS, "xatol": 1e-6, "fatol": 1e-10})
    P_a, I_a, D_a, P_r, D_r, P_p, D_p = full(np.exp(result.x))
    return {"P": (P_a, P_r, P_p), "I": (I_a, 0.0, 0.0), "D": (D_a, D_r, D_p),
            "spectral_radius": spectral_radius(U, full(np.exp(result.x))),
            "start_spectral_radius": spectral_radius(U, full(start))}


def designed_table(scale, speeds=DEFAULT_SPEEDS, points=None):
    """The reference-structure table with the designed gains and altitude scale ``scale``."""
    points = points or [design_point(float(U)) for U in speeds]
    radius = [spectral_radius(U, (scale * p["P"][0], scale * p["I"][0], scale * p["D"][0], p["P"][1],
                                  p["D"][1], p["P"][2], p["D"][2])) for U, p in zip(speeds, points)]
    return reference_structure_table(speeds, [REFERENCE_T_DEG] * len(points), [p["P"] for p in points],
                                     [p["I"] for p in points], [p["D"] for p in points], scale,
                                     extra={"design_note": "gains minimising the spectral radius of the sampled "
                                                           "linear loop (reference plant, servo lag, command "
                                                           "delay) at altitude scale 1; seavis_design."
                                                           "pid_reference_design",
                                            "spectral_radius_scale_1": [p["spectral_radius"] for p in points],
                                            "spectral_radius": radius})


def paper_lqr(lqr_table=None):
    """The paper's LQR designed on the reference model (the LQR the PID is matched against)."""
    return PaperLQRController(lqr_table or paper_gain_table(),
                              LQRParameters(design="paper", design_model="reference"))


def reference_gains_result():
    """The reference's own 5 m/s gains on this plant with the servo model, in the tuning experiment (dict)."""
    gains = REFERENCE_GAINS["5 m/s"]
    # Flat in U (the run is at 5 m/s once the controller is on): the grid only has to cover enable_speed.
    table = reference_structure_table([0.5, TUNING_SPEED], [REFERENCE_T_DEG] * 2, [gains["P"]] * 2,
                                      [gains["I"]] * 2, [gains["D"]] * 2)
    settling, pitch, result = REFERENCE.measure(PIDController(table))
    late = result.time > TUNING_DURATION - 5.0
    return {"gains": gains, "settling_time_s": finite(settling), "max_abs_pitch_rad": pitch,
            "final_max_abs_error_m": float(np.max(np.abs(result.altitude_error[late]))),
            "holds_the_vehicle": bool(math.isfinite(settling) and pitch <= PITCH_OBJECTIVE)}


def tune(speeds=DEFAULT_SPEEDS, lqr_table=None):
    """The paper's rule (:func:`seavis_design.pid_tuning.tune_altitude_scale`) against the paper's LQR, this plant.

    Returns
    -------
    dict
        The table (:func:`designed_table`) with ``"tuning"``: the record of what was matched.
    """
    points = [design_point(float(U)) for U in speeds]
    tuning = tune_altitude_scale(REFERENCE, paper_lqr(lqr_table), lambda scale: designed_table(scale, speeds, points),
                                 SCALE_BRACKET)
    lqr = tuning.lqr
    limit_cycle = float(np.max(np.abs(lqr.result.altitude_error[lqr.result.time > TUNING_DURATION - 10.0])))
    best, (lo, hi) = tuning.best, SCALE_BRACKET
    reason = ""
    if not tuning.matched:
        reason = (f"closest scale {best.scale:.3g} of {lo:g}..{hi:g} settles in {best.settling_time:.2f} s against "
                  f"the LQR's {tuning.target:.2f} s")
    elif not best.max_abs_pitch <= PITCH_OBJECTIVE:
        reason = f"matched, but the pitch reaches {best.max_abs_pitch / DEG:.1f} deg (objective 5 deg)"
    table = best.table
    table["tuning"] = tuning_record(tuning, "paper LQR as written, design_model reference", reason, after_pitch={
        "band_note": "not the 5 cm band of the physical tuning: on this plant the paper LQR stays in a limit "
                     "cycle (lqr_limit_cycle_m, max |error| over the last 10 s) from the servos' dead band, so "
                     "its 5 cm settling time (lqr_settling_time_5cm_s) is where the run's end falls in that cycle",
        "lqr_settling_time_5cm_s": finite(REFERENCE.settling_time(lqr.result, band=0.05)),
        "lqr_limit_cycle_m": limit_cycle,
    }, after_scan={"reference_gains": reference_gains_result()})
    return table
