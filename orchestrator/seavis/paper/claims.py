"""The claim framework: a claim of the paper, its measurement, the verdict, and how values read.

A :class:`Claim` pairs the paper's statement with a function ``runs -> (measured text, verdict,
reason)``; the claim modules (``claims_nominal``, ``claims_disturbed``, ``claims_gain_schedule``,
``qualitative``) register theirs with :func:`claim`, and :mod:`.registry` collects them.

Verdicts: a bound ("< 2 cm") holds if the measured value is below it (:func:`bound_verdict`);
a point value ("0.51 deg") holds within +/- :data:`APPROX_TOLERANCE` of it (:func:`approx_verdict`);
a comparison holds if the order is the paper's; "not comparable" when the run does not cover the
window or failed, with the reason; "does not hold" when a run it measures diverged (:class:`Diverged`).

A claim that compares the PID with the LQR (``needs_match``) rests on the paper's precondition
that the PID was tuned to the LQR's depth settling time; unless the study's tuning record
(:mod:`.tuning`) shows that match, it is "not comparable" with the reason "PID not matched", and
the measurement is still shown (with what it alone would say) so that nothing is hidden.
"""

import math
from dataclasses import dataclass
from typing import Callable

from ..icd import PITCH, ROLL, TIME
from ..metrics import altitude_error
from .course import Course, Diverged, NotComparable, check_diverged
from .measures import deg, max_abs, step_responses
from .tuning import NOT_MATCHED

HOLDS, FAILS, NOT_COMPARABLE = "holds", "does not hold", "not comparable"
#: Reason prefix of a measurement that raised (a bug; the tests require there is none).
MEASUREMENT_ERROR = "measurement failed"
#: Point values of the paper ("0.51 deg") hold within this relative tolerance.
APPROX_TOLERANCE = 0.25
#: One degree [rad].
DEG = math.pi / 180.0


@dataclass
class ClaimResult:
    """One row of the claims table (all text, as ``claims.json`` stores it)."""

    id: str
    section: str
    statement: str
    paper: str
    definition: str
    measured: str = ""
    verdict: str = NOT_COMPARABLE
    reason: str = ""


@dataclass(frozen=True)
class Claim:
    """A statement of the paper and how we measure it.

    Attributes
    ----------
    id, section : str
        Our id ("B-L1") and the paper's section.
    statement : str
        The paper's words (abridged).
    paper : str
        The paper's number or relation.
    definition : str
        What we measure, precisely.
    measure : callable
        ``runs -> (measured text, verdict, reason)``; may raise :class:`NotComparable`.
    needs_match : bool
        The claim compares PID and LQR, so it needs the PID tuned to the LQR's settling time.
    uses_tuning : bool
        ``measure`` takes the study's :class:`~.tuning.Tuning` as a second argument (the claim about
        the tuning rule itself).
    """

    id: str
    section: str
    statement: str
    paper: str
    definition: str
    measure: Callable
    needs_match: bool = False
    uses_tuning: bool = False

    def evaluate(self, runs, tuning=None, require_match=True) -> ClaimResult:
        """Measure on ``runs`` (``{role: Run}``); a measurement that raises gives "not comparable" with why.

        Parameters
        ----------
        runs : dict
            ``{role: Run}`` of one study.
        tuning : Tuning, optional
            The study's PID tuning record; a :attr:`needs_match` claim is "not comparable" unless it
            shows the match (no record: not shown).
        require_match : bool
            False for a study whose controllers are compared as they ran (the published pair, never
            tuned here): the verdict stands, and the reason says both settling times and whether they match.
        """
        result = ClaimResult(self.id, self.section, self.statement, self.paper, self.definition)
        try:
            measured = self.measure(runs, tuning) if self.uses_tuning else self.measure(runs)
            result.measured, result.verdict, result.reason = measured
        except NotComparable as why:
            result.measured, result.verdict, result.reason = "–", NOT_COMPARABLE, str(why)
        except Diverged as why:
            result.measured, result.verdict, result.reason = "diverged", FAILS, str(why)
        except Exception as error:  # noqa: BLE001 - a bug in one measurement must not cost the whole report
            result.measured, result.verdict = "–", NOT_COMPARABLE
            result.reason = f"{MEASUREMENT_ERROR}: {type(error).__name__}: {error}"
        if self.needs_match and not require_match:
            record = tuning.describe() if tuning is not None else "no tuning record"
            result.reason = "; ".join(part for part in (result.reason, f"the pair as it ran, {record}") if part)
        elif self.needs_match and result.verdict != NOT_COMPARABLE and not (tuning is not None and tuning.matched):
            record = tuning.evidence() if tuning is not None else "no tuning record"
            alone = result.verdict + (f", {result.reason}" if result.reason else "")
            result.verdict, result.reason = NOT_COMPARABLE, f"{NOT_MATCHED}: {record} (the measurement alone: {alone})"
        return result


