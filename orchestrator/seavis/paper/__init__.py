"""The paper's Sec. V experiments, its claims and one report (``python -m orchestrator paper``).

Every experiment of :data:`EXPERIMENTS` runs through the normal run path
(``python -m orchestrator run <ssp_dir>/<name>.ssp``, its own process) into ``<out>/<name>/``;
the linearisation check runs as ``python -m seavis_design.linearisation_check``; then
``<out>/index.html`` holds the paper's figures (LQR and PID overlaid), every quantitative claim
of Sec. V (:data:`CLAIMS`) and the qualitative arguments (:data:`QUALITATIVE`) beside what we
measured, with a verdict, the linearisation check, and every difference from the paper.

Nothing here depends on how the controllers work inside: only on the ICD columns of
``results.csv`` and the parameters in ``run.json``.

Modules
-------
experiments
    The runs as data (:data:`EXPERIMENTS`, the figure groups :data:`GROUPS`) and running them.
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
figures, page
    The figures; the page, its tables and the differences template ``differences.html``.
reproduction
    :func:`reproduce`, what the command runs.
"""

from .claims import (APPROX_TOLERANCE, FAILS, HOLDS, MEASUREMENT_ERROR, NOT_COMPARABLE, Claim, ClaimResult,
                     angle, length, seconds)
from .course import CONTROL_START, STEADY_AFTER, Course, NotComparable, course_segments
from .experiments import EXPERIMENTS, GROUP_TITLES, GROUPS, Experiment, Group, run_experiments
from .linearisation import LINEARISATION_FILE, load_linearisation, run_linearisation
from .measures import (EXCITATION_RATIO, HIGH_FREQUENCY, SETTLING_FRACTION, flap_signals, is_decreasing, overshoot,
                       reference_steps, rms, settling_time, spectral_measures, step_responses, total_variation)
from .page import PaperReport, write_index
from .registry import CLAIMS, QUALITATIVE, evaluate
from .reproduction import reproduce
from .runs import Run, load_runs
from ..icd import FLAPS

__all__ = [
    "APPROX_TOLERANCE", "CLAIMS", "CONTROL_START", "EXCITATION_RATIO", "EXPERIMENTS", "FAILS", "FLAPS",
    "GROUPS", "GROUP_TITLES", "HIGH_FREQUENCY", "HOLDS", "LINEARISATION_FILE", "MEASUREMENT_ERROR",
    "NOT_COMPARABLE", "QUALITATIVE", "SETTLING_FRACTION", "STEADY_AFTER", "Claim", "ClaimResult", "Course",
    "Experiment", "Group", "NotComparable", "PaperReport", "Run", "angle", "course_segments", "evaluate",
    "flap_signals", "is_decreasing", "length", "load_linearisation", "load_runs", "overshoot", "reference_steps",
    "reproduce", "rms", "run_experiments", "run_linearisation", "seconds", "settling_time", "spectral_measures",
    "step_responses", "total_variation", "write_index",
]
