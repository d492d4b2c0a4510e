"""The reference implementation's logged 5 m/s runs beside ours: loading, one measurement for both, tables, figures.

The paper's public reference repository logged four runs of its final simulation script on the
ledges course at 5 m/s (``../shared/reference/logs/README.md``): the LQR and its PID, nominal and
disturbed. They are read at run time from a folder holding them under the names of
:data:`REFERENCE_LOG_FILES` (default :data:`DEFAULT_LOG_FOLDER`, where it exists); nothing of them is
copied into the project or its outputs beyond the numbers computed here and the figures.

A log has one row per 200 Hz tick (t = row / 200 s), ``x`` along track [m], ``error_h`` = 1 m −
altitude [m] (the ICD's altitude error, same sign), ``roll`` and ``pitch`` [deg] (the sign of our
``vehicle.phi``, ``vehicle.theta``), the actual flap angles ``u1``, ``u2``, ``u3`` (port,
starboard, tail) [deg], the controller's state ``x1`` … ``x6`` and the body heave acceleration
``acc_z`` [m/s²]; every value rounded to 3 decimals. Each side becomes a :class:`Trace` (SI: m, rad,
s) and :func:`measure_nominal` / :func:`measure_disturbed` measure ours and the log's the same way,
on the same x windows (:func:`nominal_windows`), from the controller start on and only where both
runs have rows (the logs end at x ≈ 102 m).

The log's heave disturbance is not logged: it is estimated as the logged heave acceleration minus
the reference's own heave row (:func:`reference_heave_row`), averaged over each 1 s of the log
(:func:`log_heave_disturbance`).
"""

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Optional

import numpy as np

from ...report.display import DISPLAY_ANGLE_UNIT, to_display_angle, to_display_small_length
from ...report.html import format_number
from ...report.mplsvg import plt, svg_of
from ..icd import (ALTITUDE_REF, DEPTH, DISTURBANCE_ACCEL_HEAVE, FLAPS, PITCH, ROLL, SEABED_DEPTH, TIME, X,
                   deflection)
from ..metrics import altitude_error
from .course import CONTROL_START, course_segments
from .figures import COLORS, shade_course
from .measures import rms, total_variation
from .processes import ROOT
from .runs import DEFAULT_DISTURBANCE_RANGE
from .tables import esc

#: role -> the log's file name (``../shared/reference/logs/README.md`` names the reference repository's own files).
REFERENCE_LOG_FILES = {"ledges": "lqr_ledges_5ms.csv", "ledges_pid": "pid_ledges_5ms.csv",
                       "ledges_disturbed": "lqr_ledges_disturbed_5ms.csv",
                       "ledges_disturbed_pid": "pid_ledges_disturbed_5ms.csv"}
NOMINAL_ROLES = ("ledges", "ledges_pid")
DISTURBED_ROLES = ("ledges_disturbed", "ledges_disturbed_pid")
CONTROLLER_OF = {"ledges": "LQR", "ledges_pid": "PID", "ledges_disturbed": "LQR", "ledges_disturbed_pid": "PID"}
#: Where the logs are looked for by default: ``shared/reference/logs`` beside the project's checkout.
DEFAULT_LOG_FOLDER = ROOT.parent / "shared" / "reference" / "logs"
#: The logs' tick rate [Hz]: row k is at t = k / LOG_RATE.
LOG_RATE = 200.0
#: The columns this module reads from every log.
STATE_COLUMNS = tuple(f"x{i}" for i in range(1, 7))
FLAP_COLUMNS = ("u1", "u2", "u3")
LOG_COLUMNS = ("x", "error_h", "roll", "pitch") + FLAP_COLUMNS + STATE_COLUMNS + ("acc_z",)
#: A log with more rows than this is refused (500 s at 200 Hz; the reference's runs have 4,000).
MAX_LOG_ROWS = 100_000
#: The surge speed of the logged runs [m/s]: their A(U), B(U) and gains are the 5 m/s ones.
LOG_SPEED = 5.0
#: A change of the heave disturbance larger than this [m/s²] from one row to the next counts as a new draw. The
#: nominal logs' 1 s estimates stay within ±0.025 m/s² of 0 (rounding, and the ledge's fast transient).
DRAW_CHANGE = 0.05
#: Relative differences beyond this count as "differs" in the tables' colour (the issue's 10 % band).
AGREEMENT = 0.10


# -- the logs, read as untrusted input ------------------------------------------------------------------------------