def claim(registry, id, section, statement, paper, definition, needs_match=False, uses_tuning=False):
    """Decorator: append a :class:`Claim` measured by the decorated function to the list ``registry``.

    ``needs_match``, ``uses_tuning``: see :class:`Claim`.
    """
    def register(function):
        registry.append(Claim(id, section, statement, paper, definition, function, needs_match, uses_tuning))
        return function
    return register


# -- values as text ---------------------------------------------------------------------------------------------

def length(value_m):
    """A depth error [m] for people: cm below 1 m, else m; an en dash for nan."""
    if value_m != value_m:
        return "–"
    if abs(value_m) < 0.01:
        return f"{value_m * 100:.2f} cm"
    if abs(value_m) < 1.0:
        return f"{value_m * 100:.1f} cm"
    # A diverged run reaches absurd values: three significant digits say so without a wall of digits.
    return f"{value_m:.2f} m" if abs(value_m) < 1000.0 else f"{value_m:.3g} m"


def angle(value_rad):
    """An angle [rad] in degrees, three decimals below 0.1°."""
    d = deg(value_rad)
    if abs(d) >= 1000.0:
        return f"{d:.3g}°"
    return f"{d:.3f}°" if abs(d) < 0.1 else f"{d:.2f}°"


def seconds(value):
    """A settling time [s], or "not settled" for None."""
    return "not settled" if value is None else f"{value:.1f} s"


# -- verdicts ---------------------------------------------------------------------------------------------------

def ratio(a, b):
    """a / b, infinite for b = 0 (nan for 0 / 0)."""
    if b == 0:
        return math.nan if a == 0 else math.copysign(math.inf, a)
    return a / b


def bound_verdict(value, limit):
    """``(verdict, reason)`` of "below ``limit``"."""
    return (HOLDS, "") if value < limit else (FAILS, f"{ratio(value, limit):.3g}× the paper's bound")


def approx_verdict(value, target):
    """``(verdict, reason)`` of "about ``target``" (within :data:`APPROX_TOLERANCE`)."""
    r = ratio(value, target)
    if abs(r - 1.0) <= APPROX_TOLERANCE:
        return HOLDS, f"{r:.2f}× the paper's value"
    return FAILS, f"{r:.2f}× the paper's value (tolerance ±{APPROX_TOLERANCE:.0%})"


def roll_pitch_bound(c, mask, limit):
    """``(text, verdict, reason)`` of "max |phi| and max |theta| in ``mask`` below ``limit`` [rad]" on course ``c``."""
    roll, pitch = max_abs(c.s[ROLL], mask), max_abs(c.s[PITCH], mask)
    text = f"roll {angle(roll)}, pitch {angle(pitch)}"
    if max(roll, pitch) < limit:
        return text, HOLDS, ""
    return text, FAILS, " and ".join(n for n, v in (("roll", roll), ("pitch", pitch)) if v >= limit) + " above"


# -- the runs a claim measures ------------------------------------------------------------------------------------

def angle_peak(runs, name, column, window, verdict, target):
    """``(measured text, verdict, reason)`` of the largest |angle| of ``column`` [rad] in ``window`` of run ``name``.

    ``window`` is a :class:`Course` method (e.g. ``Course.ledge_window``); ``verdict`` is
    :func:`approx_verdict` or :func:`bound_verdict`, against ``target`` [rad].
    """
    c = course_of(runs, name)
    value = max_abs(c.s[column], window(c))
    return angle(value), *verdict(value, target)


def course_of(runs, name):
    """The :class:`Course` of run ``name`` (:class:`NotComparable` if it was not run)."""
    run = runs.get(name)
    if run is None:
        raise NotComparable(f"{name}: not run")
    return Course(run)


def steps_of(runs, name):
    """The reference-step responses of completed run ``name`` (at least two, else :class:`NotComparable`)."""
    run = runs.get(name)
    if run is None or run.series is None:
        raise NotComparable(f"{name}: no results")
    if run.status != "completed":
        raise NotComparable(f"{name}: the run {run.status} at t = {run.info.get('end_time', float('nan')):.1f} s")
    check_diverged(run, altitude_error(run.series), run.series[TIME])
    steps = step_responses(run.series)
    if len(steps) < 2:
        raise NotComparable(f"{name}: {len(steps)} reference step(s) in the run (ends at t = "
                            f"{run.series[TIME][-1]:.1f} s); at least 2 needed")
    return steps
