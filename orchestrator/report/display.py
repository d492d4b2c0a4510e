"""Display conversions for reports: the one place the master turns SI into the units people read.

Results, ``metrics.json`` and every interface stay SI (m, rad); only figures
and tables meant for people show degrees (and small lengths in cm).
"""

import math

DISPLAY_ANGLE_UNIT = "deg"
#: The unit small lengths (errors of a few cm) are shown in.
DISPLAY_SMALL_LENGTH_UNIT = "cm"
_RAD_TO_DEG = 180.0 / math.pi
_M_TO_CM = 100.0

#: Angle units shown in degrees: ``{SI unit: shown unit}``; every other unit is shown as it is.
DISPLAY_UNITS = {"rad": DISPLAY_ANGLE_UNIT, "rad/s": f"{DISPLAY_ANGLE_UNIT}/s", "rad/s2": f"{DISPLAY_ANGLE_UNIT}/s2",
                 "rad/s^2": f"{DISPLAY_ANGLE_UNIT}/s^2"}


def to_display_angle(value_rad):
    """Radians (scalar or array) to degrees, for display only."""
    return value_rad * _RAD_TO_DEG


def to_display_small_length(value_m):
    """Metres (scalar or array) to centimetres, for display only."""
    return value_m * _M_TO_CM


def display_unit(unit):
    """The unit a value in the SI ``unit`` is shown in (``unit`` itself when it is not converted)."""
    return DISPLAY_UNITS.get(unit, unit)


def to_display(values, unit):
    """``(values, shown unit)``: SI ``values`` (scalar or array) in ``unit`` converted as :data:`DISPLAY_UNITS` says.

    Parameters
    ----------
    values : float or ndarray
        In the SI ``unit``.
    unit : str
        The unit the FMU declares (``""`` for none).

    Returns
    -------
    (float or ndarray, str)
        Angles and angular rates in degrees; every other unit unchanged.
    """
    if unit in DISPLAY_UNITS:
        return to_display_angle(values), DISPLAY_UNITS[unit]
    return values, unit
