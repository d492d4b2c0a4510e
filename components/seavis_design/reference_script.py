"""The reference's own controllers as its simulation scripts ran them (build time).

The paper prints one LQR weight pair and no PID gains; the reference's
simulation scripts hold a table per speed bin for both (shared/reference/README.md,
"Controllers" and "Gain-scheduling test"; the scripts of the reference
repository frederikt0ft/ROTV-modeling-and-control, ``simulations/``). The
numbers below are those tables at the 50 Hz control rate; the code is ours.

Speed bins
    Ten bins centred on 0.5, 1.0, …, 5.0 m/s: U in [0, 0.75) is the 0.5 m/s
    bin, [0.75, 1.25) the 1.0 m/s bin, …, [4.75, ∞) the 5.0 m/s bin. Gains are
    piecewise constant over the bins, not interpolated.

LQR
    Per bin a weight pair (Q, R) in the paper's degree units, and
    K = control.lqr(A(U_d), B(U_d), Q, R) on the reference's rows **as written**
    at one design speed U_d for every bin (the scripts build the list of K
    before the speed varies): U_d = 5 m/s in the final script's 5 m/s runs,
    2 m/s in the gain-scheduling script. The two scripts have different Q and R
    tables; both are tabulated (``"final_script"``, ``"gain_scheduling_script"``).

PID
    Per bin P, I, D on the errors [altitude (m), roll (deg), pitch (deg)] (the
    same tables in both scripts), mapped to flap angles [deg] by the allocation
    T of the final script; see :mod:`seavis_core.reference_pid` for the
    discrete integral and derivative.
"""

import control
import numpy as np

from seavis_core.reference_pid import TABLE_FORMAT as PID_TABLE_FORMAT
from seavis_core.reference_plant import reference_matrices

#: The bins' centre speeds [m/s] and the edges between them [m/s].
BIN_SPEEDS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
BIN_EDGES = (0.75, 1.25, 1.75, 2.25, 2.75, 3.25, 3.75, 4.25, 4.75)

#: The final script's 50 Hz LQR weights per bin: (diag Q, diag R), state [h, ḣ, φ, φ̇, ϑ, ϑ̇], inputs [port, stbd, tail].
FINAL_SCRIPT_WEIGHTS = (
    ((250, 50, 5, 1, 60, 30), (0.7, 0.7, 3.2)),
    ((240, 50, 10, 2, 60, 30), (0.7, 0.7, 3.2)),
    ((350, 50, 50, 10, 60, 30), (0.7, 0.7, 3.2)),
    ((350, 50, 30, 10, 60, 5), (0.7 * 3, 0.7 * 3, 3.2 * 3)),
    ((280, 50, 30, 10, 60, 30), (1.2 * 2, 1.2 * 2, 3.2 * 2)),
    ((250, 70, 20, 10, 60, 30), (1.2 * 2.7, 1.2 * 2.7, 3.2 * 2.7)),
    ((250, 50, 20, 10, 30, 15), (1.2, 1.2, 7.2)),
    ((250, 50, 20, 10, 30, 15), (0.7 * 4, 0.7 * 4, 3.2 * 4)),
    ((240, 40, 20, 10, 30, 20), (1.3 * 4.4, 1.3 * 4.4, 3.2 * 4.4)),
    ((500, 30, 20, 10, 50, 30), (1.1 * 10, 1.1 * 10, 1.9 * 10)),
)
#: The gain-scheduling script's 50 Hz LQR weights per bin.
GAIN_SCHEDULING_SCRIPT_WEIGHTS = (
    ((550, 50, 5, 1, 100, 30), (0.7, 0.7, 3.2)),
    ((450, 50, 10, 2, 100, 10), (0.7, 0.7, 3.2)),
    ((450, 50, 50, 10, 60, 10), (0.7, 0.7, 3.2)),
    ((450, 50, 30, 10, 80, 10), (0.7 * 3, 0.7 * 3, 3.2 * 3)),
    ((360, 50, 30, 10, 80, 10), (1.2 * 2, 1.2 * 2, 3.2 * 2)),
    ((380, 70, 20, 10, 80, 10), (1.2 * 2.9, 1.2 * 2.9, 3.2 * 2.9)),
    ((400, 50, 5, 5, 80, 10), (1.2 * 3.2, 1.2 * 3.2, 3.2 * 3.2)),
    ((440, 50, 12, 3, 20, 6), (1.2 * 3.6, 1.2 * 3.6, 3.2 * 3.6)),
    ((460, 50, 3, 1, 20, 15), (0.7 * 6, 0.7 * 6, 3.2 * 6)),
    ((500, 30, 20, 10, 20, 30), (1.1 * 10, 1.1 * 10, 1.9 * 10)),
)
#: Each LQR table: its weights and the one speed its K are all designed at [m/s].
SCRIPT_LQR_DESIGNS = {
    "final_script": (FINAL_SCRIPT_WEIGHTS, 5.0),
    "gain_scheduling_script": (GAIN_SCHEDULING_SCRIPT_WEIGHTS, 2.0),
}

