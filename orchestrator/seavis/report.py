"""The SeaVis report of a run or of several side by side: the answer first, then track, errors, attitude, flaps.

A self-contained HTML page (figures inlined as SVG; opens offline):
:func:`write_report` takes a list of :class:`~orchestrator.results.read.RunData`.
It leads with the headline metrics ("how well did it hold altitude, with how
much actuation", from ``metrics.json``; for several runs with the difference
of each from the first), what ran (controller design, course, commit, FMU
versions) and links to the result files; the abbreviations are spelt out in
a glossary under the headline and in the title of each. Figures are small
functions, one figure each, drawn by :mod:`orchestrator.report.svgplot`; angles are
shown in degrees and the altitude error in cm (:mod:`orchestrator.report.display`).
"""

import html
from pathlib import Path

import numpy as np

from ..report.display import (DISPLAY_ANGLE_UNIT, DISPLAY_SMALL_LENGTH_UNIT, to_display_angle,
                       to_display_small_length)
from ..report.html import GLOSSARY_ID, abbr, figure_section, format_difference, format_number, glossary, page
from ..report.generic import difference_table
from ..report.run_summary import files_list, metadata_section, status_banner, what_ran_table
from ..report.svgplot import Line, Panel, colour, figure_svg
from .icd import (ALTITUDE_REF, CONTROLLER, DEPTH, ENVIRONMENT, FLAPS, PITCH, ROLL, SEABED_DEPTH, TIME, VEHICLE, X,
                  command, deflection, duty)
from .metrics import altitude_error

DEG, CM = DISPLAY_ANGLE_UNIT, DISPLAY_SMALL_LENGTH_UNIT
#: What each abbreviation and symbol of the page means (the glossary, and the titles of the abbreviations).
MEANINGS = {
    "e": "altitude error: environment.altitude_ref − (environment.seabed_depth − vehicle.z); positive when the "
         "vehicle is deeper than wanted, i.e. closer to the seabed",
    "RMS": "root mean square: √(mean of the squares) over the rows",
    "max |·|": "the largest absolute value over the rows",
    "TV": "total variation: Σ|Δ·|, the sum of the absolute changes from one recorded row to the next (for a "
          "command u, how much the controller moves its demand; for a deflection δ, the flap's travel)",
    "φ, θ": "roll and pitch angle of the vehicle (vehicle.phi, vehicle.theta)",
    "δ": "actual flap deflection, after the servo (servos.delta_port, _stbd, _tail)",
    "u": "commanded flap deflection, the controller's output (controller.u_port, _stbd, _tail)",
    "port, stbd, tail": "the port and starboard wing flaps and the tail flap",
    "PWM": "pulse-width modulation: the servo's duty (servos.pwm_*), in % of full scale",
    "x": "along-track position of the vehicle (vehicle.x)",
}


def term(text):
    """``text`` with its meaning as title when it is one of the page's abbreviations (HTML)."""
    return abbr(text, MEANINGS[text]) if text in MEANINGS else html.escape(text)


# -- headline -------------------------------------------------------------------------------------------------
#: The headline metrics: (metrics.json section, key, title (HTML), unit shown, convert, what it answers).
HEADLINE = (
    ("overall", "rms_altitude_error_m", f"{term('RMS')} {term('e')}", CM, to_display_small_length,
     "typical altitude error"),
    ("overall", "max_abs_altitude_error_m", f"max |{term('e')}|", CM, to_display_small_length,
     "worst altitude error"),
    ("overall", "max_abs_pitch_rad", "max |θ|", DEG, to_display_angle, "largest pitch angle"),
    ("overall", "max_abs_roll_rad", "max |φ|", DEG, to_display_angle, "largest roll angle"),
    ("actuation", "rms_delta_tail_rad", f"{term('RMS')} δ tail", DEG, to_display_angle,
     "tail-flap deflection (the paper's \"tail deflection\")"),
) + tuple(("actuation", f"total_variation_u_{flap}_rad", f"{term('TV')} u {flap}", DEG, to_display_angle,
           f"how much the controller moved the {flap} flap's command") for flap in FLAPS)


def metric(run, section, key):
    """A value of ``metrics.json`` (SI), or None when the run has none."""
    value = (run.metrics.get(section) or {}).get(key)
    return value if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def metrics_start(run):
    """The time [s] from which the metrics count rows (their first row), or None when it cannot be told."""
    samples = metric(run, "overall", "samples")
    time = run.series[TIME] if TIME in run.series else None
    if samples is None or time is None or not 0 < samples <= len(time):
        return None
    return float(time[len(time) - int(samples)])


