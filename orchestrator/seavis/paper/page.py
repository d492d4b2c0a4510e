"""The report page ``<out>/index.html`` (and ``<out>/claims.json``): tables, figures, differences from the paper.

The section on the differences from the paper is the template ``differences.html`` of this
package (its links and the computed pitch sensitivity filled in here).
"""

import html
import json
import os
import subprocess
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import List, Optional

import numpy as np

from ...html import figure_section, page
from ..icd import ENVIRONMENT
from .claims import FAILS, HOLDS, NOT_COMPARABLE, ClaimResult, angle, length, seconds
from .experiments import EXPERIMENTS, GROUPS, members
from .figures import LINEARISATION_TITLE, figure_course, figure_gain_schedule, figure_linearisation, figure_settling
from .linearisation import LINEARISATION_FILE, load_linearisation
from .measures import deg, step_responses
from .processes import ROOT
from .registry import CLAIMS, QUALITATIVE, evaluate

EXTRA_STYLE = (".na{color:#777}.verdict{font-weight:600;white-space:nowrap}td.text,th.text{text-align:left}"
               "td.def{font-size:.85em;color:#555;text-align:left;max-width:26em}.summary{font-size:1.05em}")
VERDICT_CLASS = {HOLDS: "ok", FAILS: "bad", NOT_COMPARABLE: "na"}
#: Environment parameters the runs table shows (the disturbance window only for a disturbed run).
SHOWN_PARAMETERS = ("profile", "speed_mode", "survey_speed", "acceleration", "altitude_ref_start", "altitude_steps",
                    "disturbance_sigma", "disturbance_hold", "disturbance_hold_jitter", "disturbance_x_start",
                    "disturbance_x_end", "seed")


def esc(text):
    """``str(text)`` escaped for HTML."""
    return html.escape(str(text))


def claims_table(results):
    """The claims (or qualitative results) table of a list of :class:`ClaimResult`."""
    rows = []
    for r in results:
        rows.append(
            f"<tr><th>{esc(r.id)}</th><td class=\"text\">{esc(r.section)}</td><td class=\"text\">{esc(r.statement)}"
            f"</td><td>{esc(r.paper)}</td><td class=\"text\">{esc(r.measured)}</td>"
            f"<td class=\"verdict {VERDICT_CLASS[r.verdict]}\">{esc(r.verdict)}</td>"
            f"<td class=\"text\">{esc(r.reason)}</td><td class=\"def\">{esc(r.definition)}</td></tr>")
    return ("<table><tr><th>id</th><th class=\"text\">section</th><th class=\"text\">paper says</th><th>paper</th>"
            "<th class=\"text\">we measured</th><th>verdict</th><th class=\"text\">why</th>"
            f"<th class=\"text\">measurement</th></tr>{''.join(rows)}</table>")


def summary(results):
    """"5 hold, 20 do not hold, 1 not comparable" with the verdicts' colours."""
    counts = {v: sum(r.verdict == v for r in results) for v in (HOLDS, FAILS, NOT_COMPARABLE)}
    plural = {HOLDS: "hold", FAILS: "do not hold", NOT_COMPARABLE: "not comparable"}
    return ", ".join(f"<span class=\"{VERDICT_CLASS[v]}\">{n} {plural[v] if n != 1 else v}</span>"
                     for v, n in counts.items())


def runs_table(runs, records=None):
    """One row per experiment: link to its report, controller, figure, status, times, environment parameters."""
    records = {r["name"]: r for r in (records or [])}
    rows = []
    for experiment in EXPERIMENTS:
        run = runs[experiment.name]
        info = run.info
        env = info.get("parameters", {}).get(ENVIRONMENT, {})
        shown = {k: env[k] for k in SHOWN_PARAMETERS if k in env and not (k.startswith("disturbance_x") and
                                                                          not env.get("disturbance_sigma"))}
        status = run.status
        cls = "ok" if status == "completed" else "bad"
        record = records.get(experiment.name)
        if record and record["exit"] != 0:
            last = record["stderr"].strip().splitlines()[-1:] or [""]
            status = f"{status} (exit {record['exit']}: {last[0][:200]})"
        wall = info.get("wall_time_s")
        link = f"<a href=\"{esc(experiment.name)}/report.html\">{esc(experiment.name)}</a>"
        rows.append(f"<tr><th>{link}</th><td>{esc(experiment.controller)}</td><td class=\"text\">"
                    f"{esc(experiment.figure)}</td><td class=\"{cls}\">{esc(status)}</td>"
                    f"<td>{info.get('end_time', float('nan')):.1f}</td><td>{'' if wall is None else f'{wall:.1f}'}</td>"
                    f"<td class=\"def\">{esc(json.dumps(shown))}</td></tr>")
    return ("<table><tr><th>run (its own report)</th><th>controller</th><th class=\"text\">paper figure</th>"
            "<th>status</th><th>simulated [s]</th><th>master wall time [s]</th><th class=\"text\">environment parameters</th></tr>"
            f"{''.join(rows)}</table>")