#: The scripts' 50 Hz PID gains per bin on [altitude (m), roll (deg), pitch (deg)]: (P, I, D).
PID_GAINS = (
    ((40, 5, 100), (0, 0, 0), (4.4, 0.2, 0.6)),
    ((40, 5, 100), (0, 0, 0), (4.4, 0.2, 0.6)),
    ((40, 5, 100), (0, 0, 0), (4.4, 0.2, 0.6)),
    ((80, 5, 100), (4, 0, 0), (14.8, 0.2, 0.6)),
    ((40, 5, 100), (0, 0, 0), (4.4, 0.2, 0.4)),
    ((30, 3, 115), (0, 0, 0), (0.8, 0.14, 0.3)),
    ((25, 3, 80), (0, 0, 0), (0.4, 0.12, 1.4)),
    ((22, 1, 90), (0, 0, 0), (0.4, 0.08, 1.7)),
    ((25, 1, 90), (0, 0, 0), (0.4, 0.08, 1.5)),
    ((39, 1.6, 94), (3.1, 0, 0), (10.9, 0.125, 0.6)),
)
#: The final script's allocation: flap angles [deg] = T · [heave, roll, pitch] "forces".
PID_ALLOCATION = ((-0.10, -0.357, -0.195),
                  (-0.10, 0.357, -0.195),
                  (-0.014, 0.0, 0.165))
#: The scripts' control period [s]: the derivative divides by it and the integral multiplies by it.
CONTROL_PERIOD = 0.02
#: The scripts' flap clamp [deg].
FLAP_LIMIT_DEG = 20.0


def script_lqr_gains(weights, design_speed):
    """K per bin (3×6 each, deg per state unit) on the reference's rows as written at ``design_speed`` [m/s].

    Parameters
    ----------
    weights : sequence of (Q diagonal, R diagonal)
        One pair per bin of :data:`BIN_SPEEDS`.
    design_speed : float
        The one speed every K is designed at [m/s].

    Returns
    -------
    list of numpy.ndarray
    """
    A, B = (np.array(m) for m in reference_matrices(design_speed))
    return [np.asarray(control.lqr(A, B, np.diag(Q), np.diag(R))[0]) for Q, R in weights]


def script_lqr_tables():
    """The two scripts' LQR tables, JSON-ready: per table its design speed, weights and K per bin."""
    tables = {}
    for name, (weights, design_speed) in SCRIPT_LQR_DESIGNS.items():
        tables[name] = {
            "design_speed": design_speed,
            "Q_deg": [list(map(float, Q)) for Q, _ in weights],
            "R_deg": [list(map(float, R)) for _, R in weights],
            "K": [K.tolist() for K in script_lqr_gains(weights, design_speed)],
        }
    return {"bin_speeds": list(BIN_SPEEDS), "bin_edges": list(BIN_EDGES), "tables": tables,
            "description": "the reference's scripts: Q and R per speed bin, every K = control.lqr(A(U_d), B(U_d), "
                           "Q, R) on the rows as written at the script's design speed U_d, piecewise constant "
                           "over the bins (seavis_design.reference_script)"}


def reference_pid_table():
    """The scripts' PID as a JSON-ready dict (format :data:`seavis_core.reference_pid.TABLE_FORMAT`)."""
    return {
        "format": PID_TABLE_FORMAT,
        "description": "the reference's own PID as its scripts ran it: per-bin P, I, D on the errors [altitude "
                       "(m), roll (deg), pitch (deg)], allocation T to flap angles (deg), integral once per "
                       "control period (reset on a sign change), derivative of the error over one control "
                       "period (seavis_design.reference_script)",
        "units": {"errors": ["m", "deg", "deg"], "flaps": "deg", "speeds": "m/s", "control_period": "s"},
        "bin_speeds": list(BIN_SPEEDS),
        "bin_edges": list(BIN_EDGES),
        "P": [list(map(float, P)) for P, _, _ in PID_GAINS],
        "I": [list(map(float, I)) for _, I, _ in PID_GAINS],
        "D": [list(map(float, D)) for _, _, D in PID_GAINS],
        "T": [list(row) for row in PID_ALLOCATION],
        "control_period": CONTROL_PERIOD,
        "flap_limit_deg": FLAP_LIMIT_DEG,
    }
