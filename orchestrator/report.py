"""Self-contained HTML reports (figures inlined as SVG; opens offline).

One run or several side by side: :func:`write_report` takes a list of
:class:`RunData` (a results folder's ``results.csv``, ``run.json`` and
``metrics.json``). The figures are built by small functions, one figure each,
so that other reports (the paper reproduction) reuse them.
"""

import html
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .display import DISPLAY_ANGLE_UNIT, to_display_angle  # noqa: E402
from .metrics import FLAPS, altitude_error  # noqa: E402

matplotlib.rcParams["svg.hashsalt"] = "seavis"  # deterministic SVG ids
matplotlib.rcParams["svg.fonttype"] = "none"


@dataclass
class RunData:
    """One run's results for a report."""

    label: str
    series: dict
    info: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)


#: No date (byte-identical reports) and no RDF block: its namespace URIs would look like external links.
SVG_METADATA = {"Date": None, "Creator": None, "Format": None, "Type": None}


def load_series(csv_path):
    """Read a ``results.csv`` into ``{column: ndarray}``."""
    import pandas as pd

    frame = pd.read_csv(csv_path, engine="c")
    return {name: frame[name].to_numpy(dtype=float) for name in frame.columns}


def load_run(folder, label=None):
    """Load a results folder written by ``python -m orchestrator run``."""
    folder = Path(folder)
    info = json.loads((folder / "run.json").read_text()) if (folder / "run.json").exists() else {}
    metrics = json.loads((folder / "metrics.json").read_text()) if (folder / "metrics.json").exists() else {}
    return RunData(label or info.get("system", folder.name), load_series(folder / "results.csv"), info, metrics)


# -- figures -----------------------------------------------------------------
def _svg(fig):
    buffer = io.StringIO()
    fig.savefig(buffer, format="svg", bbox_inches="tight", metadata=SVG_METADATA)
    plt.close(fig)
    text = buffer.getvalue()
    return text[text.index("<svg"):]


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
    return "Seabed profile and vehicle track", _svg(fig)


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
    return "Altitude error (reference − actual altitude)", _svg(fig)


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
    return "Roll and pitch", _svg(fig)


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
    return "Flap deflections (commanded dashed) and servo duty", _svg(fig)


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
        cells = "".join(f"<td>{_fmt(f(segment[k]))}</td>" for k, t, f in keys)
        rows.append(f"<tr><th>{html.escape(segment['name'])}</th><td>{span}</td>{cells}</tr>")
    return (f"<table><tr><th>segment</th><th>x [m]</th>{head}</tr>{''.join(rows)}</table>")


def _fmt(value):
    if value is None or value != value:
        return "–"
    return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"


def metadata_table(run):
    """HTML table of a run's ``run.json`` (parameters folded away)."""
    info = dict(run.info)
    parameters = info.pop("parameters", None)
    fmus = info.pop("fmus", None)
    rows = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_short(v))}</td></tr>"
                   for k, v in info.items())
    extra = ""
    if fmus:
        extra += "<details><summary>FMUs</summary><pre>" + html.escape(json.dumps(fmus, indent=1)) + "</pre></details>"
    if parameters:
        extra += ("<details><summary>Parameters</summary><pre>" + html.escape(json.dumps(parameters, indent=1))
                  + "</pre></details>")
    return f"<table>{rows}</table>{extra}"


def _short(value):
    if isinstance(value, float):
        return f"{value:.6g}"
    return value if isinstance(value, str) else json.dumps(value)


# -- page --------------------------------------------------------------------
STYLE = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1150px;color:#222}
h1{font-size:1.6em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}
td,th{border:1px solid #ccc;padding:.2em .45em;text-align:right}th{background:#f4f4f4}
td:first-child,th:first-child{text-align:left}
.ok{color:#0a0}.bad{color:#c00}.fig svg{max-width:100%;height:auto}
details{margin:.4em 0}pre{font-size:.8em;background:#f8f8f8;padding:.5em;overflow:auto}
"""


def page(title, body_parts):
    """A complete HTML document."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>"
            f"<h1>{html.escape(title)}</h1>{''.join(body_parts)}</body></html>\n")


def figure_section(title, svg):
    return f"<h2>{html.escape(title)}</h2><div class=\"fig\">{svg}</div>"


def write_report(path, runs, title=None, figures=STANDARD_FIGURES, intro=""):
    """Write a report of one or more runs to ``path`` and return the path."""
    title = title or ("SeaVis run: " + runs[0].label if len(runs) == 1 else
                      "SeaVis comparison: " + " vs ".join(r.label for r in runs))
    parts = [intro]
    for run in runs:
        status = run.info.get("status", "")
        if status and status != "completed":
            parts.append(f"<p class=\"bad\"><b>{html.escape(run.label)}: run {html.escape(status)}</b> at "
                         f"t = {run.info.get('end_time', float('nan')):.3f} s: "
                         f"{html.escape(str(run.info.get('error', '')))}</p>")
    for make in figures:
        parts.append(figure_section(*make(runs)))
    for run in runs:
        parts.append(f"<h2>Metrics per terrain segment: {html.escape(run.label)}</h2>{metrics_table(run)}")
    for run in runs:
        parts.append(f"<h2>Run metadata: {html.escape(run.label)}</h2>{metadata_table(run)}")
    Path(path).write_text(page(title, parts), encoding="utf-8")
    return Path(path)

