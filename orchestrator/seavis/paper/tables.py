"""The report's tables: claims per plant, runs, actuation, disturbances, tuning records, ablations, steps.

Every value arrives in SI and is converted for display here (angles through
:func:`~.measures.deg`, the one degree conversion, lengths to cm by :func:`~.claims.length`).
"""

import html

from ...report.run_summary import value_text
from ..icd import CONTROLLER, ENVIRONMENT, FLAPS
from ..metrics import actuation
from .claims import FAILS, HOLDS, NOT_COMPARABLE, angle, length, seconds
from .course import CONTROL_START
from .disturbance import heave_sigma
from .measures import deg

VERDICT_CLASS = {HOLDS: "ok", FAILS: "bad", NOT_COMPARABLE: "na"}
#: Environment parameters the runs table shows (the disturbance ones only for a disturbed run).
SHOWN_PARAMETERS = ("profile", "speed_mode", "survey_speed", "acceleration", "altitude_ref_start", "altitude_steps",
                    "disturbance_sigma", "disturbance_reading", "disturbance_hold", "disturbance_hold_jitter",
                    "disturbance_x_start", "disturbance_x_end", "seed")
#: Controller parameters the runs table shows: which design ran (and an ablation's overrides).
DESIGN_PARAMETERS = ("design", "design_model", "plant", "seabed_feedforward", "flap_angle_feedback", "demand_limit",
                     "altitude_scale")


def esc(text):
    """``str(text)`` escaped for HTML."""
    return html.escape(str(text))


def verdict_span(result):
    """The verdict of one :class:`ClaimResult` as a coloured inline element."""
    return f"<span class=\"verdict {VERDICT_CLASS[result.verdict]}\">{esc(result.verdict)}</span>"


def folded(text, limit=90):
    """``text`` escaped; folded away behind "why" when longer than ``limit`` characters."""
    if len(text) <= limit:
        return esc(text)
    return f"<details><summary>why</summary>{esc(text)}</details>"


def claims_table(rows, studies):
    """The claims table: per claim the paper's statement and, per study, measured, verdict and cause.

    Parameters
    ----------
    rows : list of (Claim-like, dict)
        ``(first study's ClaimResult, {study name: (ClaimResult, cause text)})`` per claim.
    studies : sequence of Study
    """
    head = "".join(f"<th class=\"text\">{esc(s.title)}</th>" for s in studies)
    body = []
    for first, per_study in rows:
        cells = "".join(f"<td class=\"text\">{esc(result.measured)}<br>{verdict_span(result)}"
                        f"{'<br>' + folded(why) if why else ''}</td>"
                        for result, why in (per_study[s.name] for s in studies))
        body.append(f"<tr><th>{esc(first.id)}</th><td class=\"text\">{esc(first.statement)} <i>({esc(first.paper)}, "
                    f"Sec. {esc(first.section)})</i><details><summary>measurement</summary>{esc(first.definition)}"
                    f"</details></td>{cells}</tr>")
    return (f"<table class=\"claims\"><tr><th>id</th><th class=\"text\">paper says</th>{head}</tr>"
            f"{''.join(body)}</table>")


def summary(results):
    """"5 hold, 20 do not hold, 1 not comparable" with the verdicts' colours."""
    counts = {v: sum(r.verdict == v for r in results) for v in (HOLDS, FAILS, NOT_COMPARABLE)}
    plural = {HOLDS: "hold", FAILS: "do not hold", NOT_COMPARABLE: "not comparable"}
    return ", ".join(f"<span class=\"{VERDICT_CLASS[v]}\">{n} {plural[v] if n != 1 else v}</span>"
                     for v, n in counts.items())


def runs_table(entries, records=None):
    """One row per run: link to its report, study, controller, figure, status, times, design and environment.

    The design and environment parameters read as text (``design: paper; design_model: reference``), as
    every report writes ``run.json`` values (:func:`~orchestrator.report.run_summary.value_text`).

    Parameters
    ----------
    entries : list of (str, Run)
        ``(study or ablation title, run)``.
    records : list of dict, optional
        The child processes' records (exit status, stderr).
    """
    records = {r["name"]: r for r in (records or [])}
    rows = []
    for where, run in entries:
        experiment, info = run.experiment, run.info
        env = info.get("parameters", {}).get(ENVIRONMENT, {})
        shown = {k: env[k] for k in SHOWN_PARAMETERS if k in env and not (k.startswith("disturbance_") and
                                                                          k != "disturbance_sigma" and
                                                                          not env.get("disturbance_sigma"))}
        controller = info.get("parameters", {}).get(CONTROLLER, {})
        design = {k: controller[k] for k in DESIGN_PARAMETERS if k in controller}
        status = run.status
        cls = "ok" if status == "completed" else "bad"
        record = records.get(experiment.name)
        if record and record["exit"] != 0:
            last = record["stderr"].strip().splitlines()[-1:] or [""]
            status = f"{status} (exit {record['exit']}: {last[0][:200]})"
        wall = info.get("wall_time_s")
        name = esc(experiment.name)
        link = f"<a href=\"{name}/report.html\">{name}</a>" if experiment.report else f"{name} (no report)"
        rows.append(f"<tr><th>{link}</th><td class=\"text\">{esc(where)}</td><td>{esc(experiment.controller)}</td>"
                    f"<td class=\"text\">{esc(experiment.figure)}</td><td class=\"{cls}\">{esc(status)}</td>"
                    f"<td>{info.get('end_time', float('nan')):.1f}</td><td>{'' if wall is None else f'{wall:.1f}'}</td>"
                    f"<td class=\"def\">{esc(value_text(design))}</td><td class=\"def\">{esc(value_text(shown))}</td>"
                    "</tr>")
    return ("<table><tr><th>run (its own report)</th><th class=\"text\">study</th><th>controller</th>"
            "<th class=\"text\">paper figure</th><th>status</th><th>simulated [s]</th><th>master wall time [s]</th>"
            "<th class=\"text\">controller design</th><th class=\"text\">environment parameters</th></tr>"
            f"{''.join(rows)}</table>")


