"""The HTML report of a campaign (``OUT/report.html``), from ``metrics.parquet`` and ``campaign.json``.

Distributions of the headline metrics grouped by the swept dimensions
(system and grid values; the seeds make the spread): box plots (box: quartiles,
whiskers: p5–p95, every case as a dot), a p5/p50/p95 table, the application's
further sections of metrics, and the worst cases and failures with their seeds
and the exact command to rerun each alone. Self-contained (inline SVG), built
from the blocks of :mod:`orchestrator.report.html`.

Which metrics lead and how each is titled and converted for display is the
application's (:meth:`~orchestrator.run.application.GenericApplication.campaign_column_title`,
``campaign_headline_columns``, ``campaign_column_sections``); the table stays SI.
"""

import html
import json
from pathlib import Path

import numpy as np

from ..run.application import GENERIC, application_named
from ..report.html import figure_section, format_number, page
from ..report.mplsvg import plt, svg_of
from ..results.folder import write_file_atomically
from .rerun import is_missing, rerun_command
from .table import CAMPAIGN_FILE, COMPLETED, NON_METRIC_COLUMNS, TABLE_PARQUET

#: How many worst cases the report lists.
WORST_CASES = 10
PERCENTILES = (5, 50, 95)


def report_application(info):
    """The application that presents the metrics: the first system's that is not the generic one."""
    for system in info.get("systems", []):
        application = application_named(system.get("application"))
        if application is not GENERIC:
            return application
    return GENERIC


def metric_columns(frame):
    """Metric columns in table order (everything after the case description)."""
    fixed = set(NON_METRIC_COLUMNS)
    start = list(frame.columns).index("wall_time_s") + 1 if "wall_time_s" in frame.columns else 0
    return [c for c in list(frame.columns)[start:] if c not in fixed]


def group_columns(frame, info):
    """The swept dimensions: ``system`` when there are several, then the grid parameters."""
    columns = ["system"] if frame["system"].nunique() > 1 else []
    return columns + [axis["param"] for axis in info.get("grid", [])]


def group_labels(frame, columns):
    """One label per row, e.g. ``ledges_pid · disturbance_sigma=0.4`` (``all cases`` when nothing is swept)."""
    if not columns:
        return ["all cases"] * len(frame)
    labels = []
    for _, row in frame.iterrows():
        parts = [str(row[c]) if c == "system" else f"{c.split('.', 1)[-1]}={_value(row[c])}" for c in columns]
        labels.append(" · ".join(parts))
    return labels


def _value(value):
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return f"{value:g}" if isinstance(value, float) else str(value)


def _groups(frame, labels):
    """``[(label, row positions)]`` in first-appearance (case) order."""
    order = list(dict.fromkeys(labels))
    labels = np.asarray(labels, dtype=object)
    return [(label, np.flatnonzero(labels == label)) for label in order]


