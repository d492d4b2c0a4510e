"""Ablations: which design choice of the physical study a claim's verdict hangs on.

An :class:`Ablation` is one physical-study run with parameter overrides (a design feature
switched off), run by the same child-process mechanism as every run
(:func:`~.experiments.run_experiments`). Its results replace the run of the same role in the
physical study, the claims are evaluated again, and :func:`flips` lists every verdict that
changes: the report's table of which verdict each ablation flips. Each ablation runs only the
nominal course (the window the claims on its role measure), to keep the command fast.

The overrides name parameters of the controller FMUs (docs/CONTROLLERS.md says what each one
switches off): the LQR's ``seabed_feedforward`` and ``flap_angle_feedback``, the PID's
``demand_limit`` and ``altitude_scale``. The uncapped altitude scale is not a number of ours: it
is the one the physical PID's tuning record found with the scale's upper bound removed
(``"uncapped"``), and that tuning's own match decides the PID-against-LQR claims of that ablation.
"""

from dataclasses import dataclass, replace

from ..icd import CONTROLLER
from .claims import FAILS, HOLDS, NOT_COMPARABLE
from .registry import CLAIMS, QUALITATIVE, evaluate
from .studies import PHYSICAL, study_runs
from .tuning import Tuning

#: An override value taken from the physical PID's tuning record: the uncapped altitude scale.
UNCAPPED_SCALE = "tuning:uncapped.scale"


@dataclass(frozen=True)
class Ablation:
    """One design feature of the physical study switched off.

    Attributes
    ----------
    name : str
        Short id ("A1") and, as ``ablation_<slug>``, the results folder.
    slug : str
        Folder-name part.
    title : str
        What is changed, for the report.
    role : str
        The physical study's run it replaces ("ledges", "ledges_pid").
    overrides : tuple of (str, str, object)
        ``(instance, parameter, value)``; a value :data:`UNCAPPED_SCALE` is read from the tuning record.
    """

    name: str
    slug: str
    title: str
    role: str
    overrides: tuple

    @property
    def folder(self):
        """The results folder's name."""
        return f"ablation_{self.slug}"


ABLATIONS = (
    Ablation("A1", "lqr_no_seabed_feedforward", "LQR without its seabed-rate feedforward", "ledges",
             ((CONTROLLER, "seabed_feedforward", False),)),
    Ablation("A2", "lqr_no_flap_angle_feedback", "LQR without its flap-angle feedback", "ledges",
             ((CONTROLLER, "flap_angle_feedback", False),)),
    Ablation("A3", "pid_no_demand_limit", "PID without its demand limit", "ledges_pid",
             ((CONTROLLER, "demand_limit", False),)),
    Ablation("A4", "pid_altitude_scale_uncapped", "PID with its altitude scale uncapped (the tuning's own "
             "result without the scale's upper bound)", "ledges_pid",
             ((CONTROLLER, "altitude_scale", UNCAPPED_SCALE),)),
)


def uncapped(tuning):
    """The ``"uncapped"`` part of the physical PID's tuning record, or None."""
    value = tuning.record.get("uncapped") if tuning is not None else None
    return value if isinstance(value, dict) and "scale" in value else None


def resolve(ablation, tuning):
    """``(overrides, why)``: the ablation's overrides with record values filled in; ``why`` says what is missing."""
    resolved = []
    for instance, parameter, value in ablation.overrides:
        if value == UNCAPPED_SCALE:
            found = uncapped(tuning)
            if found is None:
                return None, "the physical PID's tuning record has no 'uncapped' tuning"
            value = float(found["scale"])
        resolved.append((instance, parameter, value))
    return tuple(resolved), ""


def ablation_experiments(tuning, ablations=ABLATIONS):
    """``(experiments, skipped)``: one :class:`~.experiments.Experiment` per ablation that can run, and ``{name: why}`` of the rest.

    Parameters
    ----------
    tuning : Tuning
        The physical PID's tuning record (for :data:`UNCAPPED_SCALE`).
    ablations : sequence of Ablation
    """
    by_role = {e.role_name: e for e in PHYSICAL.experiments}
    experiments, skipped = [], {}
    for ablation in ablations:
        overrides, why = resolve(ablation, tuning)
        if overrides is None:
            skipped[ablation.name] = why
            continue
        base = by_role[ablation.role]
        experiments.append(replace(base, name=ablation.folder, group="", system=base.system_name,
                                   overrides=overrides, report=False))
    return experiments, skipped


