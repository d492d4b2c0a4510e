"""The paper's Sec. V experiments, its quantitative claims and one report (``python -m orchestrator paper``).

Six runs (the systems are :mod:`orchestrator.scenarios`' ``ledges``, ``ledges_pid``,
``ledges_disturbed``, ``ledges_disturbed_pid``, ``gain_schedule``, ``gain_schedule_pid``),
each through the normal run path (``python -m orchestrator run ssp/<name>.ssp``) into
``<out>/<name>/``, then ``<out>/index.html``:

* the equivalents of the paper's figures (nominal, disturbed, gain scheduling), LQR and PID overlaid;
* :data:`CLAIMS`: every quantitative statement of Sec. V beside what our run measured, each
  measurement defined in code here (segment, window, settling time), with a verdict;
* :data:`QUALITATIVE`: the paper's qualitative arguments with the numbers that support or refute them;
* a linearisation figure (nonlinear against linear flap-step responses at 1, 3, 5 m/s);
* an account of every difference between our set-up and the paper's.

Nothing here depends on how the controllers work inside: only on the ICD connectors in
``results.csv`` and the parameters in ``run.json``.

Measurements (all from ``results.csv``; e is the ICD altitude error, positive = too deep)
----------------------------------------------------------------------------------------
Terrain segments come from the shipped ledges profile via :func:`orchestrator.metrics.find_segments`
(the same split as ``metrics.json``): flat 1, the slope (with its taper), the plateau, the downward
ledge, the flat after it, the upward ledge, the final flat.

steady flats
    Rows on a flat segment at least :data:`STEADY_AFTER` seconds after the vehicle entered it
    (and after the controller start + :data:`STEADY_AFTER`); a flat whose window is empty
    (flat 1 ends 0.8 s after the start) does not count.
ledge window
    From entering the downward ledge to the end of the flat after it (the transient and its
    recovery; the nominal 21 s course ends inside that flat, at x = 107.5 m).
slope window
    The second half of the constant-gradient part of the slope (where the seabed gradient is
    within 10 % of its steepest, x = 11.7-29.3 m), i.e. the slope's steady error.
after-slope window
    From the end of the constant-gradient part to the start of the downward ledge (the taper and
    the plateau): where the paper's PID overshoots after the slope.
overshoot
    In a window: after the largest |e|, the largest excursion of e of the opposite sign (the
    vehicle passing through the reference the other way); 0 if it never crosses.
disturbed window
    Rows with x inside [disturbance_x_start, disturbance_x_end] of the run (52-148 m).
gain-scheduling steps
    Found from the jumps of ``environment.altitude_ref``. Step k's window runs to the next step
    (or the end). Depth settling: time after the step until |e| stays within 10 % of the step
    (5 cm). Roll and pitch settling: until |phi| (|theta|) stays within 10 % of that window's peak
    |phi| (|theta|); "not excited" when the peak is under 3x the RMS of the 2 s before the step
    (sensor-noise level). Deflection: the largest |delta - delta(before the step)| of the three flaps.

Verdicts: a bound ("< 2 cm") holds if the measured value is below it; a point value ("0.51 deg")
holds within +/- :data:`APPROX_TOLERANCE` of it; a comparison holds if the order is the paper's;
"not comparable" when the run does not cover the window or failed, with the reason.
"""

import functools
import html
import json
import math
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, List, Optional

import numpy as np

from ...errors import InputError, Problem
from ..metrics import FLAPS, altitude_error, find_segments
from ..scenarios import DISTURBED_STOP_TIME, GAIN_SCHEDULE_STOP_TIME, LEDGES_PROFILE, PAPER_COURSE_STOP_TIME

ROOT = Path(__file__).resolve().parents[3]
#: The model cores (numpy only); not installed with the orchestrator, see :func:`_seavis_core`.
COMPONENTS = ROOT / "components"

#: The controllers switch on after the 1 s speed ramp (paper Sec. V-A); nothing before counts.
CONTROL_START = 1.0
#: A flat counts as steady this long [s] after the vehicle entered it.
STEADY_AFTER = 3.0
#: Point values of the paper ("0.51 deg") hold within this relative tolerance.
APPROX_TOLERANCE = 0.25
#: Windows shorter than this [s] are "not comparable".
MIN_WINDOW = 0.5
#: Settling bands: depth within this fraction of the reference step; roll/pitch within this fraction of the peak.
SETTLING_FRACTION = 0.10
#: Roll/pitch after a reference step count as excited if their peak is this many times the pre-step RMS.
EXCITATION_RATIO = 3.0
#: Monotonicity tolerance for settling times [s] (threshold crossings are sampled at 5 ms and noisy).
SETTLING_TOLERANCE = 0.25
#: Flap-rate power above this frequency [Hz] counts as "high-frequency" flap activity.
HIGH_FREQUENCY = 1.0

HOLDS, FAILS, NOT_COMPARABLE = "holds", "does not hold", "not comparable"
#: Reason prefix of a measurement that raised (a bug; the tests require there is none).
MEASUREMENT_ERROR = "measurement failed"


# -- the experiments ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Experiment:
    """One of the six runs: the system ``ssp/<name>.ssp`` run for ``stop_time`` seconds into ``<out>/<name>/``."""

    name: str
    group: str          # "nominal", "disturbed", "gain_schedule"
    controller: str     # "LQR" or "PID"
    stop_time: float
    figure: str         # the paper's figure this run belongs to


EXPERIMENTS = (
    Experiment("ledges", "nominal", "LQR", PAPER_COURSE_STOP_TIME, "Fig. Benchmark (Sec. V-B)"),
    Experiment("ledges_pid", "nominal", "PID", PAPER_COURSE_STOP_TIME, "Fig. Benchmark (Sec. V-B)"),
    Experiment("ledges_disturbed", "disturbed", "LQR", DISTURBED_STOP_TIME, "Fig. test with noise (Sec. V-C)"),
    Experiment("ledges_disturbed_pid", "disturbed", "PID", DISTURBED_STOP_TIME, "Fig. test with noise (Sec. V-C)"),
    Experiment("gain_schedule", "gain_schedule", "LQR", GAIN_SCHEDULE_STOP_TIME, "Fig. gain scheduling (Sec. V-D)"),
    Experiment("gain_schedule_pid", "gain_schedule", "PID", GAIN_SCHEDULE_STOP_TIME,
               "Fig. gain scheduling (Sec. V-D)"),
)
GROUP_TITLES = {"nominal": "Nominal comparison (Sec. V-B)", "disturbed": "Robustness to disturbances (Sec. V-C)",
                "gain_schedule": "Gain scheduling (Sec. V-D)"}


def _run_one(experiment, ssp_dir, out, stop_time, quiet):
    """``python -m orchestrator run`` in a child process (one interpreter per run: FMUs load once each)."""
    folder = out / experiment.name
    for stale in ("results.csv", "run.json", "metrics.json", "report.html"):  # never report an older run
        (folder / stale).unlink(missing_ok=True)
    command = [sys.executable, "-m", "orchestrator", "run", str(Path(ssp_dir) / f"{experiment.name}.ssp"),
               "--out", str(folder), "--stop-time", repr(float(stop_time)), "--quiet"]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    started = time.monotonic()
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    wall = time.monotonic() - started
    if not quiet:
        print(f"  {experiment.name}: exit {done.returncode}, {wall:.1f} s" +
              (f": {done.stderr.strip().splitlines()[-1]}" if done.returncode and done.stderr.strip() else ""),
              file=sys.stderr)
    return {"name": experiment.name, "exit": done.returncode, "wall_s": round(wall, 2),
            "stderr": done.stderr.strip()[-2000:]}


def run_experiments(out, ssp_dir="ssp", stop_time_scale=1.0, jobs=None, quiet=False):
    """Run the six experiments into ``out/<name>/``; returns one record per run (exit status, wall time).

    ``stop_time_scale`` multiplies every stop time (for quick checks; the claims then mostly
    become "not comparable").
    """
    out, ssp_dir = Path(out), Path(ssp_dir)
    missing = [Problem(str(ssp_dir / f"{e.name}.ssp"), "file", "does not exist",
                       "run `make fmus` (builds the FMUs and every ssp/<name>.ssp)")
               for e in EXPERIMENTS if not (ssp_dir / f"{e.name}.ssp").is_file()]
    if missing:
        raise InputError(missing)
    if not stop_time_scale > 0:
        raise InputError([Problem("--stop-time-scale", str(stop_time_scale), "must be > 0")])
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs or min(2, os.cpu_count() or 1)
    if not quiet:
        print(f"paper: {len(EXPERIMENTS)} runs ({jobs} at a time) into {out}/", file=sys.stderr)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        records = list(pool.map(lambda e: _run_one(e, ssp_dir, out, e.stop_time * stop_time_scale, quiet),
                                EXPERIMENTS))
    return records


# -- loading -----------------------------------------------------------------------------------------------------

@dataclass
class Run:
    """One experiment's results (``series`` is None if the run left no results)."""

    experiment: Experiment
    series: Optional[dict]
    info: dict = field(default_factory=dict)

    @property
    def label(self):
        return self.experiment.controller

    @property
    def status(self):
        if self.series is None:
            return "missing"
        return self.info.get("status", "unknown")

    def parameter(self, instance, name, default=None):
        return self.info.get("parameters", {}).get(instance, {}).get(name, default)