def figure_distributions(frame, labels, columns, application=GENERIC):
    """Box plots (quartiles, whiskers p5–p95, cases as dots) of ``columns`` per group, completed cases only."""
    ok = (frame["status"] == COMPLETED).to_numpy()
    groups = _groups(frame, labels)
    n = len(columns)
    ncols = 2 if n > 2 and len(groups) <= 8 else 1
    nrows = -(-n // ncols)
    width = min(16.0, max(7.0, (0.9 * len(groups) + 3) * ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, 2.8 * nrows + 0.8), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, column in zip(axes.flat, columns):
        title, convert = application.campaign_column_title(column)
        data = []
        for _, positions in groups:
            values = convert(frame[column].to_numpy(dtype=float)[positions][ok[positions]])
            data.append(values[np.isfinite(values)])
        drawable = [d if len(d) else np.array([np.nan]) for d in data]
        ax.boxplot(drawable, whis=(5, 95), showfliers=False, widths=0.5)
        for i, values in enumerate(data, start=1):
            if len(values):
                offsets = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
                ax.plot(i + offsets, values, ".", ms=3, color="tab:blue", alpha=0.6)
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3, axis="y")
        ax.set_xticks(range(1, len(groups) + 1))
        ax.set_xticklabels([label for label, _ in groups], rotation=20 if len(groups) > 3 else 0,
                           ha="right" if len(groups) > 3 else "center", fontsize=8)
    fig.tight_layout()
    return "Distributions per swept setting (box: quartiles, whiskers: p5–p95, dots: cases)", svg_of(fig)


def percentile_table(frame, labels, columns, application=GENERIC):
    """HTML: per group and metric, completed cases' p5 / p50 / p95 (display units) and counts."""
    ok = (frame["status"] == COMPLETED).to_numpy()
    titles = [application.campaign_column_title(c)[0] for c in columns]
    head = "".join(f"<th colspan=\"3\">{html.escape(title)}</th>" for title in titles)
    sub = "".join("<th>p5</th><th>p50</th><th>p95</th>" for _ in columns)
    rows = []
    for label, positions in _groups(frame, labels):
        good = positions[ok[positions]]
        cells = []
        for column in columns:
            convert = application.campaign_column_title(column)[1]
            values = convert(frame[column].to_numpy(dtype=float)[good])
            values = values[np.isfinite(values)]
            if len(values):
                cells += [f"<td>{format_number(float(v))}</td>" for v in np.percentile(values, PERCENTILES)]
            else:
                cells += ["<td>–</td>"] * 3
        rows.append(f"<tr><th>{html.escape(label)}</th><td>{len(good)}</td><td>{len(positions) - len(good)}</td>"
                    f"{''.join(cells)}</tr>")
    return (f"<table><tr><th rowspan=\"2\">setting</th><th rowspan=\"2\">completed</th>"
            f"<th rowspan=\"2\">failed</th>{head}</tr><tr>{sub}</tr>{''.join(rows)}</table>")


def _case_cells(row, info, group_cols):
    seeds = [s for system in info["systems"] for s in system.get("seed_params", [])]
    seeds = list(dict.fromkeys(seeds))
    cells = [f"<td>{html.escape(str(row['case_id']))}</td>"]
    cells += [f"<td>{html.escape(_value(row[c]))}</td>" for c in group_cols]
    if "seed_index" in row and not is_missing(row["seed_index"]):
        seed_text = ", ".join(f"{s}={int(row[s])}" for s in seeds if s in row and not is_missing(row[s]))
        cells.append(f"<td>{int(row['seed_index'])}: {html.escape(seed_text)}</td>")
    else:
        cells.append("<td>SSP seeds</td>")
    return cells


def _command_cell(info, row):
    command = rerun_command(info, row)
    return f"<td><code>{html.escape(command)}</code></td>" if command else "<td>(system built in Python)</td>"


def worst_cases_table(frame, info, group_cols, column, application=GENERIC):
    """HTML: the completed cases with the largest ``column``, with seeds and rerun commands."""
    completed = frame[(frame["status"] == COMPLETED) & frame[column].notna()]
    worst = completed.sort_values([column, "case_index"], ascending=[False, True], kind="stable").head(WORST_CASES)
    title, convert = application.campaign_column_title(column)
    head = "".join(f"<th>{html.escape(c)}</th>" for c in group_cols)
    rows = []
    for _, row in worst.iterrows():
        cells = _case_cells(row, info, group_cols)
        value = format_number(float(convert(row[column])))
        rows.append(f"<tr>{''.join(cells)}<td>{value}</td>{_command_cell(info, row)}</tr>")
    return (f"<table><tr><th>case</th>{head}<th>seed index: seeds</th><th>{html.escape(title)}</th>"
            f"<th>rerun alone</th></tr>{''.join(rows)}</table>")


def failures_table(frame, info, group_cols):
    failed = frame[frame["status"] != COMPLETED]
    if not len(failed):
        return "<p class=\"ok\">Every case completed.</p>"
    head = "".join(f"<th>{html.escape(c)}</th>" for c in group_cols)
    rows = []
    for _, row in failed.iterrows():
        cells = _case_cells(row, info, group_cols)
        end = row.get("end_time_s")
        end_text = "–" if is_missing(end) else f"{float(end):.3f}"
        error = html.escape(str(row["error"]))
        rows.append(f"<tr>{''.join(cells)}<td class=\"bad\">{html.escape(str(row['status']))}</td><td>{end_text}</td>"
                    f"<td style=\"text-align:left\">{error}</td>{_command_cell(info, row)}</tr>")
    return (f"<table><tr><th>case</th>{head}<th>seed index: seeds</th><th>status</th><th>stopped at t [s]</th>"
            f"<th>error</th><th>rerun alone</th></tr>{''.join(rows)}</table>")


def summary_table(frame, info):
    timing = info.get("timing", {})
    cluster = info.get("cluster", {})
    counts = frame["status"].value_counts().to_dict()
    items = [
        ("systems", ", ".join(f"{s['label']} ({s['path'] or 'built in Python'})" for s in info["systems"])),
        ("grid", "; ".join(f"{a['param']} = {', '.join(_value(v) for v in a['values'])}" for a in info["grid"])
         or "none"),
        ("fixed parameters", ", ".join(f"{k}={v}" for k, v in info.get("fixed", {}).items()) or "none"),
        ("seeds", f"{info['seeds']} replicates from base seed {info['base_seed']} into "
                  + ", ".join(sorted({p for s in info["systems"] for p in s.get("seed_params", [])}))
         if info.get("seeds") else "the SSP's seeds (no --seeds)"),
        ("stop time", f"{info['stop_time']:g} s" if info.get("stop_time") else "each SSP's DefaultExperiment"),
        ("cases", f"{len(frame)} of {info.get('cases', len(frame))}: "
                  + ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))),
        ("this invocation", f"{info.get('cases_run', '?')} run, {info.get('cases_skipped', 0)} resumed; "
                            f"status {info.get('status', '?')}"),
        ("cluster", f"{cluster.get('kind', '?')}, {cluster.get('workers', '?')} workers"
                    + (f" at {cluster['address']}" if cluster.get("address") else "")),
        ("timing", f"{timing.get('wall_time_s', '?')} s wall ({timing.get('setup_time_s', '?')} s set-up), "
                   f"{timing.get('runs_per_minute') or '–'} runs/min, mean case "
                   f"{timing.get('mean_case_wall_time_s', '?')} s"),
        ("versions", ", ".join(f"{k} {v}" for k, v in info.get("versions", {}).items())),
        ("started / finished", f"{info.get('started', '?')} / {info.get('finished', '?')}"),
    ]
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td style=\"text-align:left\">{html.escape(str(v))}</td></tr>"
                   for k, v in items)
    return f"<table>{rows}</table>"


