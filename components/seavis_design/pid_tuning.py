"""The paper's PID tuning rule, once: an altitude scale scanned until the PID settles as fast as the LQR.

Paper §V: "PID gains tuned to match the LQR depth settling time on flat terrain". Both PID tables
are tuned by this rule, on their own plant against their own LQR: :func:`seavis_design.pid_design.tune`
(the physical plant, the cascaded LQR) and :func:`seavis_design.pid_reference_design.tune` (the
reference's plant, the paper's LQR as written). Each keeps its structure and gains and leaves one
factor free, the altitude scale s on the altitude channel's P, I, D at every speed.

The experiment (:class:`Experiment`): a :data:`TUNING_STEP` m altitude-reference step at
:data:`STEP_TIME` s, :data:`TUNING_SPEED` m/s after the tow-speed ramp, flat seabed, servo model, exact
sensors, :data:`TUNING_DURATION` s, settling into a band of its plant's (:data:`PHYSICAL`,
:data:`REFERENCE`). The LQR's settling time is the target; :func:`tune_altitude_scale` runs the PID at
every scale of a geometric scan (:func:`geometric_scales`, :data:`SCAN_POINTS`) and keeps the one
closest to the target, the smaller scale on a tie. They match if within :data:`TOLERANCE` of the
target (relative); :func:`tuning_record` writes down what was matched, how closely, and the pitch
against the paper's attitude objective (:data:`PITCH_OBJECTIVE`, recorded, not imposed). A scan,
not a bisection: the settling time is not monotonic in the scale (past a point the step overshoots
the band and settles later), so a bisection can stop on the wrong side of the best scale.
"""

import math
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

import numpy as np

from seavis_core.pid import PIDController
from seavis_core.units import DEG

from . import closed_loop

#: Tuning experiment: speed [m/s], altitude-reference step [m] at STEP_TIME [s], run length [s].
TUNING_SPEED = 5.0
TUNING_STEP = 0.5
STEP_TIME = 5.0
TUNING_DURATION = 30.0
#: The paper's rule: the PID's settling time within this fraction of the LQR's.
TOLERANCE = 0.10
#: The paper's attitude objective: rotations within ±5° [rad] (recorded by the tuning, not imposed).
PITCH_OBJECTIVE = 5.0 * DEG
#: Scales tried by :func:`tune_altitude_scale`, geometrically spaced over the bracket, both ends included.
SCAN_POINTS = 25
#: What the record calls the rule.
RULE = "PID settling time within tolerance (relative) of the LQR's, same plant, same experiment"
#: The columns of the record's ``"scan"`` rows (:func:`scan_rows`).
SCAN_COLUMNS = ["altitude_scale", "pid_settling_time_s", "max_abs_pitch_rad"]


class Response(NamedTuple):
    """A controller's run of the tuning experiment."""

    #: Time after the step [s] from which the altitude error stays in the band (inf: it never does).
    settling_time: float
    #: Largest |θ| of the run [rad].
    max_abs_pitch: float
    #: The whole run (:func:`seavis_design.closed_loop.simulate`).
    result: Any


@dataclass(frozen=True)
class Experiment:
    """The tuning experiment on one plant (module docstring).

    Attributes
    ----------
    plant : str
        ``"physical"`` or ``"reference"`` (:func:`seavis_design.closed_loop.simulate`'s ``plant``).
    band : float
        Settling band of the altitude error [m].
    """

    plant: str
    band: float

    @property
    def description(self) -> str:
        """The experiment in words, as the tuning record gives it."""
        return (f"{TUNING_STEP} m altitude-reference step at t = {STEP_TIME} s, {TUNING_SPEED} m/s, flat seabed, "
                f"{self.band} m band, servo model, exact sensors")

    def settling_time(self, result, band=None) -> float:
        """Settling time [s] after the step of ``result``'s altitude error into ``band`` [m] (default the own)."""
        return closed_loop.settling_time(result.time, result.altitude_error, 0.0,
                                         self.band if band is None else band, STEP_TIME)

    def measure(self, controller) -> Response:
        """Run ``controller`` (a core with ``update``) through the experiment."""
        result = closed_loop.simulate(controller, TUNING_DURATION, speed=closed_loop.ramp_speed(TUNING_SPEED),
                                      altitude_ref=closed_loop.step_reference(1.0, STEP_TIME, TUNING_STEP),
                                      sensors=closed_loop.exact_sensors(), plant=self.plant)
        return Response(self.settling_time(result), float(np.max(np.abs(result.theta))), result)


#: The physical PID's experiment: the nonlinear model, a 5 cm band.
PHYSICAL = Experiment("physical", 0.05)
#: The reference plant's: a 10 cm band (why: :mod:`seavis_design.pid_reference_design`).
REFERENCE = Experiment("reference", 0.10)


class Candidate(NamedTuple):
    """One altitude scale of a scan and what the PID did with it."""

    #: |settling time − the LQR's| [s].
    miss: float
    scale: float
    table: dict
    settling_time: float
    max_abs_pitch: float


