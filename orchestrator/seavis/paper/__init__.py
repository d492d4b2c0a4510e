"""The paper's Sec. V experiments, its claims and one report (``python -m orchestrator paper``).

Two studies (:data:`STUDIES`): the paper's simulation *as published* (the reference
implementation's linear model as its script simulated it, with the reference's own LQR and
PID) and the *physical* one (the nonlinear ROTV with the servo-aware designs), eight runs each,
plus the physical LQR matched to the PID (:mod:`.matched`) and the ablations
(:data:`ABLATIONS`) of the physical study. Every run goes through the normal run path
(``python -m orchestrator run <ssp_dir>/<system>.ssp``, its own process) into
``<out>/<name>/``; the linearisation check runs as ``python -m seavis_design.linearisation_check``;
then ``<out>/index.html`` holds, for every quantitative claim of Sec. V (:data:`CLAIMS`) and every
qualitative argument (:data:`QUALITATIVE`), the measurement, verdict and cause on each plant, the
table of which verdict each ablation flips, the actuation of every run, the paper's figures per
study, the linearisation check and every difference from the paper.

Nothing here depends on how the controllers work inside: only on the ICD columns of
``results.csv`` and the parameters in ``run.json``.

Modules
-------
experiments
    A run as data (:class:`Experiment`, the figure groups :data:`GROUPS`) and running them.
studies
    The two studies and their runs (:data:`STUDIES`, :data:`EXPERIMENTS`).
ablations
    The physical study's ablations and the verdicts they flip.
tuning
    The PID's tuning record, read from the PID FMU that ran, or measured on a study's flat-step runs.
matched
    The physical LQR matched to the PID's settling time (this project's addition): its runs and claims.
reference_logs
    The reference's logged runs read at run time and measured beside ours.
answer
    The paper's question answered pair by pair, and every PID-against-LQR claim per pair.
disturbance
    The σ of the heave-acceleration disturbance a run met.
processes
    Child processes with a chosen ``PYTHONPATH`` (runs and the linearisation check).
runs
    Results read back (:class:`Run`, :func:`load_runs`).
course
    Windows on the ledges course (steady flats, ledge, slope, disturbed stretch).
measures
    Peaks, overshoot, actuation, flap-rate spectra, reference-step responses.
claims
    The claim framework: :class:`Claim`, :class:`ClaimResult`, verdicts, value formatting.
claims_nominal, claims_disturbed, claims_gain_schedule, qualitative
    The claims of Sec. V-B, V-C, V-D and the qualitative results; :mod:`.registry` collects them.
linearisation
    Running the linearisation check and reading its JSON.
figures, tables, page
    The figures; the tables; the page and the differences template ``differences.html``.
reproduction
    :func:`reproduce`, what the command runs.
"""

from .claims import (APPROX_TOLERANCE, FAILS, HOLDS, MEASUREMENT_ERROR, NOT_COMPARABLE, Claim, ClaimResult,
                     angle, length, seconds)
from .course import CONTROL_START, STEADY_AFTER, Course, NotComparable, course_segments
from .ablations import ABLATIONS, Ablation
from .experiments import GROUP_TITLES, GROUPS, Experiment, Group, run_experiments
from .studies import EXPERIMENTS, PHYSICAL, PUBLISHED, STUDIES, Study, study_runs
from .tuning import NOT_MATCHED, Tuning, read_tuning
from .linearisation import LINEARISATION_FILE, load_linearisation, run_linearisation
from .measures import (EXCITATION_RATIO, HIGH_FREQUENCY, SETTLING_FRACTION, flap_signals, is_decreasing, overshoot,
                       reference_steps, rms, settling_time, spectral_measures, step_responses, total_variation)
from .page import PaperReport, write_index
from .registry import CLAIMS, QUALITATIVE, evaluate
from .reproduction import reproduce
from .runs import Run, load_runs
from ..icd import FLAPS

__all__ = [
    "ABLATIONS", "Ablation", "NOT_MATCHED", "PHYSICAL", "PUBLISHED", "STUDIES", "Study", "Tuning", "read_tuning",
    "study_runs", "APPROX_TOLERANCE", "CLAIMS", "CONTROL_START", "EXCITATION_RATIO", "EXPERIMENTS", "FAILS", "FLAPS",
    "GROUPS", "GROUP_TITLES", "HIGH_FREQUENCY", "HOLDS", "LINEARISATION_FILE", "MEASUREMENT_ERROR",
    "NOT_COMPARABLE", "QUALITATIVE", "SETTLING_FRACTION", "STEADY_AFTER", "Claim", "ClaimResult", "Course",
    "Experiment", "Group", "NotComparable", "PaperReport", "Run", "angle", "course_segments", "evaluate",
    "flap_signals", "is_decreasing", "length", "load_linearisation", "load_runs", "overshoot", "reference_steps",
    "reproduce", "rms", "run_experiments", "run_linearisation", "seconds", "settling_time", "spectral_measures",
    "step_responses", "total_variation", "write_index",
]