def write_campaign_report(out_dir, frame=None, info=None, path=None):
    """Write ``OUT/report.html`` (from the files in ``out_dir`` unless given) and return its path."""
    import pandas as pd

    out_dir = Path(out_dir)
    frame = frame if frame is not None else pd.read_parquet(out_dir / TABLE_PARQUET)
    info = info if info is not None else json.loads((out_dir / CAMPAIGN_FILE).read_text())
    path = Path(path) if path else out_dir / "report.html"
    application = report_application(info)
    group_cols = group_columns(frame, info)
    labels = group_labels(frame, group_cols)
    metrics = metric_columns(frame)
    headline = application.campaign_headline_columns(metrics)
    sections = application.campaign_column_sections(metrics)
    title = "Campaign: " + " vs ".join(s["label"] for s in info["systems"])
    parts = [f"<h2>Campaign</h2>{summary_table(frame, info)}"]
    ok = frame["status"] == COMPLETED
    if ok.any() and headline:
        parts.append(figure_section(*figure_distributions(frame, labels, headline, application)))
        parts.append("<h2>Percentiles (completed cases)</h2>"
                     f"{percentile_table(frame, labels, headline, application)}")
        in_sections = {c for _, columns in sections for c in columns}
        others = [c for c in metrics if c not in headline and c not in in_sections]
        if others:
            parts.append("<details><summary>Other metrics</summary>"
                         f"{percentile_table(frame, labels, others, application)}</details>")
        for heading, columns in sections:
            if columns:
                parts.append(f"<h2>{html.escape(heading)} (completed cases)</h2>"
                             f"{percentile_table(frame, labels, columns, application)}")
        worst_title = application.campaign_column_title(headline[0])[0]
        parts.append(f"<h2>Worst cases: {html.escape(worst_title)}</h2>"
                     f"{worst_cases_table(frame, info, group_cols, headline[0], application)}")
    parts.append(f"<h2>Failed cases</h2>{failures_table(frame, info, group_cols)}")
    parts.append("<p>Full table: <code>metrics.parquet</code> / <code>metrics.csv</code> (SI units) next to this "
                 "report; definition and timing in <code>campaign.json</code>.</p>")
    write_file_atomically(path, page(title, parts))  # a stopped report leaves no half page
    return path
