"""What every report says about the runs it shows: what ran, where the result files are, the full record.

* :func:`what_ran_table`: system, status, simulated span, wall time, when the
  run started and ended, the master's version, commit and tick loop, FMU versions and parameters, one column per run (an
  application adds rows of its own, e.g. which design ran);
* :func:`files_list`: relative links to each run's ``results.csv``,
  ``run.json`` and ``metrics.json``;
* :func:`metadata_section`: the rest of ``run.json`` as tables (FMUs with their
  GUIDs, parameters, result columns with units and descriptions).

Values are shown as text, never as raw JSON: a missing value is an en dash.
A run's folder is :func:`run_folder`; when it is not known (a run not read
from a results folder) there are no links and no end time.
"""

import html
import os
import time
from pathlib import Path
from urllib.parse import quote

from ..results.provenance import source_commit
from ..observer.result_formats import RESULT_FILES as RESULTS_TABLES

#: The files of a results folder the reports link to, in this order (those that exist).
RESULT_FILES = (*RESULTS_TABLES.values(), "run.json", "metrics.json")
#: ``run.json`` keys shown by :func:`what_ran_table` or in a table of their own, so not again in the record.
SHOWN_KEYS = ("system", "description", "origin", "application", "status", "start_time", "stop_time",
              "end_time", "base_steps", "base_step", "wall_time_s", "real_time_factor", "master", "started_at", "fmus",
              "parameters", "columns")
MISSING = "–"


def run_folder(run):
    """The results folder ``run`` was read from, or None.

    :class:`~orchestrator.results.read.RunData` has no field for it: whoever reads
    a folder (the runner, ``compare``) sets ``run.folder``.
    """
    folder = getattr(run, "folder", None)
    return Path(folder) if folder is not None else None


def value_text(value):
    """A ``run.json`` value as text for a table cell: no JSON syntax, an en dash for a missing value."""
    if value is None:
        return MISSING
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        return "; ".join(f"{k}: {value_text(v)}" for k, v in value.items()) or MISSING
    if isinstance(value, (list, tuple)):
        return ", ".join(value_text(v) for v in value) or MISSING
    return str(value)


def ended_at(run):
    """When the run ended, as the time ``run.json`` was last written (UTC), or None without a folder."""
    folder = run_folder(run)
    try:
        stamp = (folder / "run.json").stat().st_mtime if folder is not None else None
    except OSError:
        return None
    return None if stamp is None else time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(stamp))


def status_banner(run):
    """A red line for a run that did not complete, else an empty string."""
    status = run.info.get("status", "")
    if not status or status == "completed":
        return ""
    return (f"<p class=\"bad\"><b>{html.escape(run.label)}: run {html.escape(status)}</b> at "
            f"t = {_number(run.info.get('end_time'))} s: {html.escape(value_text(run.info.get('error')))}</p>")


def _number(value, spec="g"):
    return format(value, spec) if isinstance(value, (int, float)) and not isinstance(value, bool) else MISSING


def _simulated(info):
    span = f"{_number(info.get('start_time'))}–{_number(info.get('end_time'))} s"
    step = info.get("base_step")
    steps = f", {info['base_steps']} base steps" if isinstance(info.get("base_steps"), int) else ""
    return (f"{span} (stop time {_number(info.get('stop_time'))} s){steps}"
            + (f" of {_number(step * 1000)} ms" if isinstance(step, (int, float)) and steps else ""))


def _wall(info):
    wall, factor = info.get("wall_time_s"), info.get("real_time_factor")
    return f"{_number(wall, '.2f')} s" + (f" ({_number(factor)}× real time)" if factor is not None else "")


def _fmus(info):
    fmus = info.get("fmus") or {}
    return "<br>".join(f"<span title=\"GUID {html.escape(value_text(f.get('guid')), quote=True)}\">"
                       f"{html.escape(instance)}: {html.escape(value_text(f.get('model_name')))} "
                       f"{html.escape(value_text(f.get('version')))}</span>" for instance, f in fmus.items()) or MISSING


def _parameters(info):
    parameters = info.get("parameters") or {}
    return html.escape("; ".join(f"{instance}.{name} = {value_text(value)}" for instance, values in parameters.items()
                                 for name, value in values.items()) or MISSING)


def _status(info):
    status = info.get("status") or MISSING
    cls = "ok" if status == "completed" else "bad"
    return f"<span class=\"{cls}\">{html.escape(status)}</span>"


def what_ran_table(runs, extra_rows=()):
    """The "what ran" table: one row per fact, one column per run.

    Parameters
    ----------
    runs : list of RunData
    extra_rows : sequence of (str, list of str)
        ``(title, [HTML cell per run])`` an application adds after the system's row.

    Returns
    -------
    str
        HTML: the table, and the commit of the master that wrote the report.
    """
    rows = [("system", [html.escape(f"{r.info.get('system') or r.label}") +
                        (f" — {html.escape(r.info['description'])}" if r.info.get("description") else "")
                        for r in runs])]
    rows += list(extra_rows)
    rows += [
        ("status", [_status(r.info) for r in runs]),
        ("simulated", [html.escape(_simulated(r.info)) for r in runs]),
        ("master wall time", [html.escape(_wall(r.info)) for r in runs]),
        ("run started", [html.escape(value_text(r.info.get("started_at"))) for r in runs]),
        ("run ended", [html.escape(ended_at(r) or MISSING) + (" (when run.json was written)" if ended_at(r) else "")
                       for r in runs]),
        ("master (version, commit, tick loop)", [html.escape(_master(r.info)) for r in runs]),
        ("order of exchange", [html.escape(_exchange(r.info)) for r in runs]),
        ("FMUs (instance: model version)", [_fmus(r.info) for r in runs]),
        ("parameters set", [_parameters(r.info) for r in runs]),
        ("system file", [html.escape(value_text(r.info.get("origin"))) for r in runs]),
        ("application", [html.escape(value_text(r.info.get("application"))) for r in runs]),
    ]
    head = "".join(f"<th class=\"text\">{html.escape(r.label)}</th>" for r in runs)
    body = "".join(f"<tr><th>{html.escape(title)}</th>" + "".join(f"<td class=\"text\">{c}</td>" for c in cells)
                   + "</tr>" for title, cells in rows)
    return (f"<table class=\"what-ran\"><tr><th></th>{head}</tr>{body}</table>"
            f"<p class=\"note\">This report was written by the master at commit "
            f"{html.escape(source_commit() or 'unknown (not a git checkout)')}.</p>")