def steps_table(step_tables):
    """The reference steps of the gain-scheduling runs, ``{label: step_responses}``."""
    rows = []
    for label, steps in step_tables.items():
        for s in steps:
            cells = [label, str(s["step"]), f"{s['t']:.1f}", f"{s['U']:.2f}", length(s["size"]), length(s["peak_e"]),
                     seconds(s["depth_settling"]), angle(s["peak_pitch"]), seconds(s["pitch_settling"]),
                     angle(s["peak_roll"]) + ("" if s["roll_excited"] else " (noise level)"),
                     seconds(s["roll_settling"]), angle(s["deflection"])]
            rows.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in cells) + "</tr>")
    head = ("controller", "step", "t [s]", "U [m/s]", "Δ altitude ref", "peak |e|", "depth settling", "peak |θ|",
            "pitch settling", "peak |φ|", "roll settling", "largest flap change")
    return ("<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr>" + "".join(rows) + "</table>")


def linearisation_table(responses):
    """Per speed: the step, the relative differences nonlinear against linear, A(U)'s eigenvalues."""
    rows = []
    for r in responses:
        eig = ", ".join(f"{v.real:.3g}{v.imag:+.3g}j" if abs(v.imag) > 1e-9 else f"{v.real:.3g}"
                        for v in sorted(r["eigenvalues"], key=lambda v: (v.real, v.imag)))
        rows.append(f"<tr><td>{r['U']:g}</td><td>{np.degrees(r['delta']):.4g}</td><td>{r['z_error']:.2%}</td>"
                    f"<td>{r['theta_error']:.2%}</td><td class=\"text\">{esc(eig)}</td></tr>")
    return ("<table><tr><th>U [m/s]</th><th>δ_tail [deg]</th><th>depth: max |nonlinear − linear| / max |nonlinear|"
            "</th><th>pitch: same</th><th class=\"text\">eigenvalues of A(U) [1/s]</th></tr>" + "".join(rows)
            + "</table>")


def linearisation_section(responses):
    """Figure, description and table of the linearisation check's ``responses``."""
    first = responses[0]
    step_at_1 = deg(first["delta"]) * first["U"] ** 2
    duration, dt = float(first["t"][-1]), float(first["t"][1] - first["t"][0])
    return (figure_section(*figure_linearisation(responses))
            + f"<p>Tail-flap step of {step_at_1:.3g}°·(1 m/s / U)² (the same lift at every speed), "
            f"from level trim, {duration:.3g} s, RK4 at {dt * 1000:.3g} ms on both: "
            "<code>seavis_core.vehicle.VehicleModel</code> against <code>seavis_core.linearise.linearise(U)"
            "</code> (<code>seavis_design.linearisation_check</code>). The open-loop vehicle keeps sinking (depth "
            "integrates ż) and pitches slowly: its only pitch stiffness is the cable moment.</p>"
            + linearisation_table(responses))