def actuation_table(entries):
    """Per run, after the controller start: max |·| and total variation of each actual deflection δ and each
    command u, and the RMS of the tail deflection, in degrees (:func:`~orchestrator.seavis.metrics.actuation`)."""
    head = ["run", "study"]
    for flap in FLAPS:
        head += [f"max |δ {flap}|", f"TV δ {flap}", f"max |u {flap}|", f"TV u {flap}"]
    head.append("RMS δ tail")
    rows = []
    for where, run in entries:
        if run.series is None:
            rows.append(f"<tr><th>{esc(run.experiment.name)}</th><td class=\"text\">{esc(where)}</td>"
                        f"<td colspan=\"{len(head) - 2}\" class=\"na\">no results</td></tr>")
            continue
        a = actuation(run.series, run.series["time"] >= CONTROL_START)
        keys = []
        for flap in FLAPS:
            keys += [f"max_abs_delta_{flap}_rad", f"total_variation_delta_{flap}_rad", f"max_abs_u_{flap}_rad",
                     f"total_variation_u_{flap}_rad"]
        keys.append("rms_delta_tail_rad")
        cells = "".join(f"<td>{deg(a[k]):.2f}</td>" if k in a else "<td class=\"na\">–</td>" for k in keys)
        rows.append(f"<tr><th>{esc(run.experiment.name)}</th><td class=\"text\">{esc(where)}</td>{cells}</tr>")
    return ("<table><tr>" + "".join(f"<th>{esc(h)}{'' if h in ('run', 'study') else ' [°]'}</th>" for h in head)
            + "</tr>" + "".join(rows) + "</table>")


def disturbance_table(entries):
    """Per disturbed run: the reading of n, the stated and the measured σ of the heave-acceleration disturbance."""
    rows = []
    for where, run in entries:
        sigma = heave_sigma(run)
        if sigma is None:
            continue
        measured = "–" if sigma["measured"] != sigma["measured"] else f"{sigma['measured']:.3g}"
        rows.append(f"<tr><th>{esc(run.experiment.name)}</th><td class=\"text\">{esc(where)}</td>"
                    f"<td>{esc(sigma['reading'])}</td><td>{sigma['stated']:.3g}</td><td>{measured}</td></tr>")
    if not rows:
        return "<p>No disturbed run.</p>"
    return ("<table><tr><th>run</th><th class=\"text\">study</th><th>reading of n</th>"
            "<th>σ of the heave acceleration, stated [m/s²]</th><th>measured in the disturbed stretch [m/s²]</th></tr>"
            + "".join(rows) + "</table>")


def tuning_table(studies, tunings):
    """Per study: the PID tuning record read from its PID FMU."""
    rows = "".join(f"<tr><th>{esc(s.title)}</th><td>{esc(s.plant)}</td>"
                   f"<td class=\"{'ok' if tunings[s.name].matched else 'bad'}\">"
                   f"{'matched' if tunings[s.name].matched else 'not matched'}</td>"
                   f"<td class=\"text\">{esc(tunings[s.name].describe())}</td></tr>" for s in studies)
    return ("<table><tr><th>study</th><th>PID plant</th><th>paper's rule</th><th class=\"text\">tuning record</th>"
            f"</tr>{rows}</table>")


def ablation_table(results):
    """Per ablation: what it changes, the run, and every verdict of the physical study it flips."""
    rows = []
    for r in results:
        overrides = ", ".join(f"{i}.{p} = {v}" for i, p, v in r.overrides) or "–"
        flipped = "; ".join(f"{cid}: {before} → {after}" for cid, before, after in (r.flipped or [])) or (
            "none" if r.status == "completed" else "–")
        cls = "ok" if r.status == "completed" else "bad"
        rows.append(f"<tr><th>{esc(r.ablation.name)}</th><td class=\"text\">{esc(r.ablation.title)}</td>"
                    f"<td>{esc(r.ablation.folder)}</td><td class=\"def\">{esc(overrides)}</td>"
                    f"<td class=\"{cls}\">{esc(r.status)}</td><td class=\"text\">{esc(flipped)}</td></tr>")
    return ("<table><tr><th>id</th><th class=\"text\">ablation (physical study)</th><th>run</th>"
            "<th class=\"text\">overrides</th><th>status</th><th class=\"text\">verdicts it flips</th></tr>"
            + "".join(rows) + "</table>")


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
        rows.append(f"<tr><td>{r['U']:g}</td><td>{deg(r['delta']):.4g}</td><td>{r['z_error']:.2%}</td>"
                    f"<td>{r['theta_error']:.2%}</td><td class=\"text\">{esc(eig)}</td></tr>")
    return ("<table><tr><th>U [m/s]</th><th>δ_tail [deg]</th><th>depth: max |nonlinear − linear| / max |nonlinear|"
            "</th><th>pitch: same</th><th class=\"text\">eigenvalues of A(U) [1/s]</th></tr>" + "".join(rows)
            + "</table>")

