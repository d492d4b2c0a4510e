"""The generic report of any system's run (or several side by side): what ran, files, figures, the record.

Used for every system no application knows (see :mod:`orchestrator.run.application`).
The page leads with the answer: for a comparison the largest difference of
every column between the runs (:func:`difference_table`), then what ran and
links to the result files (:mod:`orchestrator.report.run_summary`). Each instance's
outputs are plotted against time, one panel per unit (so that values of one
kind share an axis); angles are shown in degrees (the one conversion,
:mod:`orchestrator.report.display`). Units and descriptions come from ``run.json``'s
``columns``, which the master takes from the FMUs. Figures are drawn by
:mod:`orchestrator.report.svgplot` (every extreme of the data kept).
"""

import html
from pathlib import Path

import numpy as np

from .display import to_display
from .html import figure_section, format_number, glossary, page
from .run_summary import files_list, metadata_section, status_banner, what_ran_table
from .svgplot import DASHES, Line, Panel, colour, figure_svg

#: Line styles telling runs apart in a comparison (colours tell the columns apart).
RUN_DASHES = tuple(DASHES)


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


def run_style(index):
    """The dash of run number ``index`` in a comparison's figures."""
    return RUN_DASHES[index % len(RUN_DASHES)]


def figure_instance(runs, instance, columns):
    """Every output of ``instance`` against time, one panel per unit; ``(title, svg)``."""
    units = column_units(runs[0].info)
    by_unit = {}
    for column in columns:
        by_unit.setdefault(units.get(column, ""), []).append(column)
    panels = []
    for unit, names in by_unit.items():
        lines = []
        for r, run in enumerate(runs):
            for c, name in enumerate(names):
                if name not in run.series:
                    continue
                values, shown = to_display(np.asarray(run.series[name], dtype=float), unit)
                short = name.split(".", 1)[1]
                lines.append(Line(run.series["time"], values, short if len(runs) == 1 else f"{run.label}: {short}",
                                  colour(c), run_style(r)))
        shown = to_display(0.0, unit)[1]
        panels.append(Panel(lines, f"[{shown}]" if shown else "(no unit declared)"))
    title = f"Outputs of {instance}"
    return title, figure_svg(panels, title, xlabel="time [s]")


def common_rows(runs):
    """How many first rows every run shares with the first at the same times (0 when their times differ)."""
    first = np.asarray(runs[0].series["time"], dtype=float)
    n = min(len(run.series["time"]) for run in runs)
    same = all(np.array_equal(first[:n], np.asarray(run.series["time"], dtype=float)[:n]) for run in runs[1:])
    return n if same else 0


def largest_difference(a, b):
    """``(max |b − a|, index of its first row)`` over rows where both are finite (index None when the largest is 0);
    ``(nan, None)`` where there are no such rows."""
    d = np.abs(np.asarray(b, dtype=float) - np.asarray(a, dtype=float))
    finite = np.isfinite(d)
    if not finite.any():
        return float("nan"), None
    index = int(np.flatnonzero(finite)[np.argmax(d[finite])])
    return float(d[index]), (index if d[index] > 0 else None)


def difference_table(runs):
    """Per column, the largest difference of each run from the first over their common rows, in display units.

    Returns
    -------
    str
        HTML: the table, or a paragraph saying why there is none (the runs' time columns differ).
    """
    first, others = runs[0], runs[1:]
    n = common_rows(runs)
    if n == 0:
        return ("<p>The runs' time columns differ (other steps or start times), so there is no row-by-row "
                "difference; compare the figures and the records below.</p>")
    units = column_units(first.info)
    time = np.asarray(first.series["time"], dtype=float)
    head = "".join(f"<th>max |{html.escape(o.label)} − {html.escape(first.label)}|</th><th>at t [s]</th>"
                   for o in others)
    rows = []
    for name in first.series:
        if name == "time" or not all(name in o.series for o in others):
            continue
        cells = []
        for other in others:
            value, at = largest_difference(np.asarray(first.series[name])[:n], np.asarray(other.series[name])[:n])
            cells.append(f"<td>{format_number(to_display(value, units.get(name, ''))[0])}</td>"
                         f"<td>{'–' if at is None else f'{time[at]:g}'}</td>")
        shown = to_display(0.0, units.get(name, ""))[1]
        rows.append(f"<tr><th>{html.escape(name)}</th><td>{html.escape(shown)}</td>{''.join(cells)}</tr>")
    return (f"<p>Over the {n} rows the runs share (t = {time[0]:g} … {time[n - 1]:g} s), the largest absolute "
            f"difference of each result column from the first run, {html.escape(first.label)}, and when it "
            f"occurs; 0 means the runs agree exactly.</p>"
            f"<table><tr><th>column</th><th>unit</th>{head}</tr>{''.join(rows)}</table>")


#: The symbols the comparison's table uses.
COMPARISON_GLOSSARY = (("max |B − A|", "the largest absolute difference between run B and the first run A at the "
                                       "same time, over the rows both have"),)


def write_report(path, runs, title=None):
    """Write the generic report of one or more runs (:class:`~orchestrator.results.read.RunData`) to ``path``."""
    title = title or ("Run: " + runs[0].label if len(runs) == 1 else
                      "Comparison: " + " vs ".join(r.label for r in runs))
    parts = [status_banner(run) for run in runs]
    if len(runs) > 1:
        parts.append("<h2>Differences between the runs</h2>" + difference_table(runs)
                     + glossary(COMPARISON_GLOSSARY, "Symbols"))
    parts.append("<h2>What ran</h2>" + what_ran_table(runs))
    parts.append("<h2>Result files</h2>" + files_list(runs, path))
    instances = {}
    for run in runs:
        for instance, columns in instances_of(run.series).items():
            known = instances.setdefault(instance, [])
            known.extend(c for c in columns if c not in known)
    for instance, columns in instances.items():
        parts.append(figure_section(*figure_instance(runs, instance, columns)))
    for run in runs:
        parts.append(f"<h2>Run record: {html.escape(run.label)}</h2>{metadata_section(run)}")
    Path(path).write_text(page(title, parts), encoding="utf-8")
    return Path(path)