def _value_cell(value, convert):
    if value is None:
        return "<td class=\"value\">–</td>"
    return f"<td class=\"value\" data-si=\"{value!r}\">{format_number(convert(value))}</td>"


def _difference_cell(a, b, convert):
    if a is None or b is None:
        return "<td>–</td>"
    return f"<td data-si=\"{b - a!r}\">{format_difference(convert(b) - convert(a))}</td>"


def headline_table(runs):
    """The headline metrics of every run, display units; with several runs, each one's difference from the first.

    Cells carry the SI value of ``metrics.json`` (a difference: the SI difference) in ``data-si``.
    """
    first = runs[0]
    head = "".join(f"<th>{html.escape(r.label)}</th>" for r in runs[:1])
    for other in runs[1:]:
        head += (f"<th>{html.escape(other.label)}</th><th title=\"difference: {html.escape(other.label, quote=True)}"
                 f" minus {html.escape(first.label, quote=True)}, same unit\">{html.escape(other.label)} − "
                 f"{html.escape(first.label)}</th>")
    rows = []
    for section, key, title, unit, convert, answers in HEADLINE:
        a = metric(first, section, key)
        cells = _value_cell(a, convert)
        for other in runs[1:]:
            b = metric(other, section, key)
            cells += _value_cell(b, convert) + _difference_cell(a, b, convert)
        rows.append(f"<tr data-key=\"{section}.{key}\"><th>{title} [{unit}]</th>{cells}"
                    f"<td class=\"text\">{answers}</td></tr>")
    # The values first, what each answers last: on a phone the numbers are what fits the screen.
    return (f"<table class=\"headline\"><tr><th>metric</th>{head}<th class=\"text\">what it answers</th></tr>"
            f"{''.join(rows)}</table>")


def headline_note(runs):
    """When the headline's rows start, per run (the metrics leave out the start-up ramp)."""
    starts = {r.label: metrics_start(r) for r in runs}
    known = {label: t for label, t in starts.items() if t is not None}
    if not known:
        return ("<p class=\"note\">All metrics are over the rows after the start-up ramp. The abbreviations are "
                f"spelt out <a href=\"#{GLOSSARY_ID}\">below</a>.</p>")
    text = ", ".join(f"{html.escape(label)} from t = {t:g} s" for label, t in known.items()) if len(
        set(known.values())) > 1 else f"from t = {next(iter(known.values())):g} s"
    return (f"<p class=\"note\">All metrics are over the rows after the start-up ramp ({text}, before which the "
            "controller is not yet on); per terrain segment below. The abbreviations are spelt out "
            f"<a href=\"#{GLOSSARY_ID}\">below</a>.</p>")


def page_glossary():
    """The visible glossary of the page's abbreviations and symbols."""
    return glossary([(name, html.escape(meaning)) for name, meaning in MEANINGS.items()]
                    + [("B − A", "a difference between two runs: run B's value minus run A's (the first run's), "
                                  "in the same unit")])


# -- what ran -------------------------------------------------------------------------------------------------
def _parameters(run, instance):
    return (run.info.get("parameters") or {}).get(instance) or {}


def _model(run, instance):
    return ((run.info.get("fmus") or {}).get(instance) or {}).get("model_name")


def controller_cell(run):
    """Controller FMU and its design parameters, e.g. "LQR: design cascaded, design model physical"."""
    details = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in _parameters(run, CONTROLLER).items())
    return html.escape(f"{_model(run, CONTROLLER) or '–'}" + (f": {details}" if details else ""))


def course_cell(run):
    """Vehicle model and seabed profile (every parameter is in the row "parameters set")."""
    profile = _parameters(run, ENVIRONMENT).get("profile")
    return html.escape(f"vehicle model {_model(run, VEHICLE) or '–'}" + (f", seabed profile {profile}" if profile
                                                                          else ""))


# -- figures ------------------------------------------------------------------------------------------------------
def _series(run, name):
    return np.asarray(run.series[name], dtype=float)


def terrain_spans(run):
    """``(x_start, x_end)`` of the run's non-flat terrain segments (``metrics.json``), shaded in along-track panels."""
    return [(s["x_start"], s["x_end"]) for s in run.metrics.get("segments", [])
            if s.get("kind") != "flat" and isinstance(s.get("x_start"), float) and isinstance(s.get("x_end"), float)]


