"""The generic report of any system's run: one figure per instance of its outputs, and the run's table.

Used for every system no application knows (see :mod:`orchestrator.application`).
Each instance's outputs are plotted against time, one panel per unit (so
that values of one kind share an axis); angles are shown in degrees (the one
conversion, :mod:`orchestrator.display`). Units and descriptions come from
``run.json``'s ``columns``, which the master takes from the FMUs.
"""

import html
import json
from pathlib import Path

from .display import DISPLAY_ANGLE_UNIT, to_display_angle
from .html import figure_section, figure_text, page, plt, svg_of

#: SI angle units shown in degrees, and the unit they are shown in.
DISPLAY_UNITS = {"rad": DISPLAY_ANGLE_UNIT, "rad/s": f"{DISPLAY_ANGLE_UNIT}/s"}


def column_units(info):
    """``{column: unit}`` from a ``run.json`` (empty strings where an FMU declares none)."""
    return {column["name"]: column.get("unit") or "" for column in info.get("columns", [])}


def instances_of(series):
    """``{instance: [column, ...]}`` of a results table, in column order."""
    instances = {}
    for name in series:
        if name != "time" and "." in name:
            instance = name.split(".", 1)[0]
            instances.setdefault(instance, []).append(name)
    return instances


def _display(values, unit):
    if unit in DISPLAY_UNITS:
        return to_display_angle(values), DISPLAY_UNITS[unit]
    return values, unit


def figure_instance(runs, instance, columns):
    """Every output of ``instance`` against time, one panel per unit."""
    units = column_units(runs[0].info)
    by_unit = {}
    for column in columns:
        by_unit.setdefault(units.get(column, ""), []).append(column)
    fig, axes = plt.subplots(len(by_unit), 1, figsize=(10, 1.2 + 2.0 * len(by_unit)), sharex=True, squeeze=False)
    for ax, (unit, names) in zip(axes[:, 0], by_unit.items()):
        shown_unit = unit
        for run in runs:
            for name in names:
                if name not in run.series:
                    continue
                values, shown_unit = _display(run.series[name], unit)
                label = name.split(".", 1)[1] if len(runs) == 1 else f"{run.label}: {name.split('.', 1)[1]}"
                ax.plot(run.series["time"], values, lw=1, label=figure_text(label))
        ax.set_ylabel(figure_text(f"[{shown_unit}]") if shown_unit else "[-]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return f"Outputs of {instance}", svg_of(fig)


def status_banner(run):
    """A red line for a run that did not complete, else an empty string."""
    status = run.info.get("status", "")
    if not status or status == "completed":
        return ""
    return (f"<p class=\"bad\"><b>{html.escape(run.label)}: run {html.escape(status)}</b> at "
            f"t = {run.info.get('end_time', float('nan')):.3f} s: "
            f"{html.escape(str(run.info.get('error', '')))}</p>")


def columns_table(info):
    """HTML table of the result columns: unit, description and FMU of each."""
    columns = info.get("columns", [])
    if not columns:
        return ""
    rows = "".join(f"<tr><td>{html.escape(c['name'])}</td><td>{html.escape(c.get('unit') or '')}</td>"
                   f"<td class=\"text\">{html.escape(c.get('description') or '')}</td>"
                   f"<td class=\"text\">{html.escape(c.get('fmu') or '')}</td></tr>" for c in columns)
    return ("<details><summary>Columns (units and descriptions from the FMUs)</summary><table><tr><th>column</th>"
            f"<th>unit</th><th>description</th><th>FMU</th></tr>{rows}</table></details>")


def metadata_table(run):
    """HTML table of a run's ``run.json`` (columns, FMUs and parameters folded away)."""
    info = dict(run.info)
    parameters = info.pop("parameters", None)
    fmus = info.pop("fmus", None)
    columns = columns_table(info)
    info.pop("columns", None)
    rows = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_short(v))}</td></tr>"
                   for k, v in info.items())
    extra = columns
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


def write_report(path, runs, title=None):
    """Write the generic report of one or more runs (:class:`~orchestrator.results.RunData`) to ``path``."""
    title = title or ("Run: " + runs[0].label if len(runs) == 1 else "Comparison: " + " vs ".join(r.label for r in runs))
    parts = [status_banner(run) for run in runs]
    instances = {}
    for run in runs:
        for instance, columns in instances_of(run.series).items():
            known = instances.setdefault(instance, [])
            known.extend(c for c in columns if c not in known)
    for instance, columns in instances.items():
        parts.append(figure_section(*figure_instance(runs, instance, columns)))
    for run in runs:
        parts.append(f"<h2>Run: {html.escape(run.label)}</h2>{metadata_table(run)}")
    Path(path).write_text(page(title, parts), encoding="utf-8")
    return Path(path)