def load_runs(out):
    """``{name: Run}`` for the six experiments in ``out`` (missing results give ``series=None``)."""
    from ...results import load_series

    runs = {}
    for experiment in EXPERIMENTS:
        folder = Path(out) / experiment.name
        info = json.loads((folder / "run.json").read_text()) if (folder / "run.json").is_file() else {}
        series = None
        if (folder / "results.csv").is_file():
            try:
                series = load_series(folder / "results.csv")
            except Exception:  # noqa: BLE001 - an empty or cut file is a missing run here
                series = None
            if series is not None and len(series.get("time", ())) < 2:
                series = None
        runs[experiment.name] = Run(experiment, series, info)
    return runs


# -- windows on the ledges course ----------------------------------------------------------------------------------

class NotComparable(Exception):
    """A claim cannot be measured on the runs at hand (the reason is the message)."""


@functools.lru_cache(maxsize=None)
def _profile():
    data = np.loadtxt(LEDGES_PROFILE, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]


@functools.lru_cache(maxsize=None)
def _segments():
    return tuple(find_segments(*_profile()))


def course_segments():
    """Terrain segments of the shipped ledges profile (as ``metrics.find_segments`` names them)."""
    return [dict(segment) for segment in _segments()]


class Course:
    """Windows (boolean row masks) on one run over the ledges course."""

    def __init__(self, run: Run):
        if run.series is None:
            raise NotComparable(f"{run.experiment.name}: no results")
        if run.status != "completed":
            raise NotComparable(f"{run.experiment.name}: the run {run.status} at t = "
                                f"{run.info.get('end_time', float('nan')):.2f} s")
        profile = run.parameter("environment", "profile", "ledges")
        if profile != "ledges":
            raise NotComparable(f"{run.experiment.name}: seabed profile {profile!r}, not the ledges course")
        self.run = run
        s = self.s = run.series
        self.t, self.x = s["time"], s["vehicle.x"]
        self.e = altitude_error(s)
        self.segments = course_segments()

    # segments
    def _find(self, prefix, after=None):
        for i, segment in enumerate(self.segments):
            if segment["kind"].startswith(prefix) and (after is None or i > after):
                return i, segment
        raise NotComparable(f"the profile has no '{prefix}' segment")

    def slope(self):
        return self._find("slope")

    def ledge_down(self):
        return self._find("ledge down")

    def t_enter(self, x_start):
        """Time the vehicle first reaches ``x_start`` (or the first row if it starts beyond)."""
        reached = np.flatnonzero(self.x >= x_start)
        if not len(reached):
            raise NotComparable(f"{self.run.experiment.name}: the run ends at x = {self.x[-1]:.1f} m, "
                                f"before x = {x_start:.1f} m")
        return float(self.t[reached[0]])

    def _check(self, mask, what):
        if mask.sum() * _dt(self.t) < MIN_WINDOW:
            raise NotComparable(f"{self.run.experiment.name}: {what} has {mask.sum() * _dt(self.t):.2f} s of "
                                f"rows (run ends at x = {self.x[-1]:.1f} m, t = {self.t[-1]:.1f} s)")
        return mask

    # windows
    def steady_flats(self, x_lo=-math.inf, x_hi=math.inf):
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
        return self._check(mask, "the steady flat windows")

    def ledge_window(self):
        i, ledge = self.ledge_down()
        end = self.segments[i + 1]["x_end"] if i + 1 < len(self.segments) else math.inf
        if self.t[-1] < self.t_enter(ledge["x_end"]) + STEADY_AFTER:
            raise NotComparable(f"{self.run.experiment.name}: the run ends less than {STEADY_AFTER:g} s after the "
                                f"downward ledge (at t = {self.t[-1]:.1f} s)")
        return self._check((self.x >= ledge["x_start"]) & (self.x < end) & (self.t >= CONTROL_START),
                           "the ledge window")

    def slope_constant_part(self):
        """x range [a, b] of the slope's constant-gradient part (gradient within 10 % of its steepest)."""
        _, slope = self.slope()
        xs, depth = _profile()
        gradient = np.abs(np.gradient(depth, xs))
        inside = (xs >= slope["x_start"]) & (xs <= slope["x_end"])
        steep = inside & (gradient >= 0.9 * gradient[inside].max())
        where = np.flatnonzero(steep)
        return float(xs[where[0]]), float(xs[where[-1]])

    def slope_window(self):
        a, b = self.slope_constant_part()
        return self._check((self.x >= 0.5 * (a + b)) & (self.x < b) & (self.t >= CONTROL_START), "the slope window")

    def after_slope_window(self):
        _, b = self.slope_constant_part()
        _, ledge = self.ledge_down()
        return self._check((self.x >= b) & (self.x < ledge["x_start"]), "the after-slope window")

    def plateau_end_window(self):
        """The last second on the plateau before the downward ledge."""
        i, ledge = self.ledge_down()
        leave = self.t_enter(ledge["x_start"])
        return self._check((self.t >= leave - 1.0) & (self.t < leave), "the end of the plateau")

    def disturbed_window(self):
        lo = float(self.run.parameter("environment", "disturbance_x_start", 52.0))
        hi = float(self.run.parameter("environment", "disturbance_x_end", 148.0))
        return self._check((self.x >= lo) & (self.x <= hi), "the disturbed window")

    def after_start(self):
        return self.t >= CONTROL_START


def _dt(t):
    return float(t[1] - t[0]) if len(t) > 1 else 0.0


def max_abs(values, mask):
    return float(np.max(np.abs(values[mask])))


def overshoot(e, mask):
    """After the largest |e| in ``mask``, the largest excursion of e with the opposite sign (>= 0)."""
    rows = np.flatnonzero(mask)
    values = e[rows]
    peak = int(np.argmax(np.abs(values)))
    sign = math.copysign(1.0, values[peak])
    return max(0.0, float(np.max(-sign * values[peak:]))), float(values[peak])


def deg(value_rad):
    from ...display import to_display_angle

    return float(to_display_angle(value_rad))


def flap_signals(series, kind="actual"):
    """The three flap deflections [rad]: actual (``servos.delta_*``) or commanded (``controller.u_*``)."""
    prefix = "servos.delta_" if kind == "actual" else "controller.u_"
    return {flap: series[f"{prefix}{flap}"] for flap in FLAPS if f"{prefix}{flap}" in series}


def total_variation(values, mask):
    return float(np.sum(np.abs(np.diff(values[mask])))) if mask.sum() > 1 else 0.0


def rms(values, mask):
    return float(np.sqrt(np.mean(np.square(values[mask]))))


def flap_rate_spectrum(values, dt):
    """(frequencies [Hz], power) of the flap rate d(delta)/dt: Hann-windowed periodogram, mean removed."""
    rate = np.diff(values) / dt
    rate = rate - rate.mean()
    window = np.hanning(len(rate))
    power = np.abs(np.fft.rfft(rate * window)) ** 2
    return np.fft.rfftfreq(len(rate), dt), power


def spectral_measures(series, mask, kind="actual", decimation=1):
    """Summed over the three flaps in the rows ``mask``: RMS flap rate [rad/s], spectral centroid of the
    flap rate [Hz], fraction of flap-rate power above :data:`HIGH_FREQUENCY`."""
    t = series["time"]
    rows = np.flatnonzero(mask)
    rows = rows[(rows - 1) % decimation == 0] if decimation > 1 else rows
    if len(rows) < 16:
        raise NotComparable("too few rows for a spectrum")
    dt = float(t[rows[1]] - t[rows[0]])
    total, rate_sq, count = None, 0.0, 0
    for values in flap_signals(series, kind).values():
        v = values[rows]
        f, p = flap_rate_spectrum(v, dt)
        total = p if total is None else total + p
        rate_sq += float(np.sum((np.diff(v) / dt) ** 2))
        count += len(v) - 1
    energy = float(total.sum())
    if energy == 0.0:
        return {"rms_rate": 0.0, "centroid": 0.0, "high_fraction": 0.0}
    return {"rms_rate": math.sqrt(rate_sq / count), "centroid": float(np.sum(f * total) / energy),
            "high_fraction": float(total[f >= HIGH_FREQUENCY].sum() / energy)}


# -- gain-scheduling steps -------------------------------------------------------------------------------------------

def reference_steps(series):
    """Rows where ``environment.altitude_ref`` jumps (after the controller start)."""
    ref = series["environment.altitude_ref"]
    rows = np.flatnonzero(np.diff(ref) != 0.0) + 1
    return [int(r) for r in rows if series["time"][r] >= CONTROL_START]


def settling_time(t, y, rows, band):
    """Time after ``rows[0]`` until |y| stays within ``band`` to the end of ``rows``; None if it never does."""
    outside = np.flatnonzero(np.abs(y[rows]) > band)
    if not len(outside):
        return 0.0
    last = outside[-1]
    if last == len(rows) - 1:
        return None
    return float(t[rows[last + 1]] - t[rows[0]])


