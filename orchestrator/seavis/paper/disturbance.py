"""The σ of the heave-acceleration disturbance a run met: from its parameters and from its draws.

The Environment FMU reads the paper's n = [0, 0, 2N, 15N, 5N, 0] in one of three ways
(``disturbance_reading``): "acceleration" (the draws are added to the accelerations,
``a_heave = disturbance_accel_gain_heave · N``), "final_script" (the same with the reference's
final script's gains, ``a_heave = 0.5 N``) or "force" (the draws are a heave
force ``F_heave = disturbance_gain_heave · N`` on the vehicle's heave inertia, mass plus added
mass). Stated σ: gain × ``disturbance_sigma`` (divided by the inertia in the force reading).
Measured σ: the standard deviation of the recorded disturbance over the disturbed stretch, one
realisation (held draws, so a handful of independent values).
"""

import math

import numpy as np

from ..icd import DISTURBANCE_ACCEL_HEAVE, DISTURBANCE_HEAVE, ENVIRONMENT, VEHICLE, X

#: The heave acceleration per unit draw of the "final_script" reading [m/s^2] (the Environment FMU's
#: FINAL_SCRIPT_ACCEL_GAINS: the reference's final script's 0.5 N m/s^2).
FINAL_SCRIPT_HEAVE_GAIN = 0.5
#: Environment FMUs without the parameter read n as forces.
DEFAULT_READING = "force"
#: ROTV.fmu's defaults [kg] of the mass and the heave added mass (shared/reference/README.md), for a run that
#: binds neither; ROTVReference.fmu's ``heave_inertia`` defaults to their sum.
DEFAULT_MASS, DEFAULT_ADDED_MASS_HEAVE = 29.3, 87.0


def heave_inertia(run):
    """The vehicle's heave inertia [kg]: ``heave_inertia``, or ``mass + added_mass_heave``, as bound or default."""
    bound = run.parameter(VEHICLE, "heave_inertia")
    if bound is not None:
        return float(bound)
    return (float(run.parameter(VEHICLE, "mass", DEFAULT_MASS))
            + float(run.parameter(VEHICLE, "added_mass_heave", DEFAULT_ADDED_MASS_HEAVE)))


def heave_sigma(run):
    """The heave-acceleration disturbance of ``run``.

    Returns
    -------
    dict or None
        None for an undisturbed run; else ``reading`` ("acceleration" or "force"), ``stated`` [m/s^2]
        (from the parameters), ``measured`` [m/s^2] (from the recorded draws in the disturbed stretch,
        nan without results or rows).
    """
    sigma = float(run.parameter(ENVIRONMENT, "disturbance_sigma", 0.0) or 0.0)
    if sigma <= 0.0:
        return None
    reading = run.parameter(ENVIRONMENT, "disturbance_reading", DEFAULT_READING)
    if reading == "acceleration":
        stated = float(run.parameter(ENVIRONMENT, "disturbance_accel_gain_heave", 2.0)) * sigma
        column, scale = DISTURBANCE_ACCEL_HEAVE, 1.0
    elif reading == "final_script":
        stated = FINAL_SCRIPT_HEAVE_GAIN * sigma
        column, scale = DISTURBANCE_ACCEL_HEAVE, 1.0
    else:
        inertia = heave_inertia(run)
        stated = float(run.parameter(ENVIRONMENT, "disturbance_gain_heave", 2.0)) * sigma / inertia
        column, scale = DISTURBANCE_HEAVE, 1.0 / inertia
    measured = math.nan
    if run.series is not None and column in run.series:
        lo, hi = run.disturbance_range()
        x = run.series[X]
        rows = (x >= lo) & (x <= hi)
        if rows.sum() > 1:
            measured = float(np.std(run.series[column][rows] * scale))
    return {"reading": reading, "stated": stated, "measured": measured}