def geometric_scales(bracket, points=SCAN_POINTS):
    """``points`` scales spaced geometrically from ``bracket[0]`` to ``bracket[1]``, both included."""
    lo, hi = bracket
    return [lo * (hi / lo) ** (k / (points - 1)) for k in range(points)]


def scan(experiment, make_table: Callable[[float], dict], scales, target):
    """The PID of ``make_table(scale)`` through ``experiment`` at each scale: a :class:`Candidate` each."""
    candidates = []
    for scale in scales:
        table = make_table(scale)
        response = experiment.measure(PIDController(table))
        candidates.append(Candidate(abs(response.settling_time - target), scale, table, response.settling_time,
                                    response.max_abs_pitch))
    return candidates


def closest(candidates):
    """The candidate settling closest to the target, the smaller scale on a tie."""
    return min(candidates, key=lambda candidate: (candidate.miss, candidate.scale))


def matches(settling_time, target):
    """Whether a settling time [s] matches the target [s] by the rule (:data:`TOLERANCE`, relative)."""
    return bool(math.isfinite(settling_time) and abs(settling_time - target) <= TOLERANCE * target)


def finite(value):
    """``value``, or None (JSON null) if it is not finite."""
    return value if math.isfinite(value) else None


def scan_rows(candidates):
    """The record's rows of a scan (:data:`SCAN_COLUMNS`), rounded to 6 decimals, None for no settling."""
    return [[round(c.scale, 6), round(c.settling_time, 6) if math.isfinite(c.settling_time) else None,
             round(c.max_abs_pitch, 6)] for c in candidates]


@dataclass
class Tuning:
    """What :func:`tune_altitude_scale` found.

    Attributes
    ----------
    experiment : Experiment
    lqr : Response
        The LQR's run; its settling time is the target.
    candidates : list of Candidate
        The scan, in scale order.
    best : Candidate
        The closest (:func:`closest`); ``best.table`` is the tuned table.
    bracket : tuple of float
        The scan's range of scales.
    """

    experiment: Experiment
    lqr: Response
    candidates: list
    best: Candidate
    bracket: tuple

    @property
    def target(self):
        """The LQR's settling time [s]."""
        return self.lqr.settling_time

    @property
    def matched(self):
        """Whether the best scale matches the target by the rule (:func:`matches`)."""
        return matches(self.best.settling_time, self.target)


def tune_altitude_scale(experiment, lqr_controller, make_table, bracket, scan_points=SCAN_POINTS):
    """The paper's rule: scan the altitude scale over ``bracket`` for the settling time closest to the LQR's.

    Parameters
    ----------
    experiment : Experiment
    lqr_controller
        The LQR core the PID is matched against (run first, once).
    make_table : callable
        ``make_table(scale)``: the PID table (JSON-ready dict) at altitude scale ``scale``.
    bracket : (float, float)
        Lowest and highest scale scanned.
    scan_points : int
        Scales scanned (:func:`geometric_scales`).

    Returns
    -------
    Tuning
    """
    lqr = experiment.measure(lqr_controller)
    candidates = scan(experiment, make_table, geometric_scales(bracket, scan_points), lqr.settling_time)
    return Tuning(experiment, lqr, candidates, closest(candidates), tuple(bracket))


def tuning_record(tuning, lqr, reason, after_pitch=None, after_scan=None):
    """The table's ``"tuning"`` record of ``tuning`` (a JSON-ready dict; keys in the order written).

    Parameters
    ----------
    tuning : Tuning
    lqr : str
        Which LQR the PID was matched against, in words.
    reason : str
        Why it did not match, or what else to know ("" when nothing).
    after_pitch, after_scan : dict, optional
        A design's own entries, after the pitch entries and after the scan.
    """
    best = tuning.best
    return {
        "rule": RULE, "plant": tuning.experiment.plant, "lqr": lqr,
        "experiment": tuning.experiment.description,
        "speed_m_s": TUNING_SPEED, "step_m": TUNING_STEP, "band_m": tuning.experiment.band, "tolerance": TOLERANCE,
        "lqr_settling_time_s": tuning.target, "pid_settling_time_s": finite(best.settling_time),
        "matched": tuning.matched, "altitude_scale": best.scale, "bracket": list(tuning.bracket),
        "max_abs_pitch_rad": best.max_abs_pitch, "pitch_objective_rad": PITCH_OBJECTIVE,
        "pitch_within_objective": bool(best.max_abs_pitch <= PITCH_OBJECTIVE),
        "lqr_max_abs_pitch_rad": tuning.lqr.max_abs_pitch,
        **(after_pitch or {}),
        "structure_limited": not tuning.matched, "reason": reason,
        "scan": scan_rows(tuning.candidates), "scan_columns": list(SCAN_COLUMNS),
        **(after_scan or {}),
    }
