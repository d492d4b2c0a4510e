"""The SeaVis report of a run or of several side by side: track, altitude error, attitude, flaps, segments.

A self-contained HTML page (figures inlined as SVG; opens offline):
:func:`write_report` takes a list of :class:`~orchestrator.results.RunData`.
The figures are small functions, one figure each, so that other reports (the
paper reproduction) reuse them.
"""

import html
import math
from pathlib import Path

from ..display import DISPLAY_ANGLE_UNIT, to_display_angle
from ..html import figure_section, format_number, page, plt, svg_of
from ..report import metadata_table, status_banner
from .metrics import FLAPS, altitude_error


# -- figures -----------------------------------------------------------------
def figure_track(runs):
    """Seabed profile with each vehicle's depth along track."""
    fig, ax = plt.subplots(figsize=(10, 3.4))
    first = runs[0].series
    ax.plot(first["vehicle.x"], first["environment.seabed_depth"], color="saddlebrown", lw=2, label="seabed")
    ax.plot(first["vehicle.x"], first["environment.seabed_depth"] - first["environment.altitude_ref"],
            color="grey", ls=":", label="reference track")
    for run in runs:
        ax.plot(run.series["vehicle.x"], run.series["vehicle.z"], lw=1.2, label=f"{run.label}: vehicle")
    ax.invert_yaxis()
    ax.set_xlabel("x along track [m]")
    ax.set_ylabel("depth [m]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return "Seabed profile and vehicle track", svg_of(fig)


def figure_altitude_error(runs):
    """Altitude error over time and along track."""
    fig, (ax_t, ax_x) = plt.subplots(2, 1, figsize=(10, 5))
    for run in runs:
        e = altitude_error(run.series) * 100.0
        ax_t.plot(run.series["time"], e, lw=1, label=run.label)
        ax_x.plot(run.series["vehicle.x"], e, lw=1, label=run.label)
    ax_t.set_xlabel("time [s]")
    ax_x.set_xlabel("x along track [m]")
    for ax in (ax_t, ax_x):
        ax.set_ylabel("altitude error [cm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return "Altitude error (reference − actual altitude)", svg_of(fig)


def figure_attitude(runs):
    """Roll and pitch over time."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 4.6), sharex=True)
    for run in runs:
        for ax, name in zip(axes, ("phi", "theta")):
            ax.plot(run.series["time"], to_display_angle(run.series[f"vehicle.{name}"]), lw=1, label=run.label)
    axes[0].set_ylabel(f"roll φ [{DISPLAY_ANGLE_UNIT}]")
    axes[1].set_ylabel(f"pitch θ [{DISPLAY_ANGLE_UNIT}]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return "Roll and pitch", svg_of(fig)


def figure_flaps(runs):
    """Commanded and actual flap angles, and servo duty, per flap."""
    fig, axes = plt.subplots(len(FLAPS), 2, figsize=(11, 7), sharex=True)
    for run in runs:
        s = run.series
        for row, flap in enumerate(FLAPS):
            line, = axes[row, 0].plot(s["time"], to_display_angle(s[f"servos.delta_{flap}"]), lw=1,
                                      label=f"{run.label}: actual")
            if f"controller.u_{flap}" in s:
                axes[row, 0].plot(s["time"], to_display_angle(s[f"controller.u_{flap}"]), lw=0.8, ls="--",
                                  color=line.get_color(), label=f"{run.label}: commanded")
            if f"servos.pwm_{flap}" in s:
                axes[row, 1].plot(s["time"], s[f"servos.pwm_{flap}"], lw=0.8, label=run.label)
    for row, flap in enumerate(FLAPS):
        axes[row, 0].set_ylabel(f"δ {flap} [{DISPLAY_ANGLE_UNIT}]")
        axes[row, 1].set_ylabel(f"PWM {flap} [%]")
        for ax in axes[row]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[0, 1].legend(fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.tight_layout()
    return "Flap deflections (commanded dashed) and servo duty", svg_of(fig)


STANDARD_FIGURES = (figure_track, figure_altitude_error, figure_attitude, figure_flaps)


# -- tables --------------------------------------------------------------------
#: (metrics key, column title, converter for display)
METRIC_COLUMNS = [
    ("max_abs_altitude_error_m", "max |e| [cm]", lambda v: v * 100),
    ("rms_altitude_error_m", "RMS e [cm]", lambda v: v * 100),
    ("max_abs_roll_rad", f"max |φ| [{DISPLAY_ANGLE_UNIT}]", to_display_angle),
    ("max_abs_pitch_rad", f"max |θ| [{DISPLAY_ANGLE_UNIT}]", to_display_angle),
] + [
    (f"{kind}_delta_{flap}_rad", f"{title} δ {flap} [{DISPLAY_ANGLE_UNIT}]", to_display_angle)
    for flap in FLAPS
    for kind, title in (("max_abs", "max |·|"), ("rms", "RMS"), ("total_variation", "TV"))
]
#: The actuation table's rows: (metrics key part, title); columns per flap: max |·| and TV of δ and of u.
ACTUATION_ROWS = (("max_abs_delta", "max |δ| (actual)"), ("total_variation_delta", "TV δ (actual)"),
                  ("rms_delta", "RMS δ (actual)"), ("max_abs_u", "max |u| (command)"),
                  ("total_variation_u", "TV u (command)"))


def metrics_table(run):
    """HTML table of one run's per-segment metrics."""
    segments = run.metrics.get("segments", [])
    if not segments:
        return "<p>No metrics.</p>"
    keys = [(k, t, f) for k, t, f in METRIC_COLUMNS if k in segments[0]]
    head = "".join(f"<th>{html.escape(t)}</th>" for _, t, f in keys)
    rows = []
    for segment in segments + [{"name": "whole run (after start)", "x_start": math.nan, "x_end": math.nan,
                                 **run.metrics.get("overall", {})}]:
        span = (f"{segment['x_start']:.1f}–{segment['x_end']:.1f}" if segment["x_start"] == segment["x_start"]
                else "")
        cells = "".join(f"<td>{format_number(f(segment[k]))}</td>" for k, t, f in keys)
        rows.append(f"<tr><th>{html.escape(segment['name'])}</th><td>{span}</td>{cells}</tr>")
    return (f"<table><tr><th>segment</th><th>x [m]</th>{head}</tr>{''.join(rows)}</table>")


def actuation_table(run):
    """HTML table of one run's actuation (``metrics.json``'s ``actuation``), per flap, in display units."""
    values = run.metrics.get("actuation", {})
    if not values:
        return "<p>No actuation metrics.</p>"
    head = "".join(f"<th>{html.escape(flap)} [{DISPLAY_ANGLE_UNIT}]</th>" for flap in FLAPS)
    rows = []
    for key, title in ACTUATION_ROWS:
        cells = "".join(f"<td>{format_number(to_display_angle(values[f'{key}_{flap}_rad']))}</td>"
                        if f"{key}_{flap}_rad" in values else "<td>–</td>" for flap in FLAPS)
        rows.append(f"<tr><th>{html.escape(title)}</th>{cells}</tr>")
    return f"<table><tr><th>after the start</th>{head}</tr>{''.join(rows)}</table>"


def write_report(path, runs, title=None, figures=STANDARD_FIGURES, intro=""):
    """Write a report of one or more runs to ``path`` and return the path."""
    title = title or ("SeaVis run: " + runs[0].label if len(runs) == 1 else
                      "SeaVis comparison: " + " vs ".join(r.label for r in runs))
    parts = [intro] + [status_banner(run) for run in runs]
    for make in figures:
        parts.append(figure_section(*make(runs)))
    for run in runs:
        parts.append(f"<h2>Metrics per terrain segment: {html.escape(run.label)}</h2>{metrics_table(run)}")
        parts.append(f"<h2>Actuation: {html.escape(run.label)}</h2>{actuation_table(run)}")
    for run in runs:
        parts.append(f"<h2>Run metadata: {html.escape(run.label)}</h2>{metadata_table(run)}")
    Path(path).write_text(page(title, parts), encoding="utf-8")
    return Path(path)