@dataclass
class ReferenceLogs:
    """The logs found in ``folder``.

    Attributes
    ----------
    folder : Path
    traces : dict
        ``{role: Trace}`` of every log that could be read (:func:`log_trace`).
    problems : dict
        ``{role: one-line reason}`` of every log that could not (missing, unreadable, a column or a value wrong).
    absent : set
        The roles among them whose file is not there at all.
    """

    folder: Path
    traces: Dict[str, "Trace"] = field(default_factory=dict)
    problems: Dict[str, str] = field(default_factory=dict)
    absent: set = field(default_factory=set)


def read_log(path):
    """``{column: ndarray}`` of the log ``path`` (only :data:`LOG_COLUMNS`), or a one-line reason (str)."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            if header is None:
                return f"{path}: empty (expected a header row naming the columns, then one row per 200 Hz tick)"
            names = [name.strip() for name in header]
            missing = [c for c in LOG_COLUMNS if c not in names]
            if missing:
                return (f"{path}: no column {', '.join(repr(c) for c in missing)} (a log of the reference's final "
                        "script has them; see shared/reference/logs/README.md)")
            where = {c: names.index(c) for c in LOG_COLUMNS}
            values = {c: [] for c in LOG_COLUMNS}
            for line, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != len(names):
                    return f"{path}: line {line} has {len(row)} cells, the header {len(names)}"
                if line - 1 > MAX_LOG_ROWS:
                    return f"{path}: more than {MAX_LOG_ROWS} rows (the reference's logs have 4,000)"
                for column, index in where.items():
                    try:
                        value = float(row[index])
                    except ValueError:
                        value = math.nan
                    if not math.isfinite(value):
                        return f"{path}: line {line}, column {column!r}: {row[index]!r} is not a finite number"
                    values[column].append(value)
    except UnicodeDecodeError:
        return f"{path}: not UTF-8 text (expected the reference's CSV log)"
    except csv.Error as error:
        return f"{path}: not a CSV table ({error})"
    except OSError as error:
        return f"{path}: cannot be read ({error.strerror or error})"
    if len(values["x"]) < 2:
        return f"{path}: {len(values['x'])} data rows, at least 2 needed"
    return {c: np.asarray(v) for c, v in values.items()}


def load_reference_logs(folder=DEFAULT_LOG_FOLDER):
    """Every log of :data:`REFERENCE_LOG_FILES` in ``folder``, each read as untrusted input (never raises for one).

    Returns
    -------
    ReferenceLogs
        A missing folder or file, a file without the columns needed or with a value that is not a finite
        number: a one-line reason in ``problems`` for that role.
    """
    folder = Path(folder)
    logs = ReferenceLogs(folder)
    for role, name in REFERENCE_LOG_FILES.items():
        path = folder / name
        if not path.is_file():
            logs.problems[role] = f"{path}: not found" + ("" if folder.is_dir() else f" (no folder {folder})")
            logs.absent.add(role)
            continue
        read = read_log(path)
        if isinstance(read, str):
            logs.problems[role] = read
        else:
            logs.traces[role] = log_trace(read)
    return logs


def missing_logs_paragraph(logs, roles):
    """A paragraph saying that none of ``roles``' logs was found in the folder, or why those not read could not
    be used ("" when all were read)."""
    problems = [logs.problems[r] for r in roles if r in logs.problems]
    if not problems:
        return ""
    if all(r in logs.absent for r in roles):
        return (f"<p class=\"note\">No reference logs found in {esc(logs.folder)} (expected "
                f"{esc(', '.join(REFERENCE_LOG_FILES[r] for r in roles))}; <code>paper --reference-logs DIR</code> "
                "names another folder).</p>")
    return ("<p class=\"note\">Reference logs not used: " + "; ".join(esc(p) for p in problems) + ".</p>")


# -- one trace, one measurement, for both sides ---------------------------------------------------------------------

@dataclass(frozen=True)
class Trace:
    """One run as plain arrays (SI): time [s], x [m], altitude error [m], pitch and roll [rad], flaps [rad].

    ``heave_disturbance`` [m/s²] is the heave-acceleration disturbance met (ours: recorded; a log's: estimated
    per 1 s, see :func:`log_heave_disturbance`), None where it is not known.
    """

    t: np.ndarray
    x: np.ndarray
    error: np.ndarray
    pitch: np.ndarray
    roll: np.ndarray
    flaps: dict
    heave_disturbance: Optional[np.ndarray] = None


def reference_heave_row(states, flaps_deg, speed=LOG_SPEED):
    """The heave acceleration [m/s²] of the reference's linear model: row 2 of A(U) x + B(U) u.

    The numbers are those of ``shared/reference/README.md`` ("The reference's linear model"), in its units:
    ``states`` [altitude m, its rate m/s, roll deg, roll rate deg/s, −pitch deg, −pitch rate deg/s] (the log's
    ``x1`` … ``x6``, one row per tick) and ``flaps_deg`` [port, starboard, tail] [deg] (the actual angles ``u1`` …
    ``u3``). The heave row is read as written (m/s²); only the roll and pitch rows were read × 180/π.
    """
    a_row = np.array([0.0, -0.0344, 0.0, 0.0, 0.228 * speed ** 2, -0.252 * speed])
    b_row = np.array([-0.0506, -0.0506, -0.0471]) * speed ** 2
    return np.asarray(states) @ a_row + np.asarray(flaps_deg) @ b_row


def log_heave_disturbance(columns):
    """The heave-acceleration disturbance [m/s²] a log met, per row: its 1 s means of ``acc_z`` − heave row.

    The simulator reports at tick k + 1 the acceleration the script handed it at tick k (on the nominal logs this
    pairing leaves 0.011 m/s² RMS, the same row 0.012), so row k + 1's ``acc_z`` is paired with row k's states
    and flaps. The residual is then averaged over each second of the log (rows 200 j … 200 j + 199), and every
    row of that second carries its mean: the logged disturbed runs change their draws only at ticks that are
    multiples of 600 (3 s holds from t = 3 s), so a 1 s mean is one draw plus the model's small mismatch.
    """
    states = np.stack([columns[c] for c in STATE_COLUMNS], axis=1)
    flaps = np.stack([columns[c] for c in FLAP_COLUMNS], axis=1)
    residual = np.zeros(len(columns["x"]))
    residual[1:] = columns["acc_z"][1:] - reference_heave_row(states[:-1], flaps[:-1])
    per_second = int(LOG_RATE)
    means = np.zeros_like(residual)
    for start in range(0, len(residual), per_second):
        means[start:start + per_second] = residual[start:start + per_second].mean()
    return means


def log_trace(columns):
    """A log's columns as a :class:`Trace` (t = row / :data:`LOG_RATE`; degrees to radians)."""
    rows = len(columns["x"])
    return Trace(np.arange(rows) / LOG_RATE, columns["x"], columns["error_h"], np.radians(columns["pitch"]),
                 np.radians(columns["roll"]), {flap: np.radians(columns[c]) for flap, c in zip(FLAPS, FLAP_COLUMNS)},
                 log_heave_disturbance(columns))


