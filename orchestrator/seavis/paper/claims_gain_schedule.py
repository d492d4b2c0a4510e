"""Sec. V-D: the gain-scheduling claims (run ``gain_schedule``): settling and deflections against speed.

Each altitude-reference step is measured by :func:`~orchestrator.seavis.paper.measures.step_responses`.
"""

from .claims import FAILS, HOLDS, NOT_COMPARABLE, angle, claim, seconds, steps_of
from .measures import EXCITATION_RATIO, SETTLING_FRACTION, is_decreasing

#: Monotonicity tolerance for settling times [s] (threshold crossings are sampled at 5 ms and noisy).
SETTLING_TOLERANCE = 0.25

#: The claims of this section, in the paper's order.
CLAIMS = []

GAIN_DEFINITION = ("gain_schedule run (LQR): per altitude-reference step, the time until {what}, within the window "
                   "to the next step; holds if non-increasing step to step (±{tol:g} s) and the last below the first")


def speeds(steps):
    """The tow speeds at ``steps``, as text ("1.0, 2.0 m/s")."""
    return ", ".join(f"{s['U']:.1f}" for s in steps) + " m/s"


def settling_claim(runs, quantity):
    """``(text, verdict, reason)`` of "the settling time of ``quantity`` (depth, roll, pitch) falls with speed"."""
    steps = steps_of(runs, "gain_schedule")
    values = [s[f"{quantity}_settling"] for s in steps]
    text = " → ".join(seconds(v) for v in values) + f" (at {speeds(steps)})"
    if quantity != "depth" and not all(s[f"{quantity}_excited"] for s in steps):
        quiet = [str(s["step"]) for s in steps if not s[f"{quantity}_excited"]]
        return text, NOT_COMPARABLE, (f"the symmetric depth step hardly excites {quantity} in our model: at step(s) "
                                      f"{', '.join(quiet)} its peak is under {EXCITATION_RATIO:g}× the RMS of the "
                                      f"2 s before the step (sensor noise, or with exact sensors what is left of "
                                      f"the previous step)")
    if is_decreasing(values, SETTLING_TOLERANCE):
        return text, HOLDS, ""
    return text, FAILS, "not non-increasing from step to step"


@claim(CLAIMS, "D-1", "V-D LQR", "Settling time of the depth error decreases as the surge velocity increases",
       "decreasing", GAIN_DEFINITION.format(what=f"|e| stays within {SETTLING_FRACTION:.0%} of the step (5 cm)",
                                            tol=SETTLING_TOLERANCE))
def _d_1(runs):
    return settling_claim(runs, "depth")


@claim(CLAIMS, "D-2", "V-D LQR", "Settling time of the roll error decreases as the surge velocity increases",
       "decreasing", GAIN_DEFINITION.format(what=f"|φ| stays within {SETTLING_FRACTION:.0%} of its peak after the step",
                                            tol=SETTLING_TOLERANCE))
def _d_2(runs):
    return settling_claim(runs, "roll")


@claim(CLAIMS, "D-3", "V-D LQR", "Settling time of the pitch error decreases as the surge velocity increases",
       "decreasing", GAIN_DEFINITION.format(what=f"|θ| stays within {SETTLING_FRACTION:.0%} of its peak after the step",
                                            tol=SETTLING_TOLERANCE))
def _d_3(runs):
    return settling_claim(runs, "pitch")


@claim(CLAIMS, "D-4", "V-D LQR", "Higher velocities require smaller control surface deflections",
       "decreasing", "per step, the largest |δ − δ(before the step)| of the three flaps (actual deflections); holds "
                     "if non-increasing step to step and the last below the first")
def _d_4(runs):
    steps = steps_of(runs, "gain_schedule")
    values = [s["deflection"] for s in steps]
    text = " → ".join(angle(v) for v in values) + f" (at {speeds(steps)})"
    return text, *((HOLDS, "") if is_decreasing(values) else (FAILS, "not non-increasing from step to step"))