def _master(info):
    master = info.get("master")
    if not isinstance(master, dict):
        return "not recorded in run.json"
    text = (f"{value_text(master.get('version'))}, {value_text(master.get('commit'))}, "
            f"{value_text(master.get('step_loop'))}")
    split = master.get("instances_by_process")
    if isinstance(split, list) and len(split) > 1:
        text += f", {len(split)} stepping processes (" + "; ".join(
            ", ".join(value_text(name) for name in names) for names in split if isinstance(names, list)) + ")"
    return text


def _exchange(info):
    """How the run exchanged values between its components (``run.json``'s ``exchange``)."""
    exchange = info.get("exchange")
    if not isinstance(exchange, dict):
        return "not recorded in run.json"
    if exchange.get("scheme") == "jacobi":
        return "Jacobi: every input from the outputs as they were at the start of the base step"
    if exchange.get("scheme") == "sequential" and isinstance(exchange.get("order"), list):
        return ("sequential (Gauss-Seidel), each input from the outputs as they are when its component steps: "
                + " → ".join(value_text(name) for name in exchange["order"]))
    return value_text(exchange)


def _href(target, report_dir):
    return html.escape(quote(os.path.relpath(target, report_dir).replace(os.sep, "/")), quote=True)


def files_list(runs, report_path):
    """Links (relative to ``report_path``'s folder) to every run's result files; for several runs, their reports too.

    Returns
    -------
    str
        HTML: one list per run (a note where the run's folder is not known).
    """
    report_dir = Path(report_path).resolve().parent
    parts = []
    for run in runs:
        folder = run_folder(run)
        if folder is None:
            parts.append(f"<p>{html.escape(run.label)}: the result files are not known (not read from a folder).</p>")
            continue
        names = [n for n in RESULT_FILES if (folder / n).exists()]
        if folder.resolve() != report_dir and (folder / "report.html").exists():
            names.append("report.html")
        links = "".join(f"<li><a href=\"{_href(folder.resolve() / name, report_dir)}\">{html.escape(name)}</a></li>"
                        for name in names)
        where = "" if folder.resolve() == report_dir else f" (folder <code>{html.escape(str(folder))}</code>)"
        prefix = f"<b>{html.escape(run.label)}</b>{where}: " if len(runs) > 1 or where else ""
        parts.append(f"<ul class=\"files\">{'<li>' + prefix + '</li>' if prefix else ''}{links}</ul>")
    return "".join(parts)


def columns_table(info):
    """HTML table of the result columns: unit, description and FMU of each."""
    columns = info.get("columns", [])
    if not columns:
        return ""
    rows = "".join(f"<tr><td>{html.escape(c['name'])}</td><td>{html.escape(c.get('unit') or '')}</td>"
                   f"<td class=\"text\">{html.escape(c.get('description') or '')}</td>"
                   f"<td class=\"text\">{html.escape(value_text(c.get('fmu')))}</td></tr>" for c in columns)
    return ("<details><summary>Columns (units and descriptions from the FMUs)</summary><table><tr><th>column</th>"
            f"<th>unit</th><th class=\"text\">description</th><th class=\"text\">FMU</th></tr>{rows}</table></details>")


def fmus_table(info):
    """HTML table of the FMUs: instance, model, FMI version, version, GUID, generation tool and source file."""
    fmus = info.get("fmus") or {}
    if not fmus:
        return ""
    keys = ("model_name", "fmi_version", "version", "guid", "generation_tool", "source")
    rows = "".join(f"<tr><th>{html.escape(instance)}</th>"
                   + "".join(f"<td class=\"text\">{html.escape(value_text(f.get(k)))}</td>" for k in keys) + "</tr>"
                   for instance, f in fmus.items())
    head = "".join(f"<th class=\"text\">{k.replace('_', ' ')}</th>" for k in keys)
    return f"<details><summary>FMUs</summary><table><tr><th>instance</th>{head}</tr>{rows}</table></details>"


def parameters_table(info):
    """HTML table of the parameters the run set: instance, name, value."""
    parameters = info.get("parameters") or {}
    rows = "".join(f"<tr><th>{html.escape(instance)}</th><td class=\"text\">{html.escape(name)}</td>"
                   f"<td class=\"text\">{html.escape(value_text(value))}</td></tr>"
                   for instance, values in parameters.items() for name, value in values.items())
    if not rows:
        return ""
    return ("<details><summary>Parameters</summary><table><tr><th>instance</th><th class=\"text\">name</th>"
            f"<th class=\"text\">value</th></tr>{rows}</table></details>")


def metadata_section(run):
    """The rest of a run's ``run.json``: its other entries, then FMUs, parameters and columns folded away."""
    rows = "".join(f"<tr><th>{html.escape(str(k))}</th><td class=\"text\">{html.escape(value_text(v))}</td></tr>"
                   for k, v in run.info.items() if k not in SHOWN_KEYS)
    return (f"<table>{rows}</table>" if rows else "") + fmus_table(run.info) + parameters_table(run.info) + \
        columns_table(run.info)