def run_trace(run):
    """Our :class:`~.runs.Run` as a :class:`Trace`, or a one-line reason (str) it cannot be measured."""
    if run.series is None:
        return f"{run.experiment.name}: no results"
    if run.status != "completed":
        return f"{run.experiment.name}: the run {run.status}"
    s = run.series
    lacking = [c for c in (TIME, X, DEPTH, SEABED_DEPTH, ALTITUDE_REF, PITCH, ROLL, *map(deflection, FLAPS))
               if c not in s]
    if lacking:
        return f"{run.experiment.name}: results.csv has no column {', '.join(lacking)}"
    return Trace(s[TIME], s[X], altitude_error(s), s[PITCH], s[ROLL], {flap: s[deflection(flap)] for flap in FLAPS},
                 s.get(DISTURBANCE_ACCEL_HEAVE))


def common_x_end(*traces):
    """The last x [m] every trace reaches: both sides are measured only up to it."""
    return float(min(np.max(trace.x) for trace in traces))


def nominal_windows():
    """``{name: (x_lo, x_hi)}`` [m]: the x windows of :func:`measure_nominal`, from the shipped profile's segments.

    "slope": the rising slope with its taper (to where the next segment starts); "plateau": the flat after it, to
    the downward ledge; "ledge": the downward ledge and the flat after it (to the upward ledge); "course": the
    whole track.
    """
    segments = course_segments()
    kinds = [s["kind"] for s in segments]
    slope = next(i for i, k in enumerate(kinds) if k.startswith("slope"))
    ledge = next(i for i, k in enumerate(kinds) if k == "ledge down")
    after_ledge = segments[ledge + 2]["x_start"] if ledge + 2 < len(segments) else math.inf
    return {"slope": (segments[slope]["x_start"], segments[slope + 1]["x_start"]),
            "plateau": (segments[slope + 1]["x_start"], segments[ledge]["x_start"]),
            "ledge": (segments[ledge]["x_start"], after_ledge), "course": (-math.inf, math.inf)}