def ablation_tuning(ablation, tuning):
    """The tuning record that applies to the ablated run: the uncapped tuning for :data:`UNCAPPED_SCALE`."""
    if any(value == UNCAPPED_SCALE for _, _, value in ablation.overrides) and uncapped(tuning) is not None:
        found = uncapped(tuning)
        record = {"matched": found.get("matched") is True, "pid_settling_time_s": found.get("pid_settling_time_s"),
                  "lqr_settling_time_s": tuning.lqr_settling_time, "tolerance": tuning.value("tolerance")}
        return Tuning(tuning.plant, f"{tuning.source} (uncapped)", record)
    return tuning


@dataclass
class AblationResult:
    """What one ablation did to the physical study's verdicts.

    Attributes
    ----------
    ablation : Ablation
    status : str
        The ablated run's status ("completed", "failed", "missing", "not run: …").
    overrides : tuple
        The overrides as run.
    flipped : list of (str, str, str)
        ``(claim id, verdict before, verdict after)`` of every claim whose verdict changed.
    """

    ablation: Ablation
    status: str
    overrides: tuple = ()
    flipped: list = None


def run_status(run, record):
    """The run's status, with the child's exit status and last error line when it did not complete."""
    if record and record.get("exit"):
        last = (record.get("stderr") or "").strip().splitlines()[-1:] or [""]
        return f"{run.status} (exit {record['exit']}: {last[0][:300]})"
    return run.status


def flips(runs, baseline, tuning, ablations=ABLATIONS, skipped=None, records=None):
    """Evaluate the physical study's claims with each ablated run in place of its role.

    Parameters
    ----------
    runs : dict
        ``{name: Run}`` of every run, the ablations' (under :attr:`Ablation.folder`) included.
    baseline : list of ClaimResult
        The physical study's claims and qualitative results without ablation.
    tuning : Tuning
        The physical PID's tuning record.
    ablations : sequence of Ablation
    skipped : dict, optional
        ``{ablation name: why}`` of ablations that were not run.
    records : list of dict, optional
        The child processes' records (for a failed run's exit status and error).

    Returns
    -------
    list of AblationResult
    """
    skipped = skipped or {}
    records = {r["name"]: r for r in (records or [])}
    before = {r.id: r.verdict for r in baseline}
    results = []
    for ablation in ablations:
        overrides, _ = resolve(ablation, tuning)
        if ablation.name in skipped or ablation.folder not in runs:
            results.append(AblationResult(ablation, f"not run: {skipped.get(ablation.name, 'no results')}", (), []))
            continue
        run = runs[ablation.folder]
        physical = study_runs(runs, PHYSICAL)
        physical[ablation.role] = run
        after = evaluate(physical, CLAIMS + QUALITATIVE, ablation_tuning(ablation, tuning))
        flipped = [(r.id, before[r.id], r.verdict) for r in after
                   if r.verdict != before.get(r.id) and run.status == "completed"]
        results.append(AblationResult(ablation, run_status(run, records.get(ablation.folder)), overrides or (),
                                      flipped))
    return results


def changed_by(results, claim_id):
    """``[(Ablation, verdict after)]``: the ablations under which ``claim_id`` changes to a comparable verdict."""
    return [(r.ablation, after) for r in results for (cid, _, after) in (r.flipped or [])
            if cid == claim_id and after != NOT_COMPARABLE]


def cause(result, others, ablation_results=()):
    """The "why / cause" text of one study's :class:`ClaimResult`.

    Parameters
    ----------
    result : ClaimResult
        The claim on this study.
    others : dict
        ``{study title: ClaimResult}`` of the same claim on the other studies.
    ablation_results : sequence of AblationResult
        For the physical study: the ablations, each of which may flip the verdict.

    Returns
    -------
    str
        The measurement's reason; for a claim that does not hold, also the plant on which it holds
        and the ablations that change the verdict.
    """
    parts = [result.reason] if result.reason else []
    if result.verdict == FAILS:
        parts += [f"holds on the {title.lower()} plant" for title, other in others.items() if other.verdict == HOLDS]
        parts += [f"{after} with {ablation.name} ({ablation.title})"
                  for ablation, after in changed_by(ablation_results, result.id)]
    return "; ".join(parts)