def step_responses(series):
    """One dict per altitude-reference step: time, speed, settling times (s or None), peaks, deflection."""
    t, ref = series["time"], series["environment.altitude_ref"]
    e = altitude_error(series)
    steps = reference_steps(series)
    results = []
    for k, row in enumerate(steps):
        end = steps[k + 1] if k + 1 < len(steps) else len(t)
        rows = np.arange(row, end)
        before = np.flatnonzero((t >= t[row] - 2.0) & (t < t[row]))
        size = float(ref[row] - ref[row - 1])
        entry = {"step": k + 1, "t": float(t[row]), "U": float(series["environment.U"][row]), "size": size,
                 "window": float(t[end - 1] - t[row]),
                 "depth_settling": settling_time(t, e, rows, SETTLING_FRACTION * abs(size)),
                 "peak_e": float(np.max(np.abs(e[rows])))}
        for name, column in (("roll", "vehicle.phi"), ("pitch", "vehicle.theta")):
            y = series[column]
            peak = float(np.max(np.abs(y[rows])))
            noise = float(np.sqrt(np.mean(y[before] ** 2))) if len(before) else 0.0
            entry[f"peak_{name}"] = peak
            entry[f"{name}_noise"] = noise
            entry[f"{name}_excited"] = peak > EXCITATION_RATIO * noise
            entry[f"{name}_settling"] = settling_time(t, y, rows, SETTLING_FRACTION * peak)
        deltas = {}
        for flap, values in flap_signals(series).items():
            deltas[flap] = float(np.max(np.abs(values[rows] - values[row - 1])))
        entry["deflection"] = max(deltas.values()) if deltas else math.nan
        entry["deflections"] = deltas
        results.append(entry)
    return results


def is_decreasing(values, tolerance=0.0):
    """Non-increasing within ``tolerance`` step to step, and the last below the first; None counts as infinite."""
    v = [math.inf if x is None else x for x in values]
    if len(v) < 2:
        return False
    return all(b <= a + tolerance for a, b in zip(v, v[1:])) and v[-1] < v[0]


# -- claims ----------------------------------------------------------------------------------------------------------

@dataclass
class ClaimResult:
    """One row of the claims table."""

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
    id: str
    section: str
    statement: str      # the paper's words (abridged)
    paper: str          # the paper's number
    definition: str     # what we measure, precisely
    measure: Callable   # runs -> (measured text, verdict, reason)

    def evaluate(self, runs) -> ClaimResult:
        result = ClaimResult(self.id, self.section, self.statement, self.paper, self.definition)
        try:
            result.measured, result.verdict, result.reason = self.measure(runs)
        except NotComparable as why:
            result.measured, result.verdict, result.reason = "–", NOT_COMPARABLE, str(why)
        except Exception as error:  # noqa: BLE001 - a bug in one measurement must not cost the whole report
            result.measured, result.verdict = "–", NOT_COMPARABLE
            result.reason = f"{MEASUREMENT_ERROR}: {type(error).__name__}: {error}"
        return result


CLAIMS: List[Claim] = []
QUALITATIVE: List[Claim] = []


def claim(registry, id, section, statement, paper, definition):
    def register(function):
        registry.append(Claim(id, section, statement, paper, definition, function))
        return function
    return register


def length(value_m):
    """A depth error for people: cm below 1 m, else m."""
    if value_m != value_m:
        return "–"
    if abs(value_m) < 0.01:
        return f"{value_m * 100:.2f} cm"
    if abs(value_m) < 1.0:
        return f"{value_m * 100:.1f} cm"
    return f"{value_m:.2f} m"


def angle(value_rad):
    d = deg(value_rad)
    return f"{d:.3f}°" if abs(d) < 0.1 else f"{d:.2f}°"


def seconds(value):
    return "not settled" if value is None else f"{value:.1f} s"


def bound_verdict(value, limit):
    return (HOLDS, "") if value < limit else (FAILS, f"{ratio(value, limit):.3g}× the paper's bound")


def ratio(a, b):
    """a / b, infinite for b = 0 (nan for 0 / 0)."""
    if b == 0:
        return math.nan if a == 0 else math.copysign(math.inf, a)
    return a / b


def approx_verdict(value, target):
    r = ratio(value, target)
    if abs(r - 1.0) <= APPROX_TOLERANCE:
        return HOLDS, f"{r:.2f}× the paper's value"
    return FAILS, f"{r:.2f}× the paper's value (tolerance ±{APPROX_TOLERANCE:.0%})"


def _course(runs, name):
    run = runs.get(name)
    if run is None:
        raise NotComparable(f"{name}: not run")
    return Course(run)


DEG = math.pi / 180.0

# V-B, LQR, nominal ------------------------------------------------------------------------------------------------

STEADY_DEFINITION = (f"max |e| over the steady flats: rows on a flat segment ≥ {STEADY_AFTER:g} s after the vehicle "
                     "entered it (the plateau after the slope and the flat after the downward ledge)")
LEDGE_DEFINITION = ("window: from entering the downward ledge (x = 69.3 m) to the end of the flat after it "
                    "(end of run at x = 107.5 m for the nominal course)")


@claim(CLAIMS, "B-L1", "V-B LQR", "Flat terrain, steady state: depth error below 2 cm", "< 2 cm", STEADY_DEFINITION)
def _b_l1(runs):
    c = _course(runs, "ledges")
    value = max_abs(c.e, c.steady_flats())
    return length(value), *bound_verdict(value, 0.02)


@claim(CLAIMS, "B-L2", "V-B LQR",
       "Slope: a small steady-state depth error persists, eliminated on the following flat",
       "error on slope, ≈ 0 on the flat after it",
       "mean e over the slope window (second half of the constant-gradient part, x ≈ 20.5–29.3 m) against "
       "mean |e| over the last 1 s on the plateau before the downward ledge; holds if the latter is < 2 cm "
       "and smaller than the former")
def _b_l2(runs):
    c = _course(runs, "ledges")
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
    c = _course(runs, "ledges")
    value = max_abs(c.e, c.ledge_window())
    verdict, reason = bound_verdict(value, 0.02)
    if verdict == FAILS:
        reason += ("; the 1.02 m ledge passes under the vehicle in ≈ 1 s at 5 m/s: a 2 cm peak needs ≈ 1 m/s of "
                   "heave within that second, with no preview of the seabed (the sonar looks straight down)")
    return length(value), verdict, reason


@claim(CLAIMS, "B-L4", "V-B LQR", "Roll and pitch errors below 0.20° in steady state", "< 0.20°",
       "max |φ| and max |θ| over the steady flats (as B-L1)")
def _b_l4(runs):
    return _roll_pitch_bound(_course(runs, "ledges"), "steady", 0.20 * DEG)


def _roll_pitch_bound(c, window, limit):
    mask = c.steady_flats() if isinstance(window, str) else window
    roll, pitch = max_abs(c.s["vehicle.phi"], mask), max_abs(c.s["vehicle.theta"], mask)
    text = f"roll {angle(roll)}, pitch {angle(pitch)}"
    if max(roll, pitch) < limit:
        return text, HOLDS, ""
    return text, FAILS, " and ".join(n for n, v in (("roll", roll), ("pitch", pitch)) if v >= limit) + " above"


@claim(CLAIMS, "B-L5", "V-B LQR", "Downward ledge: pitch error briefly increases to 0.51°", "0.51°",
       "max |θ| in the ledge window (as B-L3)")
def _b_l5(runs):
    c = _course(runs, "ledges")
    value = max_abs(c.s["vehicle.theta"], c.ledge_window())
    return angle(value), *approx_verdict(value, 0.51 * DEG)


@claim(CLAIMS, "B-L6", "V-B LQR", "Tail fin angle u3 reaches a maximum of 3°", "3°",
       "max |δ_tail| (actual servo deflection) over the run after the controller start")
def _b_l6(runs):
    c = _course(runs, "ledges")
    value = max_abs(c.s["servos.delta_tail"], c.after_start())
    return angle(value), *approx_verdict(value, 3.0 * DEG)


# V-B, PID, nominal ------------------------------------------------------------------------------------------------

@claim(CLAIMS, "B-P1", "V-B PID", "Slope: smaller steady-state depth error than the LQR", "PID < LQR",
       "|mean e| over the slope window (as B-L2), PID against LQR")
def _b_p1(runs):
    lqr, pid = _course(runs, "ledges"), _course(runs, "ledges_pid")
    a, b = (abs(float(np.mean(c.e[c.slope_window()]))) for c in (lqr, pid))
    return f"PID {length(b)}, LQR {length(a)}", *((HOLDS, "") if b < a else (FAILS, "PID's slope error is larger"))


@claim(CLAIMS, "B-P2", "V-B PID", "After the slope, where the terrain turns flat: 9 cm overshoot (integral windup)",
       "9 cm", "overshoot (opposite-sign excursion after the largest |e|) from the end of the slope's "
       "constant-gradient part (x = 29.3 m) to the downward ledge, the sign taken from the slope window's mean e")
def _b_p2(runs):
    c = _course(runs, "ledges_pid")
    sign = math.copysign(1.0, float(np.mean(c.e[c.slope_window()])))
    mask = c.after_slope_window()
    value = max(0.0, float(np.max(-sign * c.e[mask])))
    return length(value), *approx_verdict(value, 0.09)


@claim(CLAIMS, "B-P3", "V-B PID", "Downward ledge: responds rapidly with an overshoot below 5 cm", "< 5 cm",
       "overshoot (opposite-sign excursion after the largest |e|) in the ledge window (as B-L3)")
def _b_p3(runs):
    c = _course(runs, "ledges_pid")
    value, peak = overshoot(c.e, c.ledge_window())
    verdict, reason = bound_verdict(value, 0.05)
    return f"{length(value)} (peak error {length(peak)})", verdict, reason