def window_rows(trace, window, x_end):
    """Rows of ``trace`` from the controller start with x in ``window = [x_lo, x_hi)`` and x <= ``x_end``."""
    lo, hi = window
    return (trace.t >= CONTROL_START) & (trace.x >= lo) & (trace.x < hi) & (trace.x <= x_end)


def peak(values, rows):
    """max |values| over ``rows`` (nan if there are none)."""
    return float(np.max(np.abs(values[rows]))) if rows.any() else math.nan


#: ``(key, what, unit kind)`` of :func:`measure_nominal`, in the table's order; kind "length" or "angle".
NOMINAL_METRICS = (
    ("ledge_peak_error_m", "peak |e| at the downward ledge", "length"),
    ("slope_peak_error_m", "peak |e| on the slope", "length"),
    ("plateau_max_error_m", "max |e| on the plateau", "length"),
    ("peak_pitch_rad", "peak |θ|", "angle"),
    ("peak_roll_rad", "peak |φ|", "angle"),
    *((f"max_abs_delta_{flap}_rad", f"max |δ {flap}|", "angle") for flap in FLAPS),
    *((f"total_variation_delta_{flap}_rad", f"TV δ {flap}", "angle") for flap in FLAPS),
    ("rms_delta_tail_rad", "RMS δ tail", "angle"),
)


def measure_nominal(trace, x_end):
    """The nominal run's metrics (SI) of ``trace`` on :func:`nominal_windows` up to ``x_end``, from t >= 1 s.

    Peaks of |e| per window; peak |θ|, |φ|, each flap's peak |δ| and total variation, and the tail's RMS over
    the whole course window. Keys: those of :data:`NOMINAL_METRICS`.
    """
    rows = {name: window_rows(trace, w, x_end) for name, w in nominal_windows().items()}
    course = rows["course"]
    out = {"ledge_peak_error_m": peak(trace.error, rows["ledge"]),
           "slope_peak_error_m": peak(trace.error, rows["slope"]),
           "plateau_max_error_m": peak(trace.error, rows["plateau"]),
           "peak_pitch_rad": peak(trace.pitch, course), "peak_roll_rad": peak(trace.roll, course)}
    for flap in FLAPS:
        out[f"max_abs_delta_{flap}_rad"] = peak(trace.flaps[flap], course)
        out[f"total_variation_delta_{flap}_rad"] = total_variation(trace.flaps[flap], course)
    out["rms_delta_tail_rad"] = rms(trace.flaps["tail"], course) if course.any() else math.nan
    return out


#: ``(key, what, unit kind)`` of :func:`measure_disturbed`; kind "length", "angle" or "acceleration".
DISTURBED_METRICS = (
    ("rms_error_m", "RMS e", "length"),
    ("rms_delta_tail_rad", "RMS δ tail", "angle"),
    ("sigma_heave_disturbance", "σ of the heave-acceleration disturbance met", "acceleration"),
    ("draw_hold_s", "a draw held for (median)", "time"),
)


def measure_disturbed(trace, window, x_end):
    """Statistics of a disturbed run over the x ``window = [x_lo, x_hi)`` [m] up to ``x_end``, from t >= 1 s.

    RMS altitude error and tail deflection; σ (population standard deviation) of ``trace.heave_disturbance``
    over the rows of the window where it is not zero; how long a draw is held: the median time between the
    changes of the disturbance larger than :data:`DRAW_CHANGE` in the window (nan with fewer than two such
    changes, or where the disturbance is not known).
    """
    rows = window_rows(trace, window, x_end)
    out = {"rms_error_m": rms(trace.error, rows) if rows.any() else math.nan,
           "rms_delta_tail_rad": rms(trace.flaps["tail"], rows) if rows.any() else math.nan,
           "sigma_heave_disturbance": math.nan, "draw_hold_s": math.nan}
    d = trace.heave_disturbance
    if d is not None:
        acting = rows & (d != 0.0)
        if acting.any():
            out["sigma_heave_disturbance"] = float(np.std(d[acting]))
        changes = np.flatnonzero(rows[1:] & (np.abs(np.diff(d)) > DRAW_CHANGE)) + 1
        if len(changes) > 1:
            out["draw_hold_s"] = float(np.median(np.diff(trace.t[changes])))
    return out