def git_revision():
    """Short commit of the checkout, "with uncommitted changes" if tracked files differ; "unknown" without git."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return f"{head}{' with uncommitted changes' if dirty else ''}" if head else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def differences_html(out, pitch_sensitivity=None):
    """The differences section from the template, links relative to ``out``.

    Parameters
    ----------
    out : path-like
        Where ``index.html`` goes.
    pitch_sensitivity : dict, optional
        ``printed_force`` [N], ``printed_accel`` [m/s^2], ``climb`` [m/s] of the linearisation check;
        without it the numbers read "–".
    """
    link = lambda name: html.escape(os.path.relpath(ROOT / "docs" / name, Path(out).resolve()))  # noqa: E731
    p = pitch_sensitivity or {}
    number = lambda key, spec: format(p[key], spec) if key in p else "–"  # noqa: E731
    template = resources.files(__package__).joinpath("differences.html").read_text(encoding="utf-8")
    return template.format(model_md=link("MODEL.md"), controllers_md=link("CONTROLLERS.md"),
                           printed_force=number("printed_force", ".0f"), printed_accel=number("printed_accel", ".1f"),
                           climb=number("climb", ".3f"))


@dataclass
class PaperReport:
    """What :func:`write_index` wrote: the page, and the claims and qualitative results in it."""

    path: Path
    claims: List[ClaimResult]
    qualitative: List[ClaimResult]
    runs: dict = field(default_factory=dict)
    records: Optional[list] = None

    def count(self, verdict):
        """How many claims have ``verdict``."""
        return sum(r.verdict == verdict for r in self.claims)


def group_sections(group, runs):
    """The figure(s) of one :class:`Group`, and the step table of a gain-scheduling group."""
    pair = [runs[e.name] for e in members(group)]
    title = f"{group.title}: {group.caption}"
    if group.kind == "course":
        window = pair[0].disturbance_range() if group.disturbed else None
        return [figure_section(*figure_course(pair, title, disturbed=window))]
    tables = {r.label: (step_responses(r.series) if r.series is not None else []) for r in pair}
    return [figure_section(*figure_gain_schedule(pair, title)), figure_section(*figure_settling(tables)),
            "<h2>Reference steps of the gain-scheduling runs</h2>" + steps_table(tables)]


def write_index(out, runs, records=None, linear=True, linear_failure=""):
    """Write ``out/index.html`` and ``out/claims.json`` from the loaded ``runs``.

    Parameters
    ----------
    out : path-like
    runs : dict
        ``{name: Run}`` of every experiment.
    records : list of dict, optional
        The run records of :func:`~orchestrator.seavis.paper.experiments.run_experiments` (exit status, stderr).
    linear : bool
        Include the linearisation check from ``out/linearisation.json``.
    linear_failure : str
        Why the check did not write that file (shown if it cannot be read).

    Returns
    -------
    PaperReport
    """
    out = Path(out)
    claims = evaluate(runs, CLAIMS)
    qualitative = evaluate(runs, QUALITATIVE)
    sensitivity = None
    parts = [
        f"<p>The experiments of the paper's Sec. V on our co-simulation: {len(EXPERIMENTS)} runs of "
        f"<code>python -m orchestrator run</code> (systems from <code>orchestrator/seavis/scenarios.py</code>), "
        f"measured by <code>orchestrator/seavis/paper/</code>. Code revision {esc(git_revision())}; generated "
        f"{esc(time.strftime('%Y-%m-%d %H:%M:%S'))}. How to read it: <code>docs/PAPER.md</code>.</p>",
        "<h2>Runs</h2>", runs_table(runs, records),
        f"<h2>Claims of Sec. V, measured</h2><p class=\"summary\">{len(claims)} claims: {summary(claims)}.</p>",
        claims_table(claims),
        f"<h2>Qualitative results</h2><p class=\"summary\">{summary(qualitative)}.</p>", claims_table(qualitative),
    ]
    for group in GROUPS:
        parts += group_sections(group, runs)
    if linear:
        try:
            responses, sensitivity = load_linearisation(out / LINEARISATION_FILE)
            parts.append(linearisation_section(responses))
        except (OSError, ValueError, KeyError, IndexError) as error:
            why = linear_failure or f"{type(error).__name__}: {error}"
            parts.append(f"<h2>{esc(LINEARISATION_TITLE)}</h2><p class=\"bad\">The linearisation check gave no "
                         f"results: {esc(why)}</p>")
    parts.append("<h2>Differences from the paper, and why</h2>" + differences_html(out, sensitivity))
    document = page("SeaVis: the paper's experiments (Sec. V) reproduced", parts, style=EXTRA_STYLE)
    path = out / "index.html"
    path.write_text(document, encoding="utf-8")
    (out / "claims.json").write_text(json.dumps({"claims": [r.__dict__ for r in claims],
                                                 "qualitative": [r.__dict__ for r in qualitative]},
                                                indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return PaperReport(path, claims, qualitative, runs, records)
