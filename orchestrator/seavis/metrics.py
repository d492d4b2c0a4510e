"""Metrics of a SeaVis run, overall and per terrain segment.

All values are SI (m, rad); the report converts angles to degrees for display.
The altitude error follows the ICD:

    e = environment.altitude_ref − (environment.seabed_depth − vehicle.z)

(positive: the vehicle is lower than wanted, i.e. too close to the seabed).

Actuation, as the paper means it (:func:`actuation`): for each flap, the
maximum |·| and the total variation Σ|Δ·| of the actual servo deflection
``servos.delta_*`` and of the controller's command ``controller.u_*``, and the
RMS of each deflection (the paper's "tail deflection" is the RMS of
``servos.delta_tail``).

Terrain segments are found from the recorded seabed under the vehicle, so
they work for any profile: stretches whose seabed slope stays under
:data:`FLAT_SLOPE` are flat; the others are "slope" or, steeper than
:data:`LEDGE_SLOPE_DEG` somewhere, "ledge", "up" where the seabed rises
(depth decreases) and "down" where it falls. Every row from the settle time
on is in exactly one segment's metrics (:func:`row_segments`): a segment's
rows run from its ``x_start`` to the next segment's ``x_start``.
"""

import math

import numpy as np

from .icd import FLAPS, command, deflection

#: Seabed slope [m/m] under which terrain counts as flat.
FLAT_SLOPE = 0.003
#: Steepest angle [deg] above which a feature is called a ledge rather than a slope.
LEDGE_SLOPE_DEG = 10.0
#: Features or flats shorter than this [m] are merged into their neighbour.
MIN_SEGMENT_LENGTH = 1.0


def altitude_error(series):
    """Altitude error [m] per the ICD, at every recorded row."""
    return series["environment.altitude_ref"] - (series["environment.seabed_depth"] - series["vehicle.z"])


def find_segments(x, seabed_depth):
    """Split the track into terrain segments.

    Parameters
    ----------
    x, seabed_depth : ndarray
        Along-track position and seabed depth under the vehicle [m] (the environment's seabed at ``x``,
        so rows at the same ``x`` have the same depth).

    Returns
    -------
    list of dict
        ``{"name", "kind", "x_start", "x_end", "steepest_deg"}`` in track order.
    """
    if len(x) < 3 or x[-1] - x[0] <= 0:
        return [{"name": "whole run", "kind": "flat", "x_start": float(x[0]) if len(x) else 0.0,
                 "x_end": float(x[-1]) if len(x) else 0.0, "steepest_deg": 0.0}]
    # Resample on a regular 0.1 m grid so the slope does not depend on speed or step.
    grid = np.arange(x[0], x[-1], 0.1)
    if len(grid) < 3:
        grid = np.array([x[0], x[-1]])
    order = np.argsort(x, kind="stable")
    depth = np.interp(grid, x[order], seabed_depth[order])
    slope = np.gradient(depth, grid) if len(grid) > 2 else np.zeros_like(grid)
    labels = slope_labels(slope)
    runs = _runs(labels)
    runs = _merge_short(runs, grid)
    segments = []
    counts = {}
    for label, start, stop in runs:
        steepest = float(np.degrees(np.arctan(np.max(np.abs(slope[start:stop + 1])))))
        if label == 0:
            kind = "flat"
        else:
            kind = f"{feature_shape(steepest)} {'up' if label < 0 else 'down'}"
        counts[kind] = counts.get(kind, 0) + 1
        segments.append({"kind": kind, "x_start": float(grid[start]), "x_end": float(grid[stop]),
                         "steepest_deg": round(steepest, 2)})
    seen = {}
    for segment in segments:
        kind = segment["kind"]
        seen[kind] = seen.get(kind, 0) + 1
        segment["name"] = f"{kind} {seen[kind]}" if counts[kind] > 1 else kind
    segments[-1]["x_end"] = float(x[-1])
    return segments


def slope_labels(slope):
    """0 where the seabed is flat (|slope| below :data:`FLAT_SLOPE`), else the slope's sign (+1 deeper ahead).

    Parameters
    ----------
    slope : ndarray
        Seabed gradient d(depth)/dx on the grid [m/m].

    Returns
    -------
    ndarray of int
    """
    return np.where(np.abs(slope) < FLAT_SLOPE, 0, np.sign(slope)).astype(int)


def feature_shape(steepest_deg):
    """``"ledge"`` for a feature whose steepest angle reaches :data:`LEDGE_SLOPE_DEG` [deg], else ``"slope"``."""
    return "ledge" if steepest_deg >= LEDGE_SLOPE_DEG else "slope"


def is_short(length):
    """Whether a stretch of ``length`` [m] is shorter than :data:`MIN_SEGMENT_LENGTH` (merged into a neighbour)."""
    return length < MIN_SEGMENT_LENGTH