def relative_difference(ours, reference):
    """(ours − reference) / |reference|; nan where either is nan or the reference is 0."""
    if not (math.isfinite(ours) and math.isfinite(reference)) or reference == 0.0:
        return math.nan
    return (ours - reference) / abs(reference)


# -- both sides of one role -----------------------------------------------------------------------------------------

@dataclass
class Comparison:
    """One role measured on both sides.

    Attributes
    ----------
    role : str
    x_end : float
        The last x [m] both sides reach (nan when neither could be read).
    windows : dict
        ``{name: (x_lo, x_hi)}`` [m] the metrics were taken on (each up to ``x_end``).
    ours, reference : dict or None
        The metrics (SI) of our run and of the log; None where that side could not be measured.
    problems : list of str
        Why a side is missing (one line each).
    """

    role: str
    x_end: float
    windows: dict
    ours: Optional[dict]
    reference: Optional[dict]
    problems: list

    def rows(self, metrics):
        """``(key, what, kind, reference, ours, relative difference)`` per metric of ``metrics`` (nan if absent)."""
        out = []
        for key, what, kind in metrics:
            reference = self.reference[key] if self.reference else math.nan
            ours = self.ours[key] if self.ours else math.nan
            out.append((key, what, kind, reference, ours, relative_difference(ours, reference)))
        return out


def traces_of(role, our_runs, logs):
    """``(ours, log)``: each side of ``role`` as a :class:`Trace` or a one-line reason (str)."""
    run = our_runs.get(role)
    ours = run_trace(run) if run is not None else f"{role}: no run of ours"
    log = logs.traces.get(role) or logs.problems.get(role, f"{role}: no log")
    return ours, log


def compare(role, our_runs, logs):
    """Our run and the log of ``role`` measured alike, up to the last x both reach: a nominal role by
    :func:`measure_nominal` on :func:`nominal_windows`, a disturbed one by :func:`measure_disturbed` over our run's
    disturbed stretch (without our run, the default stretch)."""
    ours, log = traces_of(role, our_runs, logs)
    present = [t for t in (ours, log) if isinstance(t, Trace)]
    x_end = common_x_end(*present) if present else math.nan
    if role in NOMINAL_ROLES:
        windows = nominal_windows()
        measured = [measure_nominal(t, x_end) if isinstance(t, Trace) else None for t in (ours, log)]
    else:
        run = our_runs.get(role)
        windows = {"disturbed": run.disturbance_range() if run is not None else DEFAULT_DISTURBANCE_RANGE}
        measured = [measure_disturbed(t, windows["disturbed"], x_end) if isinstance(t, Trace) else None
                    for t in (ours, log)]
    return Comparison(role, x_end, windows, *measured, [t for t in (ours, log) if isinstance(t, str)])


# -- the page's tables, figures and data ----------------------------------------------------------------------------

#: How each kind of metric is shown: ``(unit, SI value -> shown value)``.
SHOWN = {"length": ("cm", to_display_small_length), "angle": (DISPLAY_ANGLE_UNIT, to_display_angle),
         "acceleration": ("m/s²", lambda v: v), "time": ("s", lambda v: v)}


def value_cell(value, kind):
    """A metric's value in its display unit, 3 significant digits ("–" for nan)."""
    return f"<td>{format_number(SHOWN[kind][1](value))}</td>"


def difference_cell(difference):
    """A relative difference as a signed percentage, green within :data:`AGREEMENT`, red beyond ("–": none)."""
    if not math.isfinite(difference):
        return "<td class=\"na\">–</td>"
    cls = "ok" if abs(difference) <= AGREEMENT else "bad"
    return f"<td class=\"{cls}\">{'+' if difference >= 0 else '−'}{abs(difference) * 100:.1f} %</td>"


