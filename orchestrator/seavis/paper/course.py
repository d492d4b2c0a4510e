"""Windows on a run over the ledges course: which rows a claim measures.

Terrain segments come from the shipped ledges profile via
:func:`orchestrator.seavis.metrics.find_segments` (the same split as ``metrics.json``):
flat 1, the slope (with its taper), the plateau, the downward ledge, the flat after
it, the upward ledge, the final flat. Every window is a boolean row mask; one that
the run does not cover raises :class:`NotComparable` with the reason.
"""

import functools
import math

import numpy as np

from ..icd import ENVIRONMENT, TIME, X
from ..metrics import altitude_error, find_segments
from ..scenarios import LEDGES_PROFILE

#: The controllers switch on after the 1 s speed ramp (paper Sec. V-A) [s]; nothing before counts.
CONTROL_START = 1.0
#: A flat counts as steady this long [s] after the vehicle entered it.
STEADY_AFTER = 3.0
#: Windows shorter than this [s] are "not comparable".
MIN_WINDOW = 0.5
#: The slope's constant-gradient part: where the seabed gradient is within this fraction of its steepest.
CONSTANT_GRADIENT = 0.9


#: A run whose |altitude error| exceeds this [m] after the controller start diverged: ten times the survey
#: altitude, far beyond anything a working controller does on these courses.
DIVERGED_ERROR = 10.0


class NotComparable(Exception):
    """A claim cannot be measured on the runs at hand (the reason is the message)."""


class Diverged(Exception):
    """A run the claim measures diverged: the claim does not hold for that controller (the reason is the message)."""


def check_diverged(run, e, t):
    """Raise :class:`Diverged` if the altitude error ``e`` [m] of ``run`` leaves :data:`DIVERGED_ERROR` after the
    controller start (or is not finite), naming when."""
    after = t >= CONTROL_START
    bad = after & ~(np.abs(e) <= DIVERGED_ERROR)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise Diverged(f"{run.experiment.name} diverged: |e| > {DIVERGED_ERROR:g} m from t = {t[first]:.1f} s")


@functools.lru_cache(maxsize=None)
def ledges_profile():
    """``(x, depth)`` [m] of the shipped ledges seabed profile (read once)."""
    data = np.loadtxt(LEDGES_PROFILE, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]


@functools.lru_cache(maxsize=None)
def _segments():
    return tuple(find_segments(*ledges_profile()))


def course_segments():
    """Terrain segments of the ledges profile, as :func:`find_segments` names them (fresh copies)."""
    return [dict(segment) for segment in _segments()]


def row_step(t):
    """Sample interval [s] of the time column ``t`` (0 for fewer than two rows)."""
    return float(t[1] - t[0]) if len(t) > 1 else 0.0


