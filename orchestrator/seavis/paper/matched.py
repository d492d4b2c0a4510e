"""The physical study's second pair: the LQR matched to the PID's settling time (this project's addition).

The paper matched its PID to the LQR's depth settling time. On the physical plant the PID tuned
by that rule cannot reach it (its record says ``matched: false``), so the PID-against-LQR claims
of that pair are "not comparable". The other way round works: the cascaded LQR's control weight
R scaled by one factor until its flat-terrain settling time equals the PID's
(``controller.control_weight = "matched_to_pid"``, designed at build time by
``seavis_design.lqr_matching``). The runs here are the physical study's LQR runs with that
override; the claims that compare PID and LQR are evaluated again with them in the LQR's place,
and the pair's record is measured on its flat-step runs as the published study's is.
"""

from .experiments import Experiment
from .registry import CLAIMS, QUALITATIVE, evaluate
from .studies import PHYSICAL, ROLES, study_runs
from .tuning import measured_tuning

#: The LQR's parameter and value that select the matched design.
MATCHED_OVERRIDE = ("controller", "control_weight", "matched_to_pid")
#: The physical study's LQR roles rerun with the matched LQR.
MATCHED_ROLES = ("ledges", "ledges_disturbed", "flat_step")
#: How the page names the pair.
MATCHED_TITLE = "Physical, the LQR's R scaled to the PID's settling time"


def matched_experiments():
    """The matched LQR's runs: each physical LQR role's system with :data:`MATCHED_OVERRIDE`, in ``matched_<role>``."""
    by_role = {role: (group, controller, stop, figure) for role, group, controller, stop, figure in ROLES}
    return [Experiment(f"matched_{role}", by_role[role][0], "LQR", by_role[role][2], by_role[role][3], role=role,
                       system=PHYSICAL.system(role), overrides=(MATCHED_OVERRIDE,), report=False)
            for role in MATCHED_ROLES]


def matched_roles(runs):
    """``{role: Run}`` of the physical study with the matched LQR's runs in its LQR roles (those that ran)."""
    roles = study_runs(runs, PHYSICAL)
    for experiment in matched_experiments():
        if experiment.name in runs:
            roles[experiment.role_name] = runs[experiment.name]
    return roles


def evaluate_matched(runs):
    """``(claims, qualitative, tuning)`` of the PID-against-LQR claims on the matched pair.

    Only the claims that compare the two controllers (``needs_match``) are evaluated: the others
    are properties of one controller and are the physical study's.
    """
    roles = matched_roles(runs)
    systems = {"flat_step": f"{PHYSICAL.system('flat_step')} with {MATCHED_OVERRIDE[0]}.{MATCHED_OVERRIDE[1]} = "
                            f"{MATCHED_OVERRIDE[2]}",
               "flat_step_pid": PHYSICAL.system("flat_step_pid")}
    tuning = measured_tuning(roles, MATCHED_TITLE, systems)
    compared = lambda registry: [c for c in registry if c.needs_match]  # noqa: E731
    return evaluate(roles, compared(CLAIMS), tuning), evaluate(roles, compared(QUALITATIVE), tuning), tuning
