"""Sec. V-C: the quantitative claims under disturbances (runs ``ledges_disturbed`` and ``ledges_disturbed_pid``).

The disturbed window is the run's ``disturbance_x_start``–``disturbance_x_end`` (52–148 m).
"""

from ..icd import PITCH, ROLL
from .claims import (DEG, FAILS, HOLDS, angle_peak, approx_verdict, bound_verdict, claim, course_of, length, ratio,
                     roll_pitch_bound)
from .course import STEADY_AFTER, Course
from .measures import max_abs

#: The claims of this section, in the paper's order.
CLAIMS = []

DISTURBED_STEADY = (f"max |e| over the steady flats (≥ {STEADY_AFTER:g} s after entering a flat) inside the disturbed "
                    "window x = 52–148 m")


def disturbed_flats(c):
    """The steady flats of course ``c`` inside its disturbed stretch."""
    return c.steady_flats(*c.run.disturbance_range())


# LQR ----------------------------------------------------------------------------------------------------------------

@claim(CLAIMS, "C-L1", "V-C LQR", "Disturbed, flat terrain: depth error below 6.5 cm", "< 6.5 cm", DISTURBED_STEADY)
def _c_l1(runs):
    c = course_of(runs, "ledges_disturbed")
    value = max_abs(c.e, disturbed_flats(c))
    return length(value), *bound_verdict(value, 0.065)


@claim(CLAIMS, "C-L2", "V-C LQR", "Disturbed, downward ledge: transient peak depth error 0.77 m", "0.77 m",
       "max |e| in the ledge window (from x = 69.3 m to the end of the flat after the ledge, x = 110 m)")
def _c_l2(runs):
    c = course_of(runs, "ledges_disturbed")
    value = max_abs(c.e, c.ledge_window())
    return length(value), *approx_verdict(value, 0.77)


@claim(CLAIMS, "C-L3", "V-C LQR", "Disturbed: roll and pitch errors below 0.5° in steady state", "< 0.5°",
       "max |φ| and max |θ| over the steady flats inside the disturbed window (as C-L1)")
def _c_l3(runs):
    c = course_of(runs, "ledges_disturbed")
    return roll_pitch_bound(c, disturbed_flats(c), 0.5 * DEG)


@claim(CLAIMS, "C-L4", "V-C LQR", "Disturbed, downward ledge: transient pitch error peak 0.62°", "0.62°",
       "max |θ| in the ledge window (as C-L2)")
def _c_l4(runs):
    return angle_peak(runs, "ledges_disturbed", PITCH, Course.ledge_window, approx_verdict, 0.62 * DEG)


# PID ----------------------------------------------------------------------------------------------------------------

@claim(CLAIMS, "C-P1", "V-C PID", "Disturbed, flat terrain: depth error below 0.11 m", "< 0.11 m",
       DISTURBED_STEADY)
def _c_p1(runs):
    c = course_of(runs, "ledges_disturbed_pid")
    value = max_abs(c.e, disturbed_flats(c))
    return length(value), *bound_verdict(value, 0.11)


@claim(CLAIMS, "C-P2", "V-C PID", "Disturbed, downward ledge: transient peak depth error 0.64 m", "0.64 m",
       "as C-L2")
def _c_p2(runs):
    c = course_of(runs, "ledges_disturbed_pid")
    value = max_abs(c.e, c.ledge_window())
    return length(value), *approx_verdict(value, 0.64)


@claim(CLAIMS, "C-P3", "V-C PID", "… slightly lower than the LQR's", "PID < LQR", "C-P2 against C-L2", needs_match=True)
def _c_p3(runs):
    lqr, pid = course_of(runs, "ledges_disturbed"), course_of(runs, "ledges_disturbed_pid")
    a, b = (max_abs(c.e, c.ledge_window()) for c in (lqr, pid))
    return (f"PID {length(b)}, LQR {length(a)}",
            *((HOLDS, f"PID/LQR = {ratio(b, a):.2f}") if b < a else (FAILS, f"PID/LQR = {ratio(b, a):.2f}")))


@claim(CLAIMS, "C-P4", "V-C PID", "Disturbed: roll errors more prominent than nominal but below 0.1°", "< 0.1°",
       "max |φ| over the whole disturbed window x = 52–148 m")
def _c_p4(runs):
    return angle_peak(runs, "ledges_disturbed_pid", ROLL, Course.disturbed_window, bound_verdict, 0.1 * DEG)


@claim(CLAIMS, "C-P5", "V-C PID", "Disturbed: roll and pitch errors both within 0.5°", "< 0.5°",
       "max |φ| and max |θ| over the whole disturbed window x = 52–148 m")
def _c_p5(runs):
    c = course_of(runs, "ledges_disturbed_pid")
    return roll_pitch_bound(c, c.disturbed_window(), 0.5 * DEG)