@claim(CLAIMS, "B-P4", "V-B PID", "Roll and pitch errors below 0.2° in steady state (comparable to the LQR)",
       "< 0.2°", "max |φ| and max |θ| over the steady flats (as B-L1)")
def _b_p4(runs):
    return _roll_pitch_bound(_course(runs, "ledges_pid"), "steady", 0.20 * DEG)


@claim(CLAIMS, "B-P5", "V-B PID", "Downward ledge: pitch error briefly reaches 0.57°", "0.57°",
       "max |θ| in the ledge window (as B-L3)")
def _b_p5(runs):
    c = _course(runs, "ledges_pid")
    value = max_abs(c.s["vehicle.theta"], c.ledge_window())
    return angle(value), *approx_verdict(value, 0.57 * DEG)


@claim(CLAIMS, "B-P6", "V-B PID", "Tail fin angle u3 reaches a maximum of 5.9°", "5.9°", "as B-L6")
def _b_p6(runs):
    c = _course(runs, "ledges_pid")
    value = max_abs(c.s["servos.delta_tail"], c.after_start())
    return angle(value), *approx_verdict(value, 5.9 * DEG)


@claim(CLAIMS, "B-P7", "V-B PID", "… approximately twice the LQR's tail deflection", "≈ 2×",
       "max |δ_tail| of the PID over that of the LQR (as B-L6)")
def _b_p7(runs):
    lqr, pid = _course(runs, "ledges"), _course(runs, "ledges_pid")
    a, b = (max_abs(c.s["servos.delta_tail"], c.after_start()) for c in (lqr, pid))
    r = ratio(b, a)
    return f"{r:.2f}× (PID {angle(b)}, LQR {angle(a)})", *approx_verdict(r, 2.0)


# V-C, disturbances -------------------------------------------------------------------------------------------------

DISTURBED_STEADY = (f"max |e| over the steady flats (≥ {STEADY_AFTER:g} s after entering a flat) inside the disturbed "
                    "window x = 52–148 m")


@claim(CLAIMS, "C-L1", "V-C LQR", "Disturbed, flat terrain: depth error below 6.5 cm", "< 6.5 cm", DISTURBED_STEADY)
def _c_l1(runs):
    c = _course(runs, "ledges_disturbed")
    value = max_abs(c.e, c.steady_flats(*_disturbed_range(c)))
    return length(value), *bound_verdict(value, 0.065)


def _disturbed_range(c):
    return (float(c.run.parameter("environment", "disturbance_x_start", 52.0)),
            float(c.run.parameter("environment", "disturbance_x_end", 148.0)))


@claim(CLAIMS, "C-L2", "V-C LQR", "Disturbed, downward ledge: transient peak depth error 0.77 m", "0.77 m",
       "max |e| in the ledge window (from x = 69.3 m to the end of the flat after the ledge, x = 110 m)")
def _c_l2(runs):
    c = _course(runs, "ledges_disturbed")
    value = max_abs(c.e, c.ledge_window())
    return length(value), *approx_verdict(value, 0.77)


@claim(CLAIMS, "C-L3", "V-C LQR", "Disturbed: roll and pitch errors below 0.5° in steady state", "< 0.5°",
       "max |φ| and max |θ| over the steady flats inside the disturbed window (as C-L1)")
def _c_l3(runs):
    c = _course(runs, "ledges_disturbed")
    return _roll_pitch_bound(c, c.steady_flats(*_disturbed_range(c)), 0.5 * DEG)


@claim(CLAIMS, "C-L4", "V-C LQR", "Disturbed, downward ledge: transient pitch error peak 0.62°", "0.62°",
       "max |θ| in the ledge window (as C-L2)")
def _c_l4(runs):
    c = _course(runs, "ledges_disturbed")
    value = max_abs(c.s["vehicle.theta"], c.ledge_window())
    return angle(value), *approx_verdict(value, 0.62 * DEG)


@claim(CLAIMS, "C-P1", "V-C PID", "Disturbed, flat terrain: depth error below 0.11 m", "< 0.11 m",
       DISTURBED_STEADY)
def _c_p1(runs):
    c = _course(runs, "ledges_disturbed_pid")
    value = max_abs(c.e, c.steady_flats(*_disturbed_range(c)))
    return length(value), *bound_verdict(value, 0.11)


@claim(CLAIMS, "C-P2", "V-C PID", "Disturbed, downward ledge: transient peak depth error 0.64 m", "0.64 m",
       "as C-L2")
def _c_p2(runs):
    c = _course(runs, "ledges_disturbed_pid")
    value = max_abs(c.e, c.ledge_window())
    return length(value), *approx_verdict(value, 0.64)


@claim(CLAIMS, "C-P3", "V-C PID", "… slightly lower than the LQR's", "PID < LQR", "C-P2 against C-L2")
def _c_p3(runs):
    lqr, pid = _course(runs, "ledges_disturbed"), _course(runs, "ledges_disturbed_pid")
    a, b = (max_abs(c.e, c.ledge_window()) for c in (lqr, pid))
    return (f"PID {length(b)}, LQR {length(a)}",
            *((HOLDS, f"PID/LQR = {ratio(b, a):.2f}") if b < a else (FAILS, f"PID/LQR = {ratio(b, a):.2f}")))


@claim(CLAIMS, "C-P4", "V-C PID", "Disturbed: roll errors more prominent than nominal but below 0.1°", "< 0.1°",
       "max |φ| over the whole disturbed window x = 52–148 m")
def _c_p4(runs):
    c = _course(runs, "ledges_disturbed_pid")
    value = max_abs(c.s["vehicle.phi"], c.disturbed_window())
    return angle(value), *bound_verdict(value, 0.1 * DEG)


@claim(CLAIMS, "C-P5", "V-C PID", "Disturbed: roll and pitch errors both within 0.5°", "< 0.5°",
       "max |φ| and max |θ| over the whole disturbed window x = 52–148 m")
def _c_p5(runs):
    c = _course(runs, "ledges_disturbed_pid")
    return _roll_pitch_bound(c, c.disturbed_window(), 0.5 * DEG)


# V-D, gain scheduling ---------------------------------------------------------------------------------------------

def _steps(runs, name):
    run = runs.get(name)
    if run is None or run.series is None:
        raise NotComparable(f"{name}: no results")
    if run.status != "completed":
        raise NotComparable(f"{name}: the run {run.status} at t = {run.info.get('end_time', float('nan')):.1f} s")
    steps = step_responses(run.series)
    if len(steps) < 2:
        raise NotComparable(f"{name}: {len(steps)} reference step(s) in the run (ends at t = "
                            f"{run.series['time'][-1]:.1f} s); at least 2 needed")
    return steps


def _speeds(steps):
    return ", ".join(f"{s['U']:.1f}" for s in steps) + " m/s"


def _settling_claim(runs, quantity):
    steps = _steps(runs, "gain_schedule")
    values = [s[f"{quantity}_settling"] for s in steps]
    text = " → ".join(seconds(v) for v in values) + f" (at {_speeds(steps)})"
    if quantity != "depth" and not all(s[f"{quantity}_excited"] for s in steps):
        quiet = [str(s["step"]) for s in steps if not s[f"{quantity}_excited"]]
        return text, NOT_COMPARABLE, (f"the symmetric depth step hardly excites {quantity} in our model: at step(s) "
                                      f"{', '.join(quiet)} its peak is under {EXCITATION_RATIO:g}× the sensor-noise "
                                      f"level before the step")
    if is_decreasing(values, SETTLING_TOLERANCE):
        return text, HOLDS, ""
    return text, FAILS, "not non-increasing from step to step"


GAIN_DEFINITION = ("gain_schedule run (LQR): per altitude-reference step, the time until {what}, within the window "
                   "to the next step; holds if non-increasing step to step (±{tol:g} s) and the last below the first")


@claim(CLAIMS, "D-1", "V-D LQR", "Settling time of the depth error decreases as the surge velocity increases",
       "decreasing", GAIN_DEFINITION.format(what=f"|e| stays within {SETTLING_FRACTION:.0%} of the step (5 cm)",
                                            tol=SETTLING_TOLERANCE))
def _d_1(runs):
    return _settling_claim(runs, "depth")


@claim(CLAIMS, "D-2", "V-D LQR", "Settling time of the roll error decreases as the surge velocity increases",
       "decreasing", GAIN_DEFINITION.format(what=f"|φ| stays within {SETTLING_FRACTION:.0%} of its peak after the step",
                                            tol=SETTLING_TOLERANCE))
def _d_2(runs):
    return _settling_claim(runs, "roll")


@claim(CLAIMS, "D-3", "V-D LQR", "Settling time of the pitch error decreases as the surge velocity increases",
       "decreasing", GAIN_DEFINITION.format(what=f"|θ| stays within {SETTLING_FRACTION:.0%} of its peak after the step",
                                            tol=SETTLING_TOLERANCE))
def _d_3(runs):
    return _settling_claim(runs, "pitch")


@claim(CLAIMS, "D-4", "V-D LQR", "Higher velocities require smaller control surface deflections",
       "decreasing", "per step, the largest |δ − δ(before the step)| of the three flaps (actual deflections); holds "
                     "if non-increasing step to step and the last below the first")