def _runs(labels):
    runs = []
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            runs.append([int(labels[start]), start, i - 1])
            start = i
    return runs


def _merge_short(runs, grid):
    merged = True
    while merged and len(runs) > 1:
        merged = False
        lengths = [grid[stop] - grid[start] for _, start, stop in runs]
        shortest = int(np.argmin(lengths))
        if is_short(lengths[shortest]):
            label, start, stop = runs.pop(shortest)
            if shortest > 0:
                runs[shortest - 1][2] = stop
            else:
                runs[0][1] = start
            # Re-join neighbours that now carry the same label.
            joined = [runs[0]]
            for run in runs[1:]:
                if run[0] == joined[-1][0]:
                    joined[-1][2] = run[2]
                else:
                    joined.append(run)
            runs = joined
            merged = True
    return runs


def _window_metrics(series, mask, error):
    e = error[mask]
    result = {
        "samples": int(mask.sum()),
        "max_abs_altitude_error_m": _max_abs(e),
        "rms_altitude_error_m": _rms(e),
        "max_abs_roll_rad": _max_abs(series["vehicle.phi"][mask]),
        "max_abs_pitch_rad": _max_abs(series["vehicle.theta"][mask]),
    }
    # The commands stay out of the per-window metrics (and so out of the campaign's columns): the run's
    # actuation, commands included, is compute_metrics' "actuation".
    result.update(actuation(series, mask, commands=False))
    return result


def actuation(series, mask, commands=True):
    """Actuation of the three flaps in the rows ``mask``: actual deflections and commands.

    Parameters
    ----------
    series : dict of ndarray
        Result columns; a flap whose column is missing is left out.
    mask : ndarray of bool
        The rows to measure.
    commands : bool
        Include the commands' measures.

    Returns
    -------
    dict
        Per flap ``f`` with an actual deflection ``servos.delta_f``: ``max_abs_delta_f_rad``,
        ``rms_delta_f_rad``, ``total_variation_delta_f_rad`` [rad]; with a command ``controller.u_f``:
        ``max_abs_u_f_rad``, ``total_variation_u_f_rad`` [rad]. The command is recorded at the
        master's base step and held between controller steps, so its total variation is that of
        the controller's own samples.
    """
    result = {}
    for flap in FLAPS:
        delta = series.get(deflection(flap))
        if delta is not None:
            d = delta[mask]
            result[f"max_abs_delta_{flap}_rad"] = _max_abs(d)
            result[f"rms_delta_{flap}_rad"] = _rms(d)
            result[f"total_variation_delta_{flap}_rad"] = _total_variation(d)
        u = series.get(command(flap)) if commands else None
        if u is not None:
            c = u[mask]
            result[f"max_abs_u_{flap}_rad"] = _max_abs(c)
            result[f"total_variation_u_{flap}_rad"] = _total_variation(c)
    return result


def _total_variation(values):
    return float(np.sum(np.abs(np.diff(values)))) if len(values) > 1 else 0.0


def _max_abs(values):
    return float(np.max(np.abs(values))) if len(values) else math.nan


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else math.nan


def compute_metrics(series, settle_time=0.0):
    """Overall and per-segment metrics of one run.

    Parameters
    ----------
    series : dict of ndarray
        Result columns (``time``, ``instance.connector``).
    settle_time : float
        Rows before this time [s] (the start ramp) are left out of the metrics.

    Returns
    -------
    dict
        ``{"overall": {...}, "segments": [{"name", "kind", "x_start", "x_end", ...metrics}],
        "actuation": {...}}``; ``actuation`` is :func:`actuation` over the rows from ``settle_time`` on.
    """
    error = altitude_error(series)
    keep = series["time"] >= settle_time
    x = series["vehicle.x"]
    segments = find_segments(x[keep], series["environment.seabed_depth"][keep])
    result = {"overall": _window_metrics(series, keep, error), "segments": [], "actuation": actuation(series, keep)}
    segment_of_row = row_segments(x, segments)
    for i, segment in enumerate(segments):
        mask = keep & (segment_of_row == i)
        result["segments"].append({**segment, **_window_metrics(series, mask, error)})
    return result


def row_segments(x, segments):
    """The index in ``segments`` of the one segment each row belongs to.

    A row belongs to the last segment whose ``x_start`` is at or before its ``x``;
    rows before the first segment's start belong to the first. A segment's
    ``x_end`` is its last 0.1 m grid point and the next one starts a grid step
    later, so the rows in between belong to the segment before: bounding a
    segment by its own ``x_end`` left them in none.

    Parameters
    ----------
    x : ndarray
        Along-track position of each row [m].
    segments : list of dict
        :func:`find_segments` output, in track order.

    Returns
    -------
    ndarray of int
    """
    later_starts = np.array([segment["x_start"] for segment in segments[1:]], dtype=float)
    return np.searchsorted(later_starts, x, side="right")
