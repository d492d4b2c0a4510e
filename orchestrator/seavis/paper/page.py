"""The report page ``<out>/index.html`` (and ``<out>/claims.json``): both studies, ablations, figures, differences.

The page: the studies and their PID tuning records; the runs; the claims table with, per
claim, the measurement, verdict and cause on each plant; the qualitative results likewise; the
ablations and the verdicts they flip; the actuation of every run; the disturbances met; the
figures of each study; the linearisation check; the differences from the paper (the package
template ``differences.html``, its links and the computed pitch sensitivity filled in here).
"""

import html
import json
import os
import subprocess
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Dict, List, Optional

from ...report.html import GLOSSARY_ID, figure_section, glossary, page
from .ablations import cause, flips
from .answer import answer_section, comparison_table
from .matched import MATCHED_TITLE, evaluate_matched, matched_experiments
from .claims import FAILS, HOLDS, NOT_COMPARABLE, ClaimResult
from .experiments import GROUPS
from .figures import (LINEARISATION_TITLE, figure_course, figure_gain_schedule, figure_linearisation, figure_settling,
                      figure_step)
from .linearisation import LINEARISATION_FILE, load_linearisation
from .measures import deg, step_responses
from .processes import ROOT
from .reference_logs import disturbed_table, figure_overlays, logs_data, logs_table
from .registry import CLAIMS, QUALITATIVE, evaluate
from .studies import PHYSICAL, PUBLISHED, STUDIES, members, study_runs
from .tuning import MEASURED_BAND, Tuning, measured_tuning
from .tables import (ablation_table, actuation_table, claims_table, disturbance_table, esc, linearisation_table,
                     runs_table, steps_table, summary, tuning_table)

#: The abbreviations and symbols of the page, spelt out in its glossary.
GLOSSARY = (
    ("LQR", "linear-quadratic regulator: the gain-scheduled state-feedback controller"),
    ("PID", "proportional-integral-derivative controller: the paper's baseline"),
    ("e", "altitude error: environment.altitude_ref − (environment.seabed_depth − vehicle.z), positive when the "
          "vehicle is deeper than wanted"),
    ("RMS", "root mean square: √(mean of the squares) over the rows measured"),
    ("max |·|", "the largest absolute value over the rows measured"),
    ("TV", "total variation: Σ|Δ·|, the sum of the absolute changes from one recorded row to the next (a flap's "
           "travel; for a command, how much the controller moves its demand)"),
    ("δ, u", "actual flap deflection after the servo (servos.delta_*) and the controller's command (controller.u_*); "
             "flaps port, stbd (starboard) and tail; u1, u2, u3 in the paper"),
    ("φ, θ", "roll and pitch angle of the vehicle"),
    ("U", "tow speed [m/s]"),
    ("σ", "standard deviation"),
    ("n", "the paper's disturbance vector"),
    ("A(U), B(U)", "state and input matrices of the vehicle linearised at tow speed U"),
    ("D1–D11", "the deviations of our model from the paper's printed equations (docs/MODEL.md)"),
    ("Sec. V, V-B, V-C, V-D", "sections of the paper: its experiments; nominal course, disturbances, gain scheduling"),
    ("–", "no value: not measured, or not applicable"),
)

EXTRA_STYLE = (".na{color:#777}.verdict{font-weight:600;white-space:nowrap}td.text,th.text{text-align:left}"
               "td.def{font-size:.85em;color:#555;text-align:left;min-width:14em;max-width:26em}"
               ".summary{font-size:1.05em}")