def _d_4(runs):
    steps = _steps(runs, "gain_schedule")
    values = [s["deflection"] for s in steps]
    text = " → ".join(angle(v) for v in values) + f" (at {_speeds(steps)})"
    return text, *((HOLDS, "") if is_decreasing(values) else (FAILS, "not non-increasing from step to step"))


# -- qualitative results ----------------------------------------------------------------------------------------------

def _actuation(c, mask):
    flaps = flap_signals(c.s)
    return (sum(total_variation(v, mask) for v in flaps.values()),
            math.sqrt(sum(rms(v, mask) ** 2 for v in flaps.values())))


@claim(QUALITATIVE, "Q-1", "abstract, V-B, V-C, conclusion",
       "The LQR needs markedly less flap actuation than the PID", "LQR < PID",
       "total variation Σ|Δδ| summed over the three flaps, and RMS deflection √(Σ RMS(δ)²), actual deflections, "
       "after the controller start; nominal and disturbed runs. Holds if the LQR is lower in all four")
def _q_1(runs):
    parts, lower = [], []
    for group, (a, b) in (("nominal", ("ledges", "ledges_pid")), ("disturbed", ("ledges_disturbed",
                                                                               "ledges_disturbed_pid"))):
        lqr, pid = _course(runs, a), _course(runs, b)
        (tv_l, rms_l), (tv_p, rms_p) = _actuation(lqr, lqr.after_start()), _actuation(pid, pid.after_start())
        parts.append(f"{group}: TV LQR {angle(tv_l)} / PID {angle(tv_p)} (PID {ratio(tv_p, tv_l):.2f}×), "
                     f"RMS LQR {angle(rms_l)} / PID {angle(rms_p)} (PID {ratio(rms_p, rms_l):.2f}×)")
        lower += [tv_l < tv_p, rms_l < rms_p]
    return "; ".join(parts), *((HOLDS, "") if all(lower) else (FAILS, "the LQR is not lower in every measure"))


@claim(QUALITATIVE, "Q-2", "V-C", "Under disturbances the PID's deflections change more rapidly, with higher "
       "frequency content", "PID > LQR",
       f"in the disturbed window: RMS flap rate, spectral centroid of the flap rate and fraction of its power above "
       f"{HIGH_FREQUENCY:g} Hz (Hann periodogram, summed over the flaps), actual deflections at 200 Hz; commanded "
       f"(controller output at its own rate) in brackets. Holds if the PID is higher in all three (actual)")
def _q_2(runs):
    values = {}
    for name in ("ledges_disturbed", "ledges_disturbed_pid"):
        c = _course(runs, name)
        mask = c.disturbed_window()
        decimation = int(round(c.run.info.get("step_sizes", {}).get("controller", 0.02)
                               / c.run.info.get("base_step", 0.005)))
        values[name] = (spectral_measures(c.s, mask), spectral_measures(c.s, mask, "commanded", decimation))
    (la, lc), (pa, pc) = values["ledges_disturbed"], values["ledges_disturbed_pid"]
    text = (f"RMS rate LQR {deg(la['rms_rate']):.3g} / PID {deg(pa['rms_rate']):.3g} °/s "
            f"[{deg(lc['rms_rate']):.3g} / {deg(pc['rms_rate']):.3g}]; "
            f"centroid LQR {la['centroid']:.2f} / PID {pa['centroid']:.2f} Hz [{lc['centroid']:.2f} / "
            f"{pc['centroid']:.2f}]; power > {HIGH_FREQUENCY:g} Hz LQR {la['high_fraction']:.1%} / PID "
            f"{pa['high_fraction']:.1%} [{lc['high_fraction']:.1%} / {pc['high_fraction']:.1%}]")
    higher = [pa[k] > la[k] for k in ("rms_rate", "centroid", "high_fraction")]
    return text, *((HOLDS, "") if all(higher) else (FAILS, "the PID is not higher in every measure"))


@claim(QUALITATIVE, "Q-3", "abstract", "The LQR is markedly more robust to disturbances than the PID", "LQR < PID",
       "RMS e and RMS φ in the disturbed window x = 52–148 m; holds if the LQR is lower in both")
def _q_3(runs):
    lqr, pid = _course(runs, "ledges_disturbed"), _course(runs, "ledges_disturbed_pid")
    (e_l, r_l), (e_p, r_p) = ((rms(c.e, c.disturbed_window()), rms(c.s["vehicle.phi"], c.disturbed_window()))
                              for c in (lqr, pid))
    text = f"RMS e LQR {length(e_l)} / PID {length(e_p)}; RMS roll LQR {angle(r_l)} / PID {angle(r_p)}"
    return text, *((HOLDS, "") if e_l < e_p and r_l < r_p else (FAILS, "the LQR is not lower in both"))


@claim(QUALITATIVE, "Q-4", "V-C LQR", "Under disturbances the LQR's port and starboard flaps move asymmetrically "
       "(active roll-disturbance rejection)", "asymmetric",
       "RMS of the differential deflection (δ_port − δ_stbd)/2 over x = 52–107.5 m, disturbed against nominal LQR "
       "run; holds if the disturbed one is more than twice the nominal")
def _q_4(runs):
    nominal, disturbed = _course(runs, "ledges"), _course(runs, "ledges_disturbed")
    values = []
    for c in (nominal, disturbed):
        mask = c._check((c.x >= 52.0) & (c.x <= 107.5), "x = 52–107.5 m")
        values.append(rms(0.5 * (c.s["servos.delta_port"] - c.s["servos.delta_stbd"]), mask))
    text = f"nominal {angle(values[0])}, disturbed {angle(values[1])}"
    return text, *((HOLDS, f"{ratio(values[1], values[0]):.1f}×") if values[1] > 2 * values[0]
                   else (FAILS, "the differential deflection is not markedly larger"))


@claim(QUALITATIVE, "Q-5", "V-D", "Settling time falls and deflections shrink as the speed rises (both controllers)",
       "decreasing", "the step table of the gain-scheduling figure: depth settling and largest flap deflection change "
                     "per step (as D-1, D-4) for LQR and PID")
def _q_5(runs):
    parts, good = [], []
    for name, label in (("gain_schedule", "LQR"), ("gain_schedule_pid", "PID")):
        steps = _steps(runs, name)
        settle = [s["depth_settling"] for s in steps]
        defl = [s["deflection"] for s in steps]
        parts.append(f"{label}: settling {' → '.join(seconds(v) for v in settle)}; deflection "
                     f"{' → '.join(angle(v) for v in defl)}")
        good.append(is_decreasing(settle, SETTLING_TOLERANCE) and is_decreasing(defl))
    return "; ".join(parts), *((HOLDS, "") if all(good) else
                               (FAILS, "not for " + " and ".join(l for l, g in zip(("LQR", "PID"), good) if not g)))


@claim(QUALITATIVE, "Q-6", "V-A", "The PID was tuned to the LQR's depth settling time on flat terrain", "equal",
       f"depth settling (within {SETTLING_FRACTION:.0%} of the step) after the gain_schedule runs' step at 5 m/s, "
       f"PID against LQR; holds within ±{APPROX_TOLERANCE:.0%}")
def _q_6(runs):
    a, b = _steps(runs, "gain_schedule")[-1], _steps(runs, "gain_schedule_pid")[-1]
    if a["depth_settling"] is None or b["depth_settling"] is None:
        return f"LQR {seconds(a['depth_settling'])}, PID {seconds(b['depth_settling'])}", FAILS, \
            "a controller did not settle in the window"
    text = f"LQR {seconds(a['depth_settling'])}, PID {seconds(b['depth_settling'])} (at {a['U']:.1f} m/s)"
    if a["depth_settling"] == 0:
        return text, NOT_COMPARABLE, "no settling to compare"
    return text, *approx_verdict(b["depth_settling"], a["depth_settling"])


def evaluate(runs, registry=None):
    """Evaluate ``registry`` (default :data:`CLAIMS`) on ``runs`` (``{name: Run}``)."""
    return [c.evaluate(runs) for c in (CLAIMS if registry is None else registry)]


# -- linearisation ------------------------------------------------------------------------------------------------------

def _seavis_core():
    """Import the plain-Python model cores from the repository's ``components/`` folder.

    THE ONE PLACE the orchestrator reaches into ``components/``: the package does not install
    the cores (they travel inside each FMU), but the linearisation figure needs
    ``seavis_core.vehicle`` and ``seavis_core.linearise`` themselves. ``components/`` goes first
    on ``sys.path`` and any ``seavis_core`` loaded from elsewhere (an FMU's extracted copy, which
    the FMU slaves put on the path) is dropped from the module cache, so these are the repository's.
    """
    import importlib

    path = str(COMPONENTS)
    if sys.path[:1] != [path]:
        if path in sys.path:
            sys.path.remove(path)
        sys.path.insert(0, path)
    for name in [m for m in sys.modules if m.split(".")[0] == "seavis_core"]:
        if not str(getattr(sys.modules[name], "__file__", "") or "").startswith(path):
            del sys.modules[name]
    return importlib.import_module("seavis_core.vehicle"), importlib.import_module("seavis_core.linearise")


#: Tail-flap step of the linearisation figure at 1 m/s [deg]; scaled with 1/U^2 (the same lift at every speed).
LINEAR_STEP_DEG_AT_1 = 0.1
LINEAR_SPEEDS = (1.0, 3.0, 5.0)
LINEAR_DURATION = 4.0
LINEAR_DT = 0.005


