"""Units: the one place where degrees meet radians.

Everything inside the model cores and at every FMU interface is SI (rad, rad/s,
m, m/s, N, N*m). Degrees appear only where the paper states a number in degrees
(the lift law, the LQR weights, the PID gains, the servo data); those numbers
are converted here, once, with :data:`DEG`.

``UNIT_DEFINITIONS`` describes every unit an FMU of this project may declare,
as FMI 2.0 ``BaseUnit`` exponents plus optional display units.
"""

import math

#: One degree in radians.
DEG = math.pi / 180.0
#: One radian in degrees.
RAD_TO_DEG = 180.0 / math.pi


def deg_to_rad(angle_deg):
    """Convert an angle (or an angular rate) from degrees to radians."""
    return angle_deg * DEG


def rad_to_deg(angle_rad):
    """Convert an angle (or an angular rate) from radians to degrees."""
    return angle_rad * RAD_TO_DEG


# name -> (BaseUnit exponents, [(display unit name, factor, offset)])
# FMI 2.0: value_in_display_unit = factor * value_in_unit + offset.
UNIT_DEFINITIONS = {
    "s": ({"s": 1}, []),
    "Hz": ({"s": -1}, []),
    "m": ({"m": 1}, [("cm", 100.0, 0.0)]),
    "m/s": ({"m": 1, "s": -1}, []),
    "m/s2": ({"m": 1, "s": -2}, []),
    "m2": ({"m": 2}, []),
    "kg": ({"kg": 1}, []),
    "kg.m2": ({"kg": 1, "m": 2}, []),
    "kg/m3": ({"kg": 1, "m": -3}, []),
    "N": ({"kg": 1, "m": 1, "s": -2}, []),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, []),
    "N.s/m": ({"kg": 1, "s": -1}, []),
    "N.s2/m2": ({"kg": 1, "m": -1}, []),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, []),
    "N.m.s2/rad2": ({"kg": 1, "m": 2, "rad": -2}, []),
    "rad": ({"rad": 1}, [("deg", RAD_TO_DEG, 0.0)]),
    "rad/s": ({"rad": 1, "s": -1}, [("deg/s", RAD_TO_DEG, 0.0)]),
    "rad/s2": ({"rad": 1, "s": -2}, [("deg/s2", RAD_TO_DEG, 0.0)]),
    "%": ({"factor": 0.01}, []),
    "%/rad": ({"factor": 0.01, "rad": -1}, [("%/deg", DEG, 0.0)]),
    "rad/(s.%)": ({"factor": 100.0, "rad": 1, "s": -1}, [("deg/(s.%)", RAD_TO_DEG, 0.0)]),
    "1": ({}, []),
}

#: Display unit used for each unit that has one (angles in degrees).
DEFAULT_DISPLAY_UNIT = {"rad": "deg", "rad/s": "deg/s", "rad/s2": "deg/s2", "%/rad": "%/deg",
                        "rad/(s.%)": "deg/(s.%)"}
