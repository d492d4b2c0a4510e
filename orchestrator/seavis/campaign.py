"""SeaVis campaign presets: the metric columns of one case, their titles, and what the report leads with.

A completed case's columns are the overall metrics of :mod:`.metrics` (SI:
m, rad) and, per terrain segment, the peak altitude error
``segment.<name>.max_abs_altitude_error_m``. The campaign report shows the
peak altitude error and the flaps' total variation as distributions, and the
segments in a section of their own, altitude errors in cm and angles in
degrees.
"""

import math

from ..report.display import DISPLAY_ANGLE_UNIT, to_display_angle
from .icd import ALTITUDE_REF, DEPTH, FLAPS, PITCH, ROLL, SEABED_DEPTH, X
from .metrics import compute_metrics

#: The columns the metrics read; a run without them gets no SeaVis columns.
SEAVIS_COLUMNS = (ALTITUDE_REF, SEABED_DEPTH, DEPTH, X, ROLL, PITCH)
#: Namespace of the derived replicate seeds (:mod:`orchestrator.campaign.seeds`); every campaign's seeds depend on it.
SEED_NAMESPACE = "seavis-campaign"
#: Prefix of the per-segment columns.
SEGMENT_PREFIX = "segment."
#: The report's section of per-segment columns.
SEGMENTS_HEADING = "Peak altitude error per terrain segment"


def flatten_metrics(metrics):
    """``compute_metrics`` output → one flat ``{column: float}`` (overall + per-segment max altitude error [m])."""
    flat = {key: value for key, value in metrics["overall"].items() if key != "samples"}
    for segment in metrics.get("segments", []):
        slug = segment["name"].replace(" ", "_")
        flat[f"{SEGMENT_PREFIX}{slug}.max_abs_altitude_error_m"] = segment.get("max_abs_altitude_error_m", math.nan)
    return flat


def case_metrics(series, settle_time):
    """The metric columns of one completed run (``{}`` when its results lack :data:`SEAVIS_COLUMNS`).

    Parameters
    ----------
    series : dict of ndarray
        ``time`` [s] and one column per ``instance.connector`` (SI).
    settle_time : float
        Rows before this time [s] are left out (:func:`.metrics.compute_metrics`).
    """
    if all(name in series for name in SEAVIS_COLUMNS):
        return flatten_metrics(compute_metrics(series, settle_time=settle_time))
    return {}


def _unchanged(value):
    return value


def _to_cm(value_m):
    return value_m * 100.0


def column_title(column):
    """``(title, convert)`` for display: altitude errors in cm, angles in degrees, others unchanged."""
    if column == "max_abs_altitude_error_m":
        return "peak |altitude error| [cm]", _to_cm
    if column == "rms_altitude_error_m":
        return "RMS altitude error [cm]", _to_cm
    if column.startswith(SEGMENT_PREFIX) and column.endswith("_m"):
        return f"{column.split('.')[1].replace('_', ' ')}: peak |e| [cm]", _to_cm
    for flap in FLAPS:
        if column == f"total_variation_delta_{flap}_rad":
            return f"total variation δ {flap} [{DISPLAY_ANGLE_UNIT}]", to_display_angle
        if column == f"max_abs_delta_{flap}_rad":
            return f"max |δ {flap}| [{DISPLAY_ANGLE_UNIT}]", to_display_angle
        if column == f"rms_delta_{flap}_rad":
            return f"RMS δ {flap} [{DISPLAY_ANGLE_UNIT}]", to_display_angle
    if column == "max_abs_roll_rad":
        return f"max |roll φ| [{DISPLAY_ANGLE_UNIT}]", to_display_angle
    if column == "max_abs_pitch_rad":
        return f"max |pitch θ| [{DISPLAY_ANGLE_UNIT}]", to_display_angle
    return column, _unchanged


def headline_columns(columns):
    """Peak altitude error and the flaps' total variation, those of ``columns`` present; else the first four."""
    wanted = ["max_abs_altitude_error_m"] + [f"total_variation_delta_{flap}_rad" for flap in FLAPS]
    present = [c for c in wanted if c in columns]
    return present or list(columns)[:4]


def column_sections(columns):
    """The per-segment columns of ``columns`` as one report section."""
    return [(SEGMENTS_HEADING, [c for c in columns if c.startswith(SEGMENT_PREFIX)])]