def linearisation_responses(speeds=LINEAR_SPEEDS, duration=LINEAR_DURATION, dt=LINEAR_DT):
    """Nonlinear (RK4 on the vehicle core) against linear (RK4 on A(U), B(U)) tail-flap step responses.

    Returns one dict per speed: ``U``, ``delta`` [rad], ``t``, ``z``/``theta`` (nonlinear) and
    ``z_lin``/``theta_lin``, the relative errors (max difference over max nonlinear) and A's eigenvalues.
    """
    vehicle, linearise = _seavis_core()
    results = []
    for U in speeds:
        delta = LINEAR_STEP_DEG_AT_1 * DEG / U ** 2
        model = vehicle.VehicleModel()
        model.inputs = [U, 0.0, 0.0, delta, 0.0, 0.0, 0.0]
        A, B = linearise.linearise(U)
        u = np.array([0.0, 0.0, delta])
        x = np.zeros(6)
        steps = int(round(duration / dt))
        out = np.zeros((steps + 1, 4))
        for k in range(1, steps + 1):
            model.step(dt)
            k1 = A @ x + B @ u
            k2 = A @ (x + 0.5 * dt * k1) + B @ u
            k3 = A @ (x + 0.5 * dt * k2) + B @ u
            k4 = A @ (x + dt * k3) + B @ u
            x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            out[k] = (model.state[1], model.state[5], x[0], x[4])
        t = np.arange(steps + 1) * dt
        entry = {"U": U, "delta": delta, "t": t, "z": out[:, 0], "theta": out[:, 1], "z_lin": out[:, 2],
                 "theta_lin": out[:, 3], "eigenvalues": np.linalg.eigvals(A)}
        for name in ("z", "theta"):
            scale = np.max(np.abs(entry[name]))
            entry[f"{name}_error"] = float(np.max(np.abs(entry[name] - entry[f"{name}_lin"])) / scale) if scale else 0.0
        results.append(entry)
    return results


# -- figures ------------------------------------------------------------------------------------------------------------

COLORS = {"LQR": "tab:blue", "PID": "tab:orange"}


#: In a comparison panel, a run whose peak exceeds the other's this many times is drawn off scale (and noted).
OFF_SCALE_RATIO = 5.0


def _shade_course(ax, disturbed=None):
    for segment in course_segments():
        if segment["kind"] != "flat":
            ax.axvspan(segment["x_start"], segment["x_end"], color="0.85", lw=0, zorder=0)
    if disturbed:
        ax.axvspan(*disturbed, color="tab:red", alpha=0.05, lw=0, zorder=0)


def _panel(ax, x_by_label, y_by_label, ylabel):
    """Plot one quantity of each run; a run that dwarfs the other (it diverged) leaves the scale, with a note."""
    peaks = {}
    for label, y in y_by_label.items():
        ax.plot(x_by_label[label], y, color=COLORS.get(label), lw=1, label=label)
        finite = y[np.isfinite(y)]
        peaks[label] = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 0.0)
    ax.set_ylabel(ylabel)
    if len(peaks) < 2:
        return
    size = {label: max(abs(lo), abs(hi)) for label, (lo, hi) in peaks.items()}
    small, big = sorted(size, key=size.get)[0], sorted(size, key=size.get)[-1]
    if size[small] > 0 and size[big] > OFF_SCALE_RATIO * size[small]:
        lo, hi = peaks[small]
        centre, half = 0.5 * (lo + hi), max(0.5 * (hi - lo), 0.1 * size[small])
        ax.set_ylim(centre - 3 * half, centre + 3 * half)
        ax.text(0.99, 0.95, f"{big} off scale (reaches {peaks[big][0]:.3g} … {peaks[big][1]:.3g})",
                transform=ax.transAxes, ha="right", va="top", fontsize=7, color=COLORS.get(big))


def figure_course(runs_pair, title, disturbed=None):
    """The paper's nominal / disturbed figure: track, altitude error, roll, pitch, flaps (and disturbances) along x."""
    import matplotlib.pyplot as plt

    from ...display import DISPLAY_ANGLE_UNIT, to_display_angle
    from ...html import svg_of as _svg

    rows = 8 if disturbed else 7
    fig, axes = plt.subplots(rows, 1, figsize=(10, 1.55 * rows + 0.6), sharex=True)
    present = [r for r in runs_pair if r.series is not None]
    xs = {r.label: r.series["vehicle.x"] for r in present}
    for run in present:
        axes[0].plot(run.series["vehicle.x"], run.series["vehicle.z"], color=COLORS.get(run.label), lw=1,
                     label=f"{run.label} vehicle")
    _panel(axes[1], xs, {r.label: altitude_error(r.series) * 100 for r in present}, "alt. error [cm]")
    _panel(axes[2], xs, {r.label: to_display_angle(r.series["vehicle.phi"]) for r in present},
           f"roll φ [{DISPLAY_ANGLE_UNIT}]")
    _panel(axes[3], xs, {r.label: to_display_angle(r.series["vehicle.theta"]) for r in present},
           f"pitch θ [{DISPLAY_ANGLE_UNIT}]")
    for ax, flap, name in zip(axes[4:7], FLAPS, ("u1 port", "u2 stbd", "u3 tail")):
        _panel(ax, xs, {r.label: to_display_angle(r.series[f"servos.delta_{flap}"]) for r in present},
               f"{name} [{DISPLAY_ANGLE_UNIT}]")
    if present:
        s = present[0].series
        axes[0].plot(s["vehicle.x"], s["environment.seabed_depth"], color="saddlebrown", lw=2, label="seabed")
        axes[0].plot(s["vehicle.x"], s["environment.seabed_depth"] - s["environment.altitude_ref"], color="grey",
                     ls=":", lw=1, label="reference")
        if disturbed:
            ax = axes[7]
            ax.plot(s["vehicle.x"], s["environment.F_heave"], lw=0.8, label="F_heave [N]")
            ax.plot(s["vehicle.x"], s["environment.M_roll"], lw=0.8, label="M_roll [N·m]")
            ax.plot(s["vehicle.x"], s["environment.M_pitch"], lw=0.8, label="M_pitch [N·m]")
            ax.set_ylabel("disturbance")
            ax.legend(fontsize=7, ncol=3, loc="upper left")
        x_all = np.concatenate([xs[label] for label in xs])
        axes[0].set_xlim(float(x_all.min()), float(x_all.max()))
    axes[0].invert_yaxis()
    axes[0].set_ylabel("depth [m]")
    axes[0].legend(fontsize=7, ncol=4, loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False)
    axes[1].legend(fontsize=7, loc="lower right")
    for ax in axes:
        _shade_course(ax, disturbed=disturbed)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("x along track [m] (grey: slope and ledges" + (", red tint: disturbed window)" if disturbed
                                                                        else ")"))
    fig.tight_layout()
    return title, _svg(fig)


def figure_gain_schedule(runs_pair, title="Gain scheduling: LQR and PID while accelerating 0 → 5 m/s"):
    import matplotlib.pyplot as plt

    from ...display import DISPLAY_ANGLE_UNIT, to_display_angle
    from ...html import svg_of as _svg

    fig, axes = plt.subplots(7, 1, figsize=(10, 12), sharex=True)
    present = [r for r in runs_pair if r.series is not None]
    ts = {r.label: r.series["time"] for r in present}
    _panel(axes[1], ts, {r.label: altitude_error(r.series) * 100 for r in present}, "alt. error [cm]")
    _panel(axes[2], ts, {r.label: to_display_angle(r.series["vehicle.phi"]) for r in present},
           f"roll φ [{DISPLAY_ANGLE_UNIT}]")
    _panel(axes[3], ts, {r.label: to_display_angle(r.series["vehicle.theta"]) for r in present},
           f"pitch θ [{DISPLAY_ANGLE_UNIT}]")
    for ax, flap, name in zip(axes[4:7], FLAPS, ("u1 port", "u2 stbd", "u3 tail")):
        _panel(ax, ts, {r.label: to_display_angle(r.series[f"servos.delta_{flap}"]) for r in present},
               f"{name} [{DISPLAY_ANGLE_UNIT}]")
    if present:
        s = present[0].series
        axes[0].plot(s["time"], s["environment.U"], color="k", lw=1.2, label="U [m/s]")
        twin = axes[0].twinx()
        twin.plot(s["time"], s["environment.altitude_ref"], color="tab:green", lw=1.2, label="altitude ref [m]")
        twin.set_ylabel("alt. ref [m]", color="tab:green")
        for row in reference_steps(s):
            for ax in axes:
                ax.axvline(s["time"][row], color="grey", ls=":", lw=0.8)
    axes[0].set_ylabel("U [m/s]")
    axes[1].legend(fontsize=7, loc="lower left")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s] (dotted: altitude-reference steps of +0.5 m, i.e. depth −0.5 m)")
    fig.tight_layout()
    return title, _svg(fig)