def figure_track(runs):
    """Seabed profile with each vehicle's depth along track."""
    first = runs[0]
    seabed = _series(first, SEABED_DEPTH)
    of = "" if len(runs) == 1 else f" ({first.label})"
    lines = [Line(first.series[X], seabed, f"seabed{of}", "#8b4513", width=2.0),
             Line(first.series[X], seabed - _series(first, ALTITUDE_REF), f"reference track{of}", "#777", "dotted")]
    lines += [Line(run.series[X], run.series[DEPTH], f"{run.label}: vehicle", colour(i)) for i, run in enumerate(runs)]
    panel = Panel(lines, "depth [m] (down)", invert_y=True, spans=terrain_spans(first))
    return ("Seabed profile and vehicle track",
            figure_svg([panel], "Seabed profile and vehicle track", plot_height=220, xlabel="x along track [m]"),
            "Grey: slopes and ledges (the terrain segments of the metrics).")


def figure_altitude_error(runs):
    """Altitude error over time and along track."""
    over_time = [Line(run.series[TIME], to_display_small_length(altitude_error(run.series)), run.label, colour(i))
                 for i, run in enumerate(runs)]
    along = [Line(run.series[X], to_display_small_length(altitude_error(run.series)), run.label, colour(i))
             for i, run in enumerate(runs)]
    panels = [Panel(over_time, f"altitude error e [{CM}]", xlabel="time [s]"),
              Panel(along, f"altitude error e [{CM}]", xlabel="x along track [m]", spans=terrain_spans(runs[0]))]
    title = "Altitude error e (reference − actual altitude)"
    return title, figure_svg(panels, title, share_x=False), "Positive: deeper than wanted (closer to the seabed)."


def figure_attitude(runs):
    """Roll and pitch over time."""
    panels = [Panel([Line(run.series[TIME], to_display_angle(_series(run, name)), run.label, colour(i))
                     for i, run in enumerate(runs)], f"{title} [{DEG}]") for name, title in ((ROLL, "roll φ"),
                                                                                            (PITCH, "pitch θ"))]
    return "Roll φ and pitch θ", figure_svg(panels, "Roll and pitch", xlabel="time [s]"), ""


def figure_flaps(runs):
    """Actual (solid) and commanded (dashed) deflection of each flap over time."""
    panels = []
    for flap in FLAPS:
        lines = []
        for i, run in enumerate(runs):
            prefix = "" if len(runs) == 1 else f"{run.label}: "
            lines.append(Line(run.series[TIME], to_display_angle(_series(run, deflection(flap))),
                              f"{prefix}actual δ", colour(i)))
            if command(flap) in run.series:
                lines.append(Line(run.series[TIME], to_display_angle(_series(run, command(flap))),
                                  f"{prefix}command u", colour(i), "dashed", width=0.9))
        panels.append(Panel(lines, f"{flap} flap [{DEG}]"))
    return ("Flap deflections: actual δ (solid) and command u (dashed)",
            figure_svg(panels, "Flap deflections", xlabel="time [s]"), "")


def figure_duty(runs):
    """Servo duty of each flap over time (runs without the duty columns are left out)."""
    panels = [Panel([Line(run.series[TIME], run.series[duty(flap)], run.label, colour(i))
                     for i, run in enumerate(runs) if duty(flap) in run.series], f"{flap} servo PWM duty [%]")
              for flap in FLAPS]
    return "Servo duty (PWM)", figure_svg(panels, "Servo duty", xlabel="time [s]"), ""


STANDARD_FIGURES = (figure_track, figure_altitude_error, figure_attitude, figure_flaps, figure_duty)


# -- tables --------------------------------------------------------------------------------------------------------
#: (metrics key, column title (HTML), converter for display)
METRIC_COLUMNS = [
    ("max_abs_altitude_error_m", f"max |{term('e')}| [{CM}]", to_display_small_length),
    ("rms_altitude_error_m", f"{term('RMS')} {term('e')} [{CM}]", to_display_small_length),
    ("max_abs_roll_rad", f"max |φ| [{DEG}]", to_display_angle),
    ("max_abs_pitch_rad", f"max |θ| [{DEG}]", to_display_angle),
] + [
    (f"{kind}_delta_{flap}_rad", f"{title} δ {flap} [{DEG}]", to_display_angle)
    for flap in FLAPS
    for kind, title in (("max_abs", "max |·|"), ("rms", term("RMS")), ("total_variation", term("TV")))
]
#: The actuation table's rows: (metrics key part, title (HTML)); columns per flap.
ACTUATION_ROWS = (("max_abs_delta", "max |δ| (actual)"), ("total_variation_delta", f"{term('TV')} δ (actual)"),
                  ("rms_delta", f"{term('RMS')} δ (actual)"), ("max_abs_u", "max |u| (command)"),
                  ("total_variation_u", f"{term('TV')} u (command)"))


