"""Sec. V-B: the quantitative claims on the nominal ledges course (runs ``ledges`` and ``ledges_pid``).

Windows are :class:`~orchestrator.seavis.paper.course.Course`'s; e is the ICD altitude error
(positive = too deep).
"""

import math

import numpy as np

from ..icd import PITCH, deflection
from .claims import (DEG, FAILS, HOLDS, angle, angle_peak, approx_verdict, bound_verdict, claim, course_of, length, ratio,
                     roll_pitch_bound)
from .course import STEADY_AFTER, Course
from .measures import max_abs, overshoot

#: The claims of this section, in the paper's order.
CLAIMS = []

TAIL = deflection("tail")
STEADY_DEFINITION = (f"max |e| over the steady flats: rows on a flat segment ≥ {STEADY_AFTER:g} s after the vehicle "
                     "entered it (the plateau after the slope and the flat after the downward ledge)")
LEDGE_DEFINITION = ("window: from entering the downward ledge (x = 69.3 m) to the end of the flat after it "
                    "(end of run at x = 107.5 m for the nominal course)")


# LQR ----------------------------------------------------------------------------------------------------------------

@claim(CLAIMS, "B-L1", "V-B LQR", "Flat terrain, steady state: depth error below 2 cm", "< 2 cm", STEADY_DEFINITION)
def _b_l1(runs):
    c = course_of(runs, "ledges")
    value = max_abs(c.e, c.steady_flats())
    return length(value), *bound_verdict(value, 0.02)


@claim(CLAIMS, "B-L2", "V-B LQR",
       "Slope: a small steady-state depth error persists, eliminated on the following flat",
       "error on slope, ≈ 0 on the flat after it",
       "mean e over the slope window (second half of the constant-gradient part, x ≈ 20.5–29.3 m) against "
       "mean |e| over the last 1 s on the plateau before the downward ledge; holds if the latter is < 2 cm "
       "and smaller than the former")
def _b_l2(runs):
    c = course_of(runs, "ledges")
    slope_error = float(np.mean(c.e[c.slope_window()]))
    end_error = float(np.mean(np.abs(c.e[c.plateau_end_window()])))
    text = f"slope {length(slope_error)}; end of plateau {length(end_error)}"
    if end_error < 0.02 and end_error < abs(slope_error):
        return text, HOLDS, ""
    return text, FAILS, ("the error on the following flat is not below 2 cm" if end_error >= 0.02
                         else "the error on the flat is not smaller than on the slope")


@claim(CLAIMS, "B-L3", "V-B LQR", "Downward ledge: maximum depth error below 2 cm", "< 2 cm",
       "max |e| in the ledge " + LEDGE_DEFINITION)
def _b_l3(runs):
    c = course_of(runs, "ledges")
    value = max_abs(c.e, c.ledge_window())
    verdict, reason = bound_verdict(value, 0.02)
    if verdict == FAILS:
        reason += ("; the 1.02 m ledge passes under the vehicle in ≈ 1 s at 5 m/s: a 2 cm peak needs ≈ 1 m/s of "
                   "heave within that second, with no preview of the seabed (the sonar looks straight down)")
    return length(value), verdict, reason


@claim(CLAIMS, "B-L4", "V-B LQR", "Roll and pitch errors below 0.20° in steady state", "< 0.20°",
       "max |φ| and max |θ| over the steady flats (as B-L1)")
def _b_l4(runs):
    c = course_of(runs, "ledges")
    return roll_pitch_bound(c, c.steady_flats(), 0.20 * DEG)


@claim(CLAIMS, "B-L5", "V-B LQR", "Downward ledge: pitch error briefly increases to 0.51°", "0.51°",
       "max |θ| in the ledge window (as B-L3)")
def _b_l5(runs):
    return angle_peak(runs, "ledges", PITCH, Course.ledge_window, approx_verdict, 0.51 * DEG)


@claim(CLAIMS, "B-L6", "V-B LQR", "Tail fin angle u3 reaches a maximum of 3°", "3°",
       "max |δ_tail| (actual servo deflection) over the run after the controller start")
def _b_l6(runs):
    return angle_peak(runs, "ledges", TAIL, Course.after_start, approx_verdict, 3.0 * DEG)


# PID ----------------------------------------------------------------------------------------------------------------

@claim(CLAIMS, "B-P1", "V-B PID", "Slope: smaller steady-state depth error than the LQR", "PID < LQR",
       "|mean e| over the slope window (as B-L2), PID against LQR", needs_match=True)
def _b_p1(runs):
    lqr, pid = course_of(runs, "ledges"), course_of(runs, "ledges_pid")
    a, b = (abs(float(np.mean(c.e[c.slope_window()]))) for c in (lqr, pid))
    return f"PID {length(b)}, LQR {length(a)}", *((HOLDS, "") if b < a else (FAILS, "PID's slope error is larger"))


@claim(CLAIMS, "B-P2", "V-B PID", "After the slope, where the terrain turns flat: 9 cm overshoot (integral windup)",
       "9 cm", "overshoot (opposite-sign excursion after the largest |e|) from the end of the slope's "
       "constant-gradient part (x = 29.3 m) to the downward ledge, the sign taken from the slope window's mean e")
def _b_p2(runs):
    c = course_of(runs, "ledges_pid")
    sign = math.copysign(1.0, float(np.mean(c.e[c.slope_window()])))
    mask = c.after_slope_window()
    value = max(0.0, float(np.max(-sign * c.e[mask])))
    return length(value), *approx_verdict(value, 0.09)


@claim(CLAIMS, "B-P3", "V-B PID", "Downward ledge: responds rapidly with an overshoot below 5 cm", "< 5 cm",
       "overshoot (opposite-sign excursion after the largest |e|) in the ledge window (as B-L3)")
def _b_p3(runs):
    c = course_of(runs, "ledges_pid")
    value, peak = overshoot(c.e, c.ledge_window())
    verdict, reason = bound_verdict(value, 0.05)
    return f"{length(value)} (peak error {length(peak)})", verdict, reason


@claim(CLAIMS, "B-P4", "V-B PID", "Roll and pitch errors below 0.2° in steady state (comparable to the LQR)",
       "< 0.2°", "max |φ| and max |θ| over the steady flats (as B-L1)")
def _b_p4(runs):
    c = course_of(runs, "ledges_pid")
    return roll_pitch_bound(c, c.steady_flats(), 0.20 * DEG)


@claim(CLAIMS, "B-P5", "V-B PID", "Downward ledge: pitch error briefly reaches 0.57°", "0.57°",
       "max |θ| in the ledge window (as B-L3)")
def _b_p5(runs):
    return angle_peak(runs, "ledges_pid", PITCH, Course.ledge_window, approx_verdict, 0.57 * DEG)


@claim(CLAIMS, "B-P6", "V-B PID", "Tail fin angle u3 reaches a maximum of 5.9°", "5.9°", "as B-L6")
def _b_p6(runs):
    return angle_peak(runs, "ledges_pid", TAIL, Course.after_start, approx_verdict, 5.9 * DEG)


@claim(CLAIMS, "B-P7", "V-B PID", "… approximately twice the LQR's tail deflection", "≈ 2×",
       "max |δ_tail| of the PID over that of the LQR (as B-L6)", needs_match=True)
def _b_p7(runs):
    lqr, pid = course_of(runs, "ledges"), course_of(runs, "ledges_pid")
    a, b = (max_abs(c.s[TAIL], c.after_start()) for c in (lqr, pid))
    r = ratio(b, a)
    return f"{r:.2f}× (PID {angle(b)}, LQR {angle(a)})", *approx_verdict(r, 2.0)