class Course:
    """Windows (boolean row masks) on one run over the ledges course.

    Parameters
    ----------
    run : Run
        A completed run over the ledges profile; otherwise :class:`NotComparable` is raised.

    Attributes
    ----------
    s : dict of ndarray
        The run's columns.
    t, x, e : ndarray
        Time [s], along-track position [m], ICD altitude error [m] (positive = too deep).
    segments : list of dict
        :func:`course_segments`.
    """

    def __init__(self, run):
        if run.series is None:
            raise NotComparable(f"{run.experiment.name}: no results")
        if run.status != "completed":
            raise NotComparable(f"{run.experiment.name}: the run {run.status} at t = "
                                f"{run.info.get('end_time', float('nan')):.2f} s")
        profile = run.parameter(ENVIRONMENT, "profile", "ledges")
        if profile != "ledges":
            raise NotComparable(f"{run.experiment.name}: seabed profile {profile!r}, not the ledges course")
        self.run = run
        s = self.s = run.series
        self.t, self.x = s[TIME], s[X]
        self.e = altitude_error(s)
        check_diverged(run, self.e, self.t)
        self.segments = course_segments()

    def _find(self, prefix):
        for i, segment in enumerate(self.segments):
            if segment["kind"].startswith(prefix):
                return i, segment
        raise NotComparable(f"the profile has no '{prefix}' segment")

    def slope(self):
        """``(index, segment)`` of the slope."""
        return self._find("slope")

    def ledge_down(self):
        """``(index, segment)`` of the downward ledge."""
        return self._find("ledge down")

    def t_enter(self, x_start):
        """Time [s] the vehicle first reaches ``x_start`` [m] (the first row if it starts beyond)."""
        reached = np.flatnonzero(self.x >= x_start)
        if not len(reached):
            raise NotComparable(f"{self.run.experiment.name}: the run ends at x = {self.x[-1]:.1f} m, "
                                f"before x = {x_start:.1f} m")
        return float(self.t[reached[0]])

    def check(self, mask, what):
        """``mask``, unless it covers less than :data:`MIN_WINDOW` of time (then :class:`NotComparable`)."""
        covered = mask.sum() * row_step(self.t)
        if covered < MIN_WINDOW:
            raise NotComparable(f"{self.run.experiment.name}: {what} has {covered:.2f} s of "
                                f"rows (run ends at x = {self.x[-1]:.1f} m, t = {self.t[-1]:.1f} s)")
        return mask

    def steady_flats(self, x_lo=-math.inf, x_hi=math.inf):
        """Rows on a flat at least :data:`STEADY_AFTER` after entering it (and after the controller start),
        with x in ``[x_lo, x_hi)`` [m]; a flat whose window is empty does not count."""
        mask = np.zeros_like(self.t, dtype=bool)
        for segment in self.segments:
            if segment["kind"] != "flat":
                continue
            try:
                entered = self.t_enter(segment["x_start"])
            except NotComparable:
                continue
            mask |= ((self.x >= max(segment["x_start"], x_lo)) & (self.x < min(segment["x_end"], x_hi))
                     & (self.t >= entered + STEADY_AFTER) & (self.t >= CONTROL_START + STEADY_AFTER))
        return self.check(mask, "the steady flat windows")

    def ledge_window(self):
        """From entering the downward ledge to the end of the flat after it (transient and recovery)."""
        i, ledge = self.ledge_down()
        end = self.segments[i + 1]["x_end"] if i + 1 < len(self.segments) else math.inf
        if self.t[-1] < self.t_enter(ledge["x_end"]) + STEADY_AFTER:
            raise NotComparable(f"{self.run.experiment.name}: the run ends less than {STEADY_AFTER:g} s after the "
                                f"downward ledge (at t = {self.t[-1]:.1f} s)")
        return self.check((self.x >= ledge["x_start"]) & (self.x < end) & (self.t >= CONTROL_START),
                          "the ledge window")

    def slope_constant_part(self):
        """x range ``(a, b)`` [m] of the slope's constant-gradient part (see :data:`CONSTANT_GRADIENT`)."""
        _, slope = self.slope()
        xs, depth = ledges_profile()
        gradient = np.abs(np.gradient(depth, xs))
        inside = (xs >= slope["x_start"]) & (xs <= slope["x_end"])
        steep = inside & (gradient >= CONSTANT_GRADIENT * gradient[inside].max())
        where = np.flatnonzero(steep)
        return float(xs[where[0]]), float(xs[where[-1]])

    def slope_window(self):
        """The second half of the slope's constant-gradient part: its steady error."""
        a, b = self.slope_constant_part()
        return self.check((self.x >= 0.5 * (a + b)) & (self.x < b) & (self.t >= CONTROL_START), "the slope window")

    def after_slope_window(self):
        """From the end of the constant-gradient part to the downward ledge (the taper and the plateau)."""
        _, b = self.slope_constant_part()
        _, ledge = self.ledge_down()
        return self.check((self.x >= b) & (self.x < ledge["x_start"]), "the after-slope window")

    def plateau_end_window(self):
        """The last second on the plateau before the downward ledge."""
        _, ledge = self.ledge_down()
        leave = self.t_enter(ledge["x_start"])
        return self.check((self.t >= leave - 1.0) & (self.t < leave), "the end of the plateau")

    def disturbed_window(self):
        """Rows with x inside the run's disturbed stretch (``Run.disturbance_range``)."""
        lo, hi = self.run.disturbance_range()
        return self.check((self.x >= lo) & (self.x <= hi), "the disturbed window")

    def after_start(self):
        """Rows from the controller start on."""
        return self.t >= CONTROL_START