def comparison_table(comparisons, metrics):
    """Per metric: its unit, then per comparison (one per controller) the reference's value, ours, difference."""
    head = "".join(f"<th colspan=\"3\">{esc(CONTROLLER_OF[c.role])}</th>" for c in comparisons)
    sub = "<th>reference</th><th>ours</th><th>difference</th>" * len(comparisons)
    body = []
    rows = [c.rows(metrics) for c in comparisons]
    for i, (key, what, kind) in enumerate(metrics):
        cells = "".join(value_cell(r[i][3], kind) + value_cell(r[i][4], kind) + difference_cell(r[i][5])
                        for r in rows)
        body.append(f"<tr><th class=\"text\">{esc(what)}</th><td>{esc(SHOWN[kind][0])}</td>{cells}</tr>")
    return (f"<table><tr><th class=\"text\" rowspan=\"2\">metric</th><th rowspan=\"2\">unit</th>{head}</tr>"
            f"<tr>{sub}</tr>{''.join(body)}</table>")


def span(window, x_end):
    return f"{window[0]:.1f}–{min(window[1], x_end):.1f} m"


def problems_note(comparisons):
    """A note naming every side that could not be measured ("" when both sides of every comparison were)."""
    problems = [p for c in comparisons for p in c.problems]
    return f"<p class=\"note\">Not measured: {esc('; '.join(problems))}.</p>" if problems else ""


def logs_table(our_runs, logs):
    """The table "the reference's logged runs against ours" for the nominal 5 m/s runs of the LQR and the PID.

    Parameters
    ----------
    our_runs : dict
        ``{role: Run}`` of the published study (:func:`~.studies.study_runs`).
    logs : ReferenceLogs

    Returns
    -------
    str
        HTML: the table and its caption, or the paragraph saying that no log was found (with the folder).
    """
    if not any(role in logs.traces for role in NOMINAL_ROLES):
        return missing_logs_paragraph(logs, NOMINAL_ROLES)
    comparisons = [compare(role, our_runs, logs) for role in NOMINAL_ROLES]
    measured = [c for c in comparisons if math.isfinite(c.x_end)]
    w, end = nominal_windows(), min(c.x_end for c in measured)
    ends = ", ".join(f"{c.x_end:.1f} m ({CONTROLLER_OF[c.role]})" for c in measured)
    caption = (f"<p class=\"note\">The reference's logged runs (read from {esc(logs.folder)}) and ours, measured by "
               "the same function on the same x windows, taken from the shipped ledges profile's segments: the slope "
               f"with its taper x = {span(w['slope'], end)}, the plateau {span(w['plateau'], end)}, the downward "
               f"ledge with the flat after it {span(w['ledge'], end)}; θ, φ and the flaps over the whole course. "
               f"Every window from the controller start (t ≥ {CONTROL_START:g} s) to the last x both runs reach: "
               f"{ends}. e = 1 m − altitude (the log's error_h); δ the actual flap angles (the log's u1, u2, u3); TV "
               "the total variation Σ|Δδ| over the rows (both at 200 Hz; the logs are rounded to 0.001). Difference: "
               f"(ours − reference) / |reference|, green within {AGREEMENT:.0%}.</p>")
    return comparison_table(comparisons, NOMINAL_METRICS) + caption + problems_note(comparisons)


def disturbed_table(our_runs, logs):
    """The two disturbed runs against their logs: statistics only (each is a single realisation of the draws).

    Same parameters and return as :func:`logs_table`.
    """
    if not any(role in logs.traces for role in DISTURBED_ROLES):
        return missing_logs_paragraph(logs, DISTURBED_ROLES)
    comparisons = [compare(role, our_runs, logs) for role in DISTURBED_ROLES]
    windows = ", ".join(f"{span(c.windows['disturbed'], c.x_end)} ({CONTROLLER_OF[c.role]})" for c in comparisons
                        if math.isfinite(c.x_end))
    caption = (f"<p class=\"note\">Statistics over x = {windows}: our run's disturbed stretch, from the controller "
               f"start (t ≥ {CONTROL_START:g} s) to the last x both runs reach. Each run is one realisation of the "
               "draws: compare statistics, not traces. σ of the heave-acceleration disturbance: ours, the population "
               "standard deviation of environment.a_heave over the rows of the window where it is non-zero; the "
               "log's, which the log does not hold, estimated as its heave acceleration (acc_z, one tick later) minus "
               "the heave row (row 2) of the reference's A(U)·x + B(U)·u at U = "
               f"{LOG_SPEED:g} m/s from the logged x1…x6 and u1…u3, averaged per 1 s, over every row of the window. "
               "A draw held for: the median time between changes of that disturbance larger than "
               f"{DRAW_CHANGE:g} m/s².</p>")
    return comparison_table(comparisons, DISTURBED_METRICS) + caption + problems_note(comparisons)


