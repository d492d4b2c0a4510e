"""Display conversions for reports: the one place the master turns SI into degrees.

Results, ``metrics.json`` and every interface stay SI (rad); only figures and
tables meant for people show degrees.
"""

import math

DISPLAY_ANGLE_UNIT = "deg"
_RAD_TO_DEG = 180.0 / math.pi


def to_display_angle(value_rad):
    """Radians (scalar or array) to degrees, for display only."""
    return value_rad * _RAD_TO_DEG