def figure_settling(step_tables, title="Settling time and flap deflection per reference step against speed"):
    import matplotlib.pyplot as plt

    from ...html import svg_of as _svg

    fig, (ax_s, ax_d) = plt.subplots(1, 2, figsize=(10, 3.6))
    styles = {"depth_settling": "-", "pitch_settling": "--", "roll_settling": ":"}
    for label, steps in step_tables.items():
        if not steps:
            continue
        U = [s["U"] for s in steps]
        for key, ls in styles.items():
            values = [math.nan if s[key] is None else s[key] for s in steps]
            ax_s.plot(U, values, ls, marker="o", color=COLORS.get(label), label=f"{label} {key.split('_')[0]}")
        ax_d.plot(U, [deg(s["deflection"]) for s in steps], marker="o", color=COLORS.get(label), label=label)
    ax_s.set_xlabel("U at the step [m/s]")
    ax_s.set_ylabel("settling time [s] (unsettled: gap)")
    ax_d.set_xlabel("U at the step [m/s]")
    ax_d.set_ylabel("largest flap change [deg]")
    for ax in (ax_s, ax_d):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return title, _svg(fig)


def figure_linearisation(responses):
    import matplotlib.pyplot as plt

    from ...html import svg_of as _svg

    fig, axes = plt.subplots(2, len(responses), figsize=(11, 5), sharex=True)
    axes = np.atleast_2d(axes).reshape(2, len(responses))
    for col, r in enumerate(responses):
        axes[0, col].plot(r["t"], r["z"] * 100, lw=1.5, label="nonlinear")
        axes[0, col].plot(r["t"], r["z_lin"] * 100, "--", lw=1.2, label="linear A(U), B(U)")
        axes[1, col].plot(r["t"], np.degrees(r["theta"]), lw=1.5)
        axes[1, col].plot(r["t"], np.degrees(r["theta_lin"]), "--", lw=1.2)
        axes[0, col].set_title(f"U = {r['U']:g} m/s, δ_tail = {np.degrees(r['delta']):.3g}°", fontsize=9)
        axes[1, col].set_xlabel("time [s]")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("depth change [cm]")
    axes[1, 0].set_ylabel("pitch [deg]")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return "Linearisation: nonlinear model against A(U), B(U) after a tail-flap step", _svg(fig)


# -- the report -----------------------------------------------------------------------------------------------------------

EXTRA_STYLE = (".na{color:#777}.verdict{font-weight:600;white-space:nowrap}td.text,th.text{text-align:left}"
               "td.def{font-size:.85em;color:#555;text-align:left;max-width:26em}.summary{font-size:1.05em}")
VERDICT_CLASS = {HOLDS: "ok", FAILS: "bad", NOT_COMPARABLE: "na"}


def _esc(text):
    return html.escape(str(text))


def claims_table(results):
    rows = []
    for r in results:
        rows.append(
            f"<tr><th>{_esc(r.id)}</th><td class=\"text\">{_esc(r.section)}</td><td class=\"text\">{_esc(r.statement)}"
            f"</td><td>{_esc(r.paper)}</td><td class=\"text\">{_esc(r.measured)}</td>"
            f"<td class=\"verdict {VERDICT_CLASS[r.verdict]}\">{_esc(r.verdict)}</td>"
            f"<td class=\"text\">{_esc(r.reason)}</td><td class=\"def\">{_esc(r.definition)}</td></tr>")
    return ("<table><tr><th>id</th><th class=\"text\">section</th><th class=\"text\">paper says</th><th>paper</th>"
            "<th class=\"text\">we measured</th><th>verdict</th><th class=\"text\">why</th>"
            f"<th class=\"text\">measurement</th></tr>{''.join(rows)}</table>")


def _summary(results):
    counts = {v: sum(r.verdict == v for r in results) for v in (HOLDS, FAILS, NOT_COMPARABLE)}
    plural = {HOLDS: "hold", FAILS: "do not hold", NOT_COMPARABLE: "not comparable"}
    return ", ".join(f"<span class=\"{VERDICT_CLASS[v]}\">{n} {plural[v] if n != 1 else v}</span>"
                     for v, n in counts.items())


def runs_table(runs, records=None):
    records = {r["name"]: r for r in (records or [])}
    rows = []
    for experiment in EXPERIMENTS:
        run = runs[experiment.name]
        info = run.info
        env = info.get("parameters", {}).get("environment", {})
        keys = ("profile", "speed_mode", "survey_speed", "acceleration", "altitude_ref_start", "altitude_steps",
                "disturbance_sigma", "disturbance_hold", "disturbance_hold_jitter", "disturbance_x_start",
                "disturbance_x_end", "seed")
        shown = {k: env[k] for k in keys if k in env and not (k.startswith("disturbance_x") and
                                                             not env.get("disturbance_sigma"))}
        status = run.status
        cls = "ok" if status == "completed" else "bad"
        record = records.get(experiment.name)
        if record and record["exit"] != 0:
            last = record["stderr"].strip().splitlines()[-1:] or [""]
            status = f"{status} (exit {record['exit']}: {last[0][:200]})"
        wall = info.get("wall_time_s")
        link = f"<a href=\"{_esc(experiment.name)}/report.html\">{_esc(experiment.name)}</a>"
        rows.append(f"<tr><th>{link}</th><td>{_esc(experiment.controller)}</td><td class=\"text\">"
                    f"{_esc(experiment.figure)}</td><td class=\"{cls}\">{_esc(status)}</td>"
                    f"<td>{info.get('end_time', float('nan')):.1f}</td><td>{'' if wall is None else f'{wall:.1f}'}</td>"
                    f"<td class=\"def\">{_esc(json.dumps(shown))}</td></tr>")
    return ("<table><tr><th>run (its own report)</th><th>controller</th><th class=\"text\">paper figure</th>"
            "<th>status</th><th>simulated [s]</th><th>master wall time [s]</th><th class=\"text\">environment parameters</th></tr>"
            f"{''.join(rows)}</table>")