#: The overlays' panels: ``(ylabel, Trace -> values in display units)``.
OVERLAY_PANELS = (
    ("alt. error e [cm]", lambda t: to_display_small_length(t.error)),
    (f"pitch θ [{DISPLAY_ANGLE_UNIT}]", lambda t: to_display_angle(t.pitch)),
    (f"tail δ [{DISPLAY_ANGLE_UNIT}]", lambda t: to_display_angle(t.flaps["tail"])),
)


#: The one entry of :func:`figure_overlays` when no nominal log was found.
OVERLAYS_TITLE = "The reference's logged runs against ours along x"


def overlay_title(role):
    """The title of ``role``'s overlay figure."""
    return f"{CONTROLLER_OF[role]}: the reference's logged run against ours along x (nominal, 5 m/s)"


def figure_overlays(our_runs, logs):
    """Per nominal controller, the log's traces over ours along x: altitude error, pitch, tail deflection.

    Same parameters as :func:`logs_table`.

    Returns
    -------
    list of (str, str)
        ``(title, svg)`` per controller for :func:`orchestrator.report.html.figure_section`; where its log or our run is
        missing, ``(title, paragraph)`` saying which; where no nominal log was found, one ``(OVERLAYS_TITLE,
        paragraph)`` naming the folder.
    """
    if not any(role in logs.traces for role in NOMINAL_ROLES):
        return [(OVERLAYS_TITLE, missing_logs_paragraph(logs, NOMINAL_ROLES))]
    out = []
    for role in NOMINAL_ROLES:
        ours, log = traces_of(role, our_runs, logs)
        if not (isinstance(ours, Trace) and isinstance(log, Trace)):
            out.append((overlay_title(role), problems_note(
                [Comparison(role, math.nan, {}, None, None, [t for t in (ours, log) if isinstance(t, str)])])))
            continue
        x_end = common_x_end(ours, log)
        fig, axes = plt.subplots(len(OVERLAY_PANELS), 1, figsize=(10, 6.2), sharex=True)
        for ax, (ylabel, values) in zip(axes, OVERLAY_PANELS):
            for trace, style in ((ours, dict(color=COLORS.get(CONTROLLER_OF[role]), lw=1.2, label="ours")),
                                 (log, dict(color="k", lw=0.9, ls="--", label="reference's log"))):
                rows = window_rows(trace, (-math.inf, math.inf), x_end)
                ax.plot(trace.x[rows], values(trace)[rows], **style)
            ax.set_ylabel(ylabel)
            shade_course(ax)
            ax.grid(alpha=0.3)
        axes[0].set_xlim(float(min(ours.x[0], log.x[0])), x_end)
        axes[0].legend(fontsize=8, loc="upper right")
        axes[-1].set_xlabel(f"x along track [m] (from t = {CONTROL_START:g} s to x = {x_end:.1f} m; grey: slope "
                            "and ledges)")
        fig.tight_layout()
        out.append((overlay_title(role), svg_of(fig)))
    return out


def json_number(value):
    return float(value) if math.isfinite(value) else None


def comparison_data(comparison, metrics):
    """One :class:`Comparison` as JSON-ready data."""
    return {"x_end_m": json_number(comparison.x_end),
            "windows_m": {k: [json_number(lo), json_number(hi)] for k, (lo, hi) in comparison.windows.items()},
            "metrics": {key: {"reference": json_number(reference), "ours": json_number(ours),
                              "relative_difference": json_number(difference)}
                        for key, _, _, reference, ours, difference in comparison.rows(metrics)},
            "not_measured": list(comparison.problems)}


def logs_data(our_runs, logs):
    """The numbers of :func:`logs_table` and :func:`disturbed_table` as data (for ``claims.json``), SI units.

    Returns
    -------
    dict
        ``folder``, ``problems`` (``{role: reason}`` of the logs not read), ``nominal`` and ``disturbed``:
        ``{role: {x_end_m, windows_m, metrics: {key: {reference, ours, relative_difference}}, not_measured}}``
        for every role whose log was read.
    """
    return {"folder": str(logs.folder), "problems": dict(logs.problems),
            "nominal": {role: comparison_data(compare(role, our_runs, logs), NOMINAL_METRICS)
                        for role in NOMINAL_ROLES if role in logs.traces},
            "disturbed": {role: comparison_data(compare(role, our_runs, logs), DISTURBED_METRICS)
                          for role in DISTURBED_ROLES if role in logs.traces}}
