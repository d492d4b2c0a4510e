"""The two studies the paper command runs: the paper's simulation as published, and the physical one.

"as published"
    The reference implementation's study as its final script simulated it: its own linear model
    (``ROTVReference.fmu``: the hand-written A(U), B(U), the roll and pitch rows read as its
    simulator read them, docs/MODEL.md §6), exact sensors, the reference's own LQR (the paper's
    weights, its scripts' per-bin K) and its own PID (its per-bin gains and allocation), and its
    sequential loop. Nothing is tuned: the PID's record is measured on the study's flat-step runs
    (:func:`~.tuning.measured_tuning`), and the PID-against-LQR claims get verdicts on this pair
    as it ran, with both settling times beside them. The systems are ``paper_<role>``.
"physical"
    The nonlinear ROTV (``ROTV.fmu``) with the servo-aware cascaded LQR and the PID tuned on it.
    The systems are the project's ``ledges``, ``ledges_pid``, ... .

Both run the same eight roles (nominal, disturbed and gain-scheduling course, and the flat-step
tuning experiment, LQR and PID); a claim names a role ("ledges_pid") and is measured once per
study on that study's run.
"""

from dataclasses import dataclass

from ..scenarios import (DISTURBED_STOP_TIME, FLAT_STEP_STOP_TIME, GAIN_SCHEDULE_STOP_TIME, PAPER_COURSE_STOP_TIME,
                         PAPER_PREFIX, REFERENCE_GAIN_SCHEDULE_STOP_TIME)
from .experiments import Experiment

#: ``(role, group, controller, stop time [s], the paper's figure)`` of the eight runs of a study (a study may
#: override a role's stop time: :attr:`Study.stop_times`).
ROLES = (
    ("ledges", "nominal", "LQR", PAPER_COURSE_STOP_TIME, "Fig. Benchmark (Sec. V-B)"),
    ("ledges_pid", "nominal", "PID", PAPER_COURSE_STOP_TIME, "Fig. Benchmark (Sec. V-B)"),
    ("ledges_disturbed", "disturbed", "LQR", DISTURBED_STOP_TIME, "Fig. test with noise (Sec. V-C)"),
    ("ledges_disturbed_pid", "disturbed", "PID", DISTURBED_STOP_TIME, "Fig. test with noise (Sec. V-C)"),
    ("gain_schedule", "gain_schedule", "LQR", GAIN_SCHEDULE_STOP_TIME, "Fig. gain scheduling (Sec. V-D)"),
    ("gain_schedule_pid", "gain_schedule", "PID", GAIN_SCHEDULE_STOP_TIME, "Fig. gain scheduling (Sec. V-D)"),
    ("flat_step", "tuning", "LQR", FLAT_STEP_STOP_TIME, "the tuning rule (Sec. V): depth settling on flat terrain"),
    ("flat_step_pid", "tuning", "PID", FLAT_STEP_STOP_TIME, "the tuning rule (Sec. V): depth settling on flat terrain"),
)
#: The role whose system carries the study's PID (its tuning record is read from that system's PID FMU).
PID_ROLE = "ledges_pid"


@dataclass(frozen=True)
class Study:
    """A plant with its controllers, run over the paper's six experiments.

    Attributes
    ----------
    name : str
        Key in ``claims.json`` ("published", "physical").
    title : str
        How the report names it.
    plant : str
        The PID FMU's ``plant`` parameter in this study's systems: whose tuning record applies.
    description : str
        One sentence: plant and controllers.
    prefix : str
        The study's system names are ``prefix + role``.
    tuned : bool
        Whether its PID was tuned by this project (its record is then read from the PID FMU);
        False: the record is measured on the study's flat-step runs, and the PID-against-LQR
        claims get verdicts on the pair as it is, with the settling times beside them.
    stop_times : tuple of (str, float)
        ``(role, stop time [s])`` where this study's run differs from :data:`ROLES` (its systems' own course).
    """

    name: str
    title: str
    plant: str
    description: str
    prefix: str = ""
    tuned: bool = True
    stop_times: tuple = ()

    @property
    def experiments(self):
        """The study's six :class:`Experiment` s, in :data:`ROLES` order."""
        # No per-run report.html: drawing it costs more than the run itself (about 5 s of a 7.5 s child on
        # this 2-core machine); the paper page draws its own figures, and `python -m orchestrator compare
        # <out>/<name>` draws a run's report from its results folder.
        stop_times = dict(self.stop_times)
        return tuple(Experiment(self.prefix + role, group, controller, stop_times.get(role, stop), figure, role=role,
                                report=False)
                     for role, group, controller, stop, figure in ROLES)

    def system(self, role):
        """The system name of ``role`` in this study."""
        return self.prefix + role

    @property
    def step_systems(self):
        """``{role: system name}`` of the study's flat-step tuning experiment."""
        return {role: self.system(role) for role in ("flat_step", "flat_step_pid")}


PUBLISHED = Study(
    "published", "As published", "reference",
    "the reference implementation's study as its final script simulated it: its linear model A(U), B(U) with the "
    "roll and pitch rows read as its simulator read them (ROTVReference.fmu, angular_rows 'as simulated'), exact "
    "sensors, its own LQR (the paper's weights, the script's per-bin K) and its own PID (per-bin gains, its "
    "allocation), its sequential loop; nothing tuned", prefix=PAPER_PREFIX, tuned=False,
    # Its gain-scheduling test as the reference ran it: 51 s (scenarios.REFERENCE_GAIN_SCHEDULE_*).
    stop_times=(("gain_schedule", REFERENCE_GAIN_SCHEDULE_STOP_TIME),
                ("gain_schedule_pid", REFERENCE_GAIN_SCHEDULE_STOP_TIME)))
PHYSICAL = Study(
    "physical", "Physical", "physical",
    "the nonlinear ROTV (ROTV.fmu), the servo-aware cascaded LQR, the PID tuned by the paper's rule on that plant")
STUDIES = (PUBLISHED, PHYSICAL)
#: Every study's runs.
EXPERIMENTS = tuple(e for study in STUDIES for e in study.experiments)


def study_of(experiment):
    """The :class:`Study` whose runs include ``experiment`` (by name), or None."""
    return next((s for s in STUDIES if experiment.name == s.system(experiment.role_name)), None)


def study_runs(runs, study):
    """``{role: Run}`` of ``study`` from ``runs`` (``{name: Run}``)."""
    return {e.role_name: runs[e.name] for e in study.experiments if e.name in runs}


def members(group, study):
    """The experiments of ``group`` (a :class:`~.experiments.Group` or its name) in ``study``."""
    name = getattr(group, "name", group)
    return [e for e in study.experiments if e.group == name]