def steps_table(step_tables):
    rows = []
    for label, steps in step_tables.items():
        for s in steps:
            cells = [label, str(s["step"]), f"{s['t']:.1f}", f"{s['U']:.2f}", length(s["size"]), length(s["peak_e"]),
                     seconds(s["depth_settling"]), angle(s["peak_pitch"]), seconds(s["pitch_settling"]),
                     angle(s["peak_roll"]) + ("" if s["roll_excited"] else " (noise level)"),
                     seconds(s["roll_settling"]), angle(s["deflection"])]
            rows.append("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in cells) + "</tr>")
    head = ("controller", "step", "t [s]", "U [m/s]", "Δ altitude ref", "peak |e|", "depth settling", "peak |θ|",
            "pitch settling", "peak |φ|", "roll settling", "largest flap change")
    return ("<table><tr>" + "".join(f"<th>{_esc(h)}</th>" for h in head) + "</tr>" + "".join(rows) + "</table>")


def linearisation_table(responses):
    rows = []
    for r in responses:
        eig = ", ".join(f"{v.real:.3g}{v.imag:+.3g}j" if abs(v.imag) > 1e-9 else f"{v.real:.3g}"
                        for v in sorted(r["eigenvalues"], key=lambda v: (v.real, v.imag)))
        rows.append(f"<tr><td>{r['U']:g}</td><td>{np.degrees(r['delta']):.4g}</td><td>{r['z_error']:.2%}</td>"
                    f"<td>{r['theta_error']:.2%}</td><td class=\"text\">{_esc(eig)}</td></tr>")
    return ("<table><tr><th>U [m/s]</th><th>δ_tail [deg]</th><th>depth: max |nonlinear − linear| / max |nonlinear|"
            "</th><th>pitch: same</th><th class=\"text\">eigenvalues of A(U) [1/s]</th></tr>" + "".join(rows)
            + "</table>")


def _git_revision():
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return f"{head}{' with uncommitted changes' if dirty else ''}" if head else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


DIFFERENCES = """
<h3>Model (<a href="{model_md}">docs/MODEL.md</a>, deviations D1–D11)</h3>
<ul>
<li><b>D1, the decisive one: lift from the angle of attack α = atan2(w, U), not from θ.</b> The paper's printed
τ puts the pitch angle θ into every lift term. With θ the printed plant is open-loop <i>unstable</i>
(heave/pitch eigenvalues +1.35 ± 3.32j, +4.18 ± 9.96j, +7.00 ± 16.6j at 1, 3, 5 m/s, MODEL.md D1) and its depth is
far more sensitive to pitch: any nose-up θ lifts the whole wing (1520 U² N/rad) whatever the vehicle's motion,
where in ours a pitch changes the depth only through the flight path (ż ≈ w − Uθ) and the lift opposes the heave
velocity. At 5 m/s, 1° of pitch at w = 0 gives {printed_force:.0f} N of heave force in the printed form (an acceleration of
{printed_accel:.1f} m/s² on the vehicle and its added mass), 0 N in ours, where it means a climb of {climb:.3f} m/s through
the kinematics. Our plant is stable, with a slow, lightly damped pitch mode (see the linearisation table above). Every
number of the paper comes from a different plant; settling times, peak errors and deflections cannot be expected to
agree, only the direction of the comparisons.</li>
<li>D2: C_L = α/8 is per degree (7.16 per rad). D3, D5, D11: the printed τ_heave and Coriolis terms have sign and
typesetting slips; we implement −C_RB(ν)ν and lift up = −z. D4: the printed pitch drag is used as the paper's own
cable moment, with l_cable = 0.5 m (our choice; the reference gives none). D6: Munk moment as printed. D9: trimmed
vehicle, no roll restoring moment.</li>
<li>D10: the reference applied roll/pitch rows written in deg/s² as rad/s², so <i>its</i> roll and pitch dynamics were
≈ 57× the written model. Ours are SI throughout: the paper's attitude numbers (0.2°, 0.51°, 0.57°) come from a
vehicle whose attitude answered its flaps and disturbances 57× more strongly.</li>
</ul>
<h3>Parameters and set-up</h3>
<ul>
<li>Vehicle parameters from the reference implementation (shared/reference/README.md); servos with the measured
dead zone and rate law; sensor noise levels are ours (the paper gives none; same seeds for both controllers).</li>
<li>The seabed is the ledges profile reconstructed from the reference's logs, not the HoloOcean scene; our master
is a fixed-step FMI co-simulation (200 Hz plant, 50 Hz controller), not HoloOcean/Unreal.</li>
<li>Nominal course: 21 s (the paper's 100 m from x = 5 m, ending at x = 107.5 m before the upward ledge). The
<code>ledges</code> systems' own default is 25 s (also the upward ledge).</li>
<li>Disturbances: the paper's law n = [0, 0, 2N, 15N, 5N, 0]·(N ~ 𝒩(0, 0.4)), active for x = 52–148 m; each draw held
2 s ± 1 s (uniform; the reference held 1–3 s), seed 1 for both controllers, so both meet the same draws at the same
times. One realisation: the spread over seeds is what <code>python -m orchestrator sweep</code> measures. Run to 30 s
(x = 152.5 m).</li>
<li>Gain scheduling: "five depth reference changes of −0.5 m" read as depth −0.5 m = 0.5 m shallower, i.e. the
<i>altitude</i> reference rises 1.5 → 2.0 → … → 4.0 m at t = 32, 64, 96, 128, 160 s, when U = 1, 2, 3, 4, 5 m/s
(acceleration 5/160 m/s², 5 m/s with the last step), 190 s in all. The paper gives neither the times nor the
acceleration.</li>
</ul>
<h3>Tuning</h3>
<ul>
<li>LQR: the paper's Q = diag(500, 30, 20, 10, 50, 30) and R = diag(11, 11, 19) (m and degree units, converted to SI
once), gains scheduled on a speed grid and interpolated. Discretisation, servo model, depth integral / outer loop and
anti-windup are ours, as <a href="{controllers_md}">docs/CONTROLLERS.md</a> records.</li>
<li>PID: structure of the reference (altitude, roll, pitch channels, integrator reset on sign change), allocation from
our B(U), gains derived and tuned by the rule the paper states — match the LQR's depth settling time on flat terrain
(docs/CONTROLLERS.md). Q-6 above checks that rule on these runs.</li>
<li><b>No tuning was done to hit the paper's numbers.</b> Every weight, gain and parameter above was fixed by the
paper, the reference facts and docs/CONTROLLERS.md's own design rules before these runs; this report only measures.
</li>
</ul>
<h3>Measurements</h3>
<p>Every "we measured" value is defined in <code>orchestrator/paper.py</code> (column "measurement"): which segment,
which window, after what settling time. The paper does not define its windows; ours are stated so that a reader can
disagree precisely. Angles are the vehicle's φ, θ (the references are level), flap angles the actual servo
deflections δ (servos.delta_*), depth errors the ICD altitude error e = altitude_ref − (seabed_depth − z).</p>
"""


@dataclass
class PaperReport:
    """What :func:`write_index` wrote: the page, and the claims and qualitative results in it."""

    path: Path
    claims: List[ClaimResult]
    qualitative: List[ClaimResult]
    runs: dict = field(default_factory=dict)
    records: Optional[list] = None

    def count(self, verdict):
        return sum(r.verdict == verdict for r in self.claims)


def pitch_sensitivity(U=5.0, pitch_deg=1.0):
    """Heave force [N] and acceleration [m/s^2] from ``pitch_deg`` of pitch at w = 0: printed form (θ in the lift)
    and ours (α), and our kinematic climb rate [m/s]. The printed lift is ours evaluated at w' = U tan θ (α = θ)."""
    vehicle, _ = _seavis_core()
    model = vehicle.VehicleModel()
    theta = pitch_deg * DEG
    printed = model.generalised_forces(U * math.tan(theta), 0.0, 0.0, theta, 0.0, U, 0.0, 0.0, 0.0)["lift"][0]
    ours = model.generalised_forces(0.0, 0.0, 0.0, theta, 0.0, U, 0.0, 0.0, 0.0)["lift"][0]
    mass = model.params.mass + model.params.added_mass_heave
    return {"printed_force": abs(printed), "printed_accel": abs(printed) / mass, "ours_force": abs(ours),
            "climb": U * math.sin(theta)}


def differences_html(out):
    """The differences section, with links relative to ``out`` and the computed pitch sensitivity."""
    link = lambda name: html.escape(os.path.relpath(ROOT / "docs" / name, Path(out).resolve()))  # noqa: E731
    return DIFFERENCES.format(model_md=link("MODEL.md"), controllers_md=link("CONTROLLERS.md"),
                              **pitch_sensitivity())


def write_index(out, runs, records=None, linear=True) -> PaperReport:
    """Write ``out/index.html`` (and ``out/claims.json``) from the loaded ``runs``."""
    from ...html import figure_section, page

    out = Path(out)
    claims = evaluate(runs)
    qualitative = evaluate(runs, QUALITATIVE)
    parts = [
        f"<p>The experiments of the paper's Sec. V on our co-simulation: six runs of "
        f"<code>python -m orchestrator run</code> (systems from <code>orchestrator/scenarios.py</code>), measured by "
        f"<code>orchestrator/paper.py</code>. Code revision {_esc(_git_revision())}; generated "
        f"{_esc(time.strftime('%Y-%m-%d %H:%M:%S'))}. How to read it: <code>docs/PAPER.md</code>.</p>",
        "<h2>Runs</h2>", runs_table(runs, records),
        f"<h2>Claims of Sec. V, measured</h2><p class=\"summary\">{len(claims)} claims: {_summary(claims)}.</p>",
        claims_table(claims),
        f"<h2>Qualitative results</h2><p class=\"summary\">{_summary(qualitative)}.</p>", claims_table(qualitative),
    ]
    nominal = (runs["ledges"], runs["ledges_pid"])
    disturbed = (runs["ledges_disturbed"], runs["ledges_disturbed_pid"])
    x_range = _disturbed_window_of(runs["ledges_disturbed"])
    parts.append(figure_section(*figure_course(nominal, GROUP_TITLES["nominal"] + ": LQR and PID, no disturbances")))
    parts.append(figure_section(*figure_course(disturbed, GROUP_TITLES["disturbed"] + ": LQR and PID, same draws",
                                               disturbed=x_range)))
    gain = (runs["gain_schedule"], runs["gain_schedule_pid"])
    parts.append(figure_section(*figure_gain_schedule(gain, GROUP_TITLES["gain_schedule"]
                                                      + ": LQR and PID while accelerating 0 → 5 m/s")))
    tables = {r.label: (step_responses(r.series) if r.series is not None else []) for r in gain}
    parts.append(figure_section(*figure_settling(tables)))
    parts.append("<h2>Reference steps of the gain-scheduling runs</h2>" + steps_table(tables))
    if linear:
        responses = linearisation_responses()
        parts.append(figure_section(*figure_linearisation(responses)))
        parts.append(f"<p>Tail-flap step of {LINEAR_STEP_DEG_AT_1:g}°·(1 m/s / U)² (the same lift at every speed), "
                     f"from level trim, {LINEAR_DURATION:g} s, RK4 at {LINEAR_DT * 1000:g} ms on both: "
                     "<code>seavis_core.vehicle.VehicleModel</code> against <code>seavis_core.linearise.linearise(U)"
                     "</code>. The open-loop vehicle keeps sinking (depth integrates ż) and pitches slowly: its only "
                     "pitch stiffness is the cable moment.</p>" + linearisation_table(responses))
    parts.append("<h2>Differences from the paper, and why</h2>" + differences_html(out))
    document = page("SeaVis: the paper's experiments (Sec. V) reproduced", parts)
    document = document.replace("</style>", EXTRA_STYLE + "</style>", 1)
    path = out / "index.html"
    path.write_text(document, encoding="utf-8")
    (out / "claims.json").write_text(json.dumps({"claims": [r.__dict__ for r in claims],
                                                 "qualitative": [r.__dict__ for r in qualitative]},
                                                indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return PaperReport(path, claims, qualitative, runs, records)


def _disturbed_window_of(run):
    if run.series is None:
        return (52.0, 148.0)
    return (float(run.parameter("environment", "disturbance_x_start", 52.0)),
            float(run.parameter("environment", "disturbance_x_end", 148.0)))


def reproduce(out="reports/paper", ssp_dir="ssp", stop_time_scale=1.0, jobs=None, quiet=False,
              run=True) -> PaperReport:
    """Run the six experiments (unless ``run`` is false: reuse ``out``'s results) and write ``out/index.html``."""
    out = Path(out)
    records = run_experiments(out, ssp_dir, stop_time_scale, jobs, quiet) if run else None
    runs = load_runs(out)
    if not run and all(r.series is None for r in runs.values()):
        raise InputError([Problem(str(out), "-", "holds no results of the paper's runs",
                                  "run `python -m orchestrator paper` without --no-run first")])
    return write_index(out, runs, records)