def linearisation_section(responses):
    """Figure, description and table of the linearisation check's ``responses``."""
    first = responses[0]
    step_at_1 = deg(first["delta"]) * first["U"] ** 2
    duration, dt = float(first["t"][-1]), float(first["t"][1] - first["t"][0])
    return (figure_section(*figure_linearisation(responses))
            + f"<p>Tail-flap step of {step_at_1:.3g}°·(1 m/s / U)² (the same lift at every speed), "
            f"from level trim, {duration:.3g} s, RK4 at {dt * 1000:.3g} ms on both: "
            "<code>seavis_core.vehicle.VehicleModel</code> against <code>seavis_design.linearise.linearise(U)"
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
class StudyResult:
    """One study's verdicts: its claims, its qualitative results and the tuning record they used."""

    claims: List[ClaimResult]
    qualitative: List[ClaimResult]
    tuning: object = None


@dataclass
class PaperReport:
    """What :func:`write_index` wrote: the page, and per study the claims and qualitative results in it."""

    path: Path
    studies: Dict[str, StudyResult]
    ablations: list = field(default_factory=list)
    runs: dict = field(default_factory=dict)
    records: Optional[list] = None

    @property
    def claims(self):
        """Every study's quantitative claims, study after study."""
        return [r for s in STUDIES if s.name in self.studies for r in self.studies[s.name].claims]

    @property
    def qualitative(self):
        """Every study's qualitative results, study after study."""
        return [r for s in STUDIES if s.name in self.studies for r in self.studies[s.name].qualitative]

    def count(self, verdict, study=None):
        """How many claims have ``verdict`` (in ``study``, a name, or in all)."""
        claims = self.studies[study].claims if study else self.claims
        return sum(r.verdict == verdict for r in claims)

    def summary_line(self):
        """"as published: 10 hold, …; physical: …" for the command's last line."""
        return "; ".join(f"{s.title.lower()}: {len(self.studies[s.name].claims)} claims, "
                         f"{self.count(HOLDS, s.name)} hold, {self.count(FAILS, s.name)} do not hold, "
                         f"{self.count(NOT_COMPARABLE, s.name)} not comparable" for s in STUDIES
                         if s.name in self.studies)


def group_sections(group, study, runs):
    """The figure(s) of one :class:`Group` of ``study``, and the step table of a gain-scheduling group."""
    pair = [runs[e.name] for e in members(group, study) if e.name in runs]
    title = f"{study.title}: {group.title}: {group.caption}"
    if group.kind == "course":
        window = pair[0].disturbance_range() if group.disturbed and pair else None
        return [figure_section(*figure_course(pair, title, disturbed=window))]
    if group.kind == "step":
        return [figure_section(*figure_step(pair, MEASURED_BAND, title))]
    tables = {r.label: (step_responses(r.series) if r.series is not None else []) for r in pair}
    return [figure_section(*figure_gain_schedule(pair, title)),
            figure_section(*figure_settling(tables, f"{study.title}: settling time and flap deflection per reference "
                                                    "step against speed")),
            f"<h2>{esc(study.title)}: reference steps of the gain-scheduling runs</h2>" + steps_table(tables)]


def study_tuning(study, roles, tunings):
    """The tuning record ``study``'s claims use: its FMU's (``tunings``), or measured on its flat-step runs."""
    if study.tuned:
        return tunings.get(study.name)
    return measured_tuning(roles, study.title, study.step_systems,
                           note="the reference's own gains, as its script ran them: nothing was tuned here")


def reference_logs_section(published, logs):
    """The reference's logged runs against the published study's (``{role: Run}``): tables and overlays."""
    head = "<h2>The reference's logged runs against ours (as published)</h2>"
    if logs is None:
        return head + "<p>No reference logs were read (<code>paper --reference-logs DIR</code>).</p>"
    figures = "".join(figure_section(title, svg) for title, svg in figure_overlays(published, logs))
    return (head + "<p>The reference's own 5 m/s runs (shared/reference/logs, read at run time; its script rounds "
            "every value to 3 decimals), beside the runs of the published study: the same controllers on the same "
            "plant as its script simulated it. Nothing was tuned to them.</p>"
            + logs_table(published, logs)
            + "<h3>Disturbed runs: statistics of one realisation each</h3>" + disturbed_table(published, logs)
            + figures)


def reference_logs_data(published, logs):
    """The numbers of :func:`reference_logs_section` for ``claims.json`` (None without logs)."""
    return None if logs is None else logs_data(published, logs)


def evaluate_studies(runs, tunings):
    """``{study name: StudyResult}`` of every study on ``runs`` (``{name: Run}``), with ``tunings`` per study.

    A study that was not tuned here (:attr:`~.studies.Study.tuned`) gets its record measured on its own
    flat-step runs, and its PID-against-LQR claims verdicts on the pair as it ran.
    """
    results = {}
    for study in STUDIES:
        roles = study_runs(runs, study)
        tuning = study_tuning(study, roles, tunings)
        results[study.name] = StudyResult(evaluate(roles, CLAIMS, tuning, study.tuned),
                                          evaluate(roles, QUALITATIVE, tuning, study.tuned), tuning)
    return results


def table_rows(studies, kind, ablation_results):
    """Rows of :func:`~.tables.claims_table` for ``kind`` ("claims" or "qualitative")."""
    by_study = {name: getattr(result, kind) for name, result in studies.items()}
    first = by_study[STUDIES[0].name]
    rows = []
    for i, head in enumerate(first):
        per_study = {}
        for study in STUDIES:
            result = by_study[study.name][i]
            others = {s.title: by_study[s.name][i] for s in STUDIES if s is not study}
            per_study[study.name] = (result, cause(result, others, ablation_results if study is PHYSICAL else ()))
        rows.append((head, per_study))
    return rows


def run_entries(runs, ablation_runs=()):
    """``[(where, Run)]``: every study's runs, then the ablations'."""
    entries = [(study.title, runs[e.name]) for study in STUDIES for e in study.experiments if e.name in runs]
    return entries + [(f"ablation {a.name} ({PHYSICAL.title.lower()})", runs[a.folder]) for a in ablation_runs
                      if a.folder in runs]


def write_index(out, runs, tunings=None, records=None, ablations=(), skipped=None, linear=True, linear_failure="",
                reference_logs=None):
    """Write ``out/index.html`` and ``out/claims.json`` from the loaded ``runs``.

    Parameters
    ----------
    out : path-like
    runs : dict
        ``{name: Run}`` of every study's runs and of the ablations that ran.
    tunings : dict, optional
        ``{study name: Tuning}``; a study without one has its PID-against-LQR claims "not comparable".
    records : list of dict, optional
        The run records of :func:`~orchestrator.seavis.paper.experiments.run_experiments` (exit status, stderr).
    ablations : sequence of Ablation
        The ablations of the command (run or not).
    skipped : dict, optional
        ``{ablation name: why}`` of those not run.
    linear : bool
        Include the linearisation check from ``out/linearisation.json``.
    linear_failure : str
        Why the check did not write that file (shown if it cannot be read).
    reference_logs : ReferenceLogs, optional
        The reference's logged runs (:func:`~.reference_logs.load_reference_logs`); None: the page says none
        were read.

    Returns
    -------
    PaperReport
    """
    out = Path(out)
    tunings = tunings or {}
    studies = evaluate_studies(runs, tunings)
    physical = studies[PHYSICAL.name]
    ablation_results = flips(runs, physical.claims + physical.qualitative, tunings.get(PHYSICAL.name), ablations,
                             skipped, records) if ablations else []
    entries = run_entries(runs, ablations) + [(MATCHED_TITLE, runs[e.name]) for e in matched_experiments()
                                              if e.name in runs]
    matched = evaluate_matched(runs) if any(e.name in runs for e in matched_experiments()) else None
    study_text = "".join(f"<li><b>{esc(s.title)}</b> (systems <code>{esc(s.system('ledges'))}</code>, …): "
                         f"{esc(s.description)}.</li>" for s in STUDIES)
    counts = "; ".join(f"{esc(s.title)}: {summary(studies[s.name].claims)}" for s in STUDIES)
    qualitative_counts = "; ".join(f"{esc(s.title)}: {summary(studies[s.name].qualitative)}" for s in STUDIES)
    parts = [
        f"<p>The experiments of the paper's Sec. V on two plants: {len(entries)} runs of <code>python -m orchestrator "
        f"run</code> (systems from <code>orchestrator/seavis/scenarios.py</code>), measured by "
        f"<code>orchestrator/seavis/paper/</code>. Code revision {esc(git_revision())}; generated "
        f"{esc(time.strftime('%Y-%m-%d %H:%M:%S'))}. How to read it: <code>docs/PAPER.md</code>; abbreviations: "
        f"<a href=\"#{GLOSSARY_ID}\">glossary</a>.</p><ul>{study_text}</ul>",
        answer_section(studies, matched),
        reference_logs_section(study_runs(runs, PUBLISHED), reference_logs),
        "<h2>Every comparison of PID and LQR, pair by pair</h2><p>The claims that compare the two controllers "
        "(the paper's precondition: the same settling time). On a pair whose settling times do not match, a study "
        "tuned here says \"not comparable: PID not matched\"; the published pair, never tuned here, is judged as "
        "it ran, its settling times beside it.</p>" + comparison_table(studies, matched),
        f"<h2>Claims of Sec. V, measured on both plants</h2><p class=\"summary\">{len(CLAIMS)} claims. {counts}.</p>",
        claims_table(table_rows(studies, "claims", ablation_results), STUDIES),
        f"<h2>Qualitative results</h2><p class=\"summary\">{qualitative_counts}.</p>",
        claims_table(table_rows(studies, "qualitative", ablation_results), STUDIES),
        "<h2>Tuning records (the paper's rule: the PID matches the LQR's depth settling time on flat terrain)</h2>"
        + tuning_table(STUDIES, {s.name: studies[s.name].tuning or Tuning(s.plant, "–", error="not read")
                                 for s in STUDIES}),
        "<h2>Ablations: which verdict of the physical study each design choice decides</h2>"
        "<p>Each ablation reruns one physical-study run (the nominal course) with one feature switched off, "
        "and the physical study's claims are evaluated again with it in that run's place.</p>"
        + ablation_table(ablation_results),
        "<h2>Runs</h2>", runs_table(entries, records),
        "<h2>Actuation of every run (after the controller start)</h2>" + actuation_table(entries),
        "<h2>Disturbances met</h2>" + disturbance_table(entries),
    ]
    for study in STUDIES:
        for group in GROUPS:
            parts += group_sections(group, study, runs)
    sensitivity = None
    if linear:
        try:
            responses, sensitivity = load_linearisation(out / LINEARISATION_FILE)
            parts.append(linearisation_section(responses))
        except (OSError, ValueError, KeyError, IndexError) as error:
            why = linear_failure or f"{type(error).__name__}: {error}"
            parts.append(f"<h2>{esc(LINEARISATION_TITLE)}</h2><p class=\"bad\">The linearisation check gave no "
                         f"results: {esc(why)}</p>")
    parts.append("<h2>Differences from the paper, and why</h2>" + differences_html(out, sensitivity))
    parts.append(glossary([(name, esc(meaning)) for name, meaning in GLOSSARY]))
    document = page("SeaVis: the paper's experiments (Sec. V) reproduced, as published and on the physical model",
                    parts, style=EXTRA_STYLE)
    path = out / "index.html"
    path.write_text(document, encoding="utf-8")
    data = {"matched": None if matched is None else {"claims": [r.__dict__ for r in matched[0]],
                                                     "qualitative": [r.__dict__ for r in matched[1]],
                                                     "tuning": matched[2].as_dict()},
            "reference_logs": reference_logs_data(study_runs(runs, PUBLISHED), reference_logs),
            "studies": {name: {"claims": [r.__dict__ for r in result.claims],
                               "qualitative": [r.__dict__ for r in result.qualitative],
                               "tuning": result.tuning.as_dict() if result.tuning is not None else None}
                        for name, result in studies.items()},
            "ablations": [{"id": r.ablation.name, "title": r.ablation.title, "run": r.ablation.folder,
                           "status": r.status, "overrides": [list(o) for o in r.overrides],
                           "flipped": [list(f) for f in (r.flipped or [])]} for r in ablation_results]}
    (out / "claims.json").write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return PaperReport(path, studies, ablation_results, runs, records)