def _span(segment):
    lo, hi = segment.get("x_start"), segment.get("x_end")
    return f"{lo:.1f}–{hi:.1f}" if isinstance(lo, float) and isinstance(hi, float) and lo == lo else ""


def metrics_table(run):
    """HTML table of one run's per-segment metrics."""
    segments = run.metrics.get("segments", [])
    if not segments:
        return "<p>No metrics.</p>"
    keys = [(k, t, f) for k, t, f in METRIC_COLUMNS if k in segments[0]]
    head = "".join(f"<th>{t}</th>" for _, t, f in keys)
    rows = []
    for segment in segments + [{"name": "whole run (after the start)", **run.metrics.get("overall", {})}]:
        cells = "".join(f"<td>{format_number(f(segment[k]) if isinstance(segment.get(k), (int, float)) else None)}"
                        "</td>" for k, t, f in keys)
        rows.append(f"<tr><th>{html.escape(str(segment.get('name', '–')))}</th>"
                    f"<td class=\"num\">{_span(segment)}</td>"
                    f"{cells}</tr>")
    return f"<table><tr><th>segment</th><th>x [m]</th>{head}</tr>{''.join(rows)}</table>"


def actuation_table(run):
    """HTML table of one run's actuation (``metrics.json``'s ``actuation``), per flap, in display units."""
    values = run.metrics.get("actuation", {})
    if not values:
        return "<p>No actuation metrics.</p>"
    head = "".join(f"<th>{html.escape(flap)} [{DEG}]</th>" for flap in FLAPS)
    rows = []
    for key, title in ACTUATION_ROWS:
        cells = "".join(f"<td>{format_number(to_display_angle(values[f'{key}_{flap}_rad']))}</td>"
                        if isinstance(values.get(f"{key}_{flap}_rad"), (int, float)) else "<td>–</td>"
                        for flap in FLAPS)
        rows.append(f"<tr><th>{title}</th>{cells}</tr>")
    return f"<table><tr><th>after the start</th>{head}</tr>{''.join(rows)}</table>"


def write_report(path, runs, title=None, figures=STANDARD_FIGURES, intro=""):
    """Write a report of one or more runs to ``path`` and return the path.

    Parameters
    ----------
    path : path-like
        The ``report.html`` to write; links to result files are relative to its folder.
    runs : list of RunData
        A run's folder, where known, is ``run.folder`` (:func:`~orchestrator.report.run_summary.run_folder`).
    title : str, optional
    figures : sequence of callable
        Each ``figure(runs) -> (title, svg, note)``.
    intro : str
        HTML put before everything else.
    """
    title = title or ("SeaVis run: " + runs[0].label if len(runs) == 1 else
                      "SeaVis comparison: " + " vs ".join(r.label for r in runs))
    parts = [intro] + [status_banner(run) for run in runs]
    parts += ["<h2>Headline: how well it held altitude, with how much actuation</h2>", headline_table(runs),
              headline_note(runs),
              "<h2>What ran</h2>", what_ran_table(runs, [("controller", [controller_cell(r) for r in runs]),
                                                         ("course", [course_cell(r) for r in runs])]),
              "<h2>Result files</h2>", files_list(runs, path), page_glossary()]
    for make in figures:
        parts.append(figure_section(*make(runs)))
    for run in runs:
        parts.append(f"<h2>Metrics per terrain segment: {html.escape(run.label)}</h2>{metrics_table(run)}")
        parts.append(f"<h2>Actuation: {html.escape(run.label)}</h2>{actuation_table(run)}")
    if len(runs) > 1:
        parts.append("<h2>Largest difference of every result column</h2>"
                     "<details><summary>Per column, row by row</summary>" + difference_table(runs) + "</details>")
    for run in runs:
        parts.append(f"<h2>Run record: {html.escape(run.label)}</h2>{metadata_section(run)}")
    Path(path).write_text(page(title, parts), encoding="utf-8")
    return Path(path)
