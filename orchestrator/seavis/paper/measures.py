"""Measurements on result columns: peaks, overshoot, actuation, flap-rate spectra, reference-step responses.

Everything is SI (m, rad, s) on ``results.csv`` columns; a row mask selects the window.

overshoot
    In a window: after the largest |e|, the largest excursion of e of the opposite sign (the
    vehicle passing through the reference the other way); 0 if it never crosses.
reference steps
    Found from the jumps of ``environment.altitude_ref``. Step k's window runs to the next step
    (or the end). Depth settling: time after the step until |e| stays within
    :data:`SETTLING_FRACTION` of the step. Roll and pitch settling: until |phi| (|theta|) stays
    within that fraction of the window's peak; "not excited" when the peak is under
    :data:`EXCITATION_RATIO` times the RMS of the 2 s before the step (the sensor noise; with exact
    sensors, what is left of the previous step).
    Deflection: the largest |delta - delta(before the step)| of the three flaps.
"""

import math

import numpy as np

from ...report.display import to_display_angle
from ..icd import ALTITUDE_REF, FLAPS, PITCH, ROLL, TIME, TOW_SPEED, command, deflection
from ..metrics import altitude_error
from .course import CONTROL_START, NotComparable

#: Settling bands: depth within this fraction of the reference step; roll/pitch within this fraction of the peak.
SETTLING_FRACTION = 0.10
#: Roll/pitch after a reference step count as excited if their peak is this many times the pre-step RMS.
EXCITATION_RATIO = 3.0
#: Length [s] of the stretch before a reference step whose RMS is the noise level.
NOISE_WINDOW = 2.0
#: Flap-rate power above this frequency [Hz] counts as "high-frequency" flap activity.
HIGH_FREQUENCY = 1.0
#: A spectrum needs at least this many rows.
MIN_SPECTRUM_ROWS = 16


def max_abs(values, mask):
    """Largest |value| in the rows ``mask``."""
    return float(np.max(np.abs(values[mask])))


def overshoot(e, mask):
    """``(overshoot, peak)``: after the largest |e| in ``mask``, the largest excursion of e with the
    opposite sign (>= 0), and that largest e (signed)."""
    values = e[np.flatnonzero(mask)]
    peak = int(np.argmax(np.abs(values)))
    sign = math.copysign(1.0, values[peak])
    return max(0.0, float(np.max(-sign * values[peak:]))), float(values[peak])


def deg(value_rad):
    """An angle [rad] in display units (degrees), as a float."""
    return float(to_display_angle(value_rad))


def flap_signals(series, kind="actual"):
    """The three flap deflections [rad]: ``"actual"`` (servo output) or ``"commanded"`` (controller output)."""
    column = deflection if kind == "actual" else command
    return {flap: series[column(flap)] for flap in FLAPS if column(flap) in series}


def total_variation(values, mask):
    """Sum of |step-to-step change| over the rows ``mask`` (same unit as ``values``)."""
    return float(np.sum(np.abs(np.diff(values[mask])))) if mask.sum() > 1 else 0.0


def rms(values, mask):
    """Root mean square over the rows ``mask``."""
    return float(np.sqrt(np.mean(np.square(values[mask]))))


def flap_rate_spectrum(values, dt):
    """``(frequencies [Hz], power)`` of the flap rate d(delta)/dt: Hann-windowed periodogram, mean removed.

    Parameters
    ----------
    values : ndarray
        Deflection [rad] sampled every ``dt``.
    dt : float
        Sample interval [s].
    """
    rate = np.diff(values) / dt
    rate = rate - rate.mean()
    window = np.hanning(len(rate))
    power = np.abs(np.fft.rfft(rate * window)) ** 2
    return np.fft.rfftfreq(len(rate), dt), power


def spectral_measures(series, mask, kind="actual", decimation=1):
    """Flap-rate measures over the three flaps in the rows ``mask``.

    Parameters
    ----------
    series : dict of ndarray
    mask : ndarray of bool
    kind : str
        ``"actual"`` or ``"commanded"`` deflections (:func:`flap_signals`).
    decimation : int
        Keep every n-th row (a controller output held between its own steps).

    Returns
    -------
    dict
        ``rms_rate`` [rad/s] (over all flaps), ``centroid`` of the summed flap-rate spectrum [Hz],
        ``high_fraction`` of its power above :data:`HIGH_FREQUENCY` (dimensionless).
    """
    t = series[TIME]
    rows = np.flatnonzero(mask)
    rows = rows[(rows - 1) % decimation == 0] if decimation > 1 else rows
    if len(rows) < MIN_SPECTRUM_ROWS:
        raise NotComparable("too few rows for a spectrum")
    dt = float(t[rows[1]] - t[rows[0]])
    total, rate_sq, count = None, 0.0, 0
    for values in flap_signals(series, kind).values():
        v = values[rows]
        f, p = flap_rate_spectrum(v, dt)
        total = p if total is None else total + p
        rate_sq += float(np.sum((np.diff(v) / dt) ** 2))
        count += len(v) - 1
    energy = float(total.sum())
    if energy == 0.0:
        return {"rms_rate": 0.0, "centroid": 0.0, "high_fraction": 0.0}
    return {"rms_rate": math.sqrt(rate_sq / count), "centroid": float(np.sum(f * total) / energy),
            "high_fraction": float(total[f >= HIGH_FREQUENCY].sum() / energy)}


def reference_steps(series):
    """Rows where the altitude reference jumps (from the controller start on)."""
    ref = series[ALTITUDE_REF]
    rows = np.flatnonzero(np.diff(ref) != 0.0) + 1
    return [int(r) for r in rows if series[TIME][r] >= CONTROL_START]


def settling_time(t, y, rows, band):
    """Time [s] after ``rows[0]`` until |y| stays within ``band`` to the end of ``rows``; None if it never does."""
    outside = np.flatnonzero(np.abs(y[rows]) > band)
    if not len(outside):
        return 0.0
    last = outside[-1]
    if last == len(rows) - 1:
        return None
    return float(t[rows[last + 1]] - t[rows[0]])


def step_responses(series):
    """One dict per altitude-reference step (see the module docstring).

    Returns
    -------
    list of dict
        ``step`` (1, 2, ...), ``t`` [s], ``U`` [m/s], ``size`` [m], ``window`` [s], ``depth_settling`` [s or None],
        ``peak_e`` [m]; for roll and pitch ``peak_*`` [rad], ``*_noise`` [rad], ``*_excited`` (bool),
        ``*_settling`` [s or None]; ``deflection`` (largest flap change) [rad] and ``deflections`` per flap.
    """
    t, ref = series[TIME], series[ALTITUDE_REF]
    e = altitude_error(series)
    steps = reference_steps(series)
    results = []
    for k, row in enumerate(steps):
        end = steps[k + 1] if k + 1 < len(steps) else len(t)
        rows = np.arange(row, end)
        before = np.flatnonzero((t >= t[row] - NOISE_WINDOW) & (t < t[row]))
        size = float(ref[row] - ref[row - 1])
        entry = {"step": k + 1, "t": float(t[row]), "U": float(series[TOW_SPEED][row]), "size": size,
                 "window": float(t[end - 1] - t[row]),
                 "depth_settling": settling_time(t, e, rows, SETTLING_FRACTION * abs(size)),
                 "peak_e": float(np.max(np.abs(e[rows])))}
        for name, column in (("roll", ROLL), ("pitch", PITCH)):
            y = series[column]
            peak = float(np.max(np.abs(y[rows])))
            noise = float(np.sqrt(np.mean(y[before] ** 2))) if len(before) else 0.0
            entry[f"peak_{name}"] = peak
            entry[f"{name}_noise"] = noise
            entry[f"{name}_excited"] = peak > EXCITATION_RATIO * noise
            entry[f"{name}_settling"] = settling_time(t, y, rows, SETTLING_FRACTION * peak)
        deltas = {flap: float(np.max(np.abs(values[rows] - values[row - 1])))
                  for flap, values in flap_signals(series).items()}
        entry["deflection"] = max(deltas.values()) if deltas else math.nan
        entry["deflections"] = deltas
        results.append(entry)
    return results


def is_decreasing(values, tolerance=0.0):
    """Non-increasing within ``tolerance`` step to step, and the last below the first; None counts as infinite."""
    v = [math.inf if x is None else x for x in values]
    if len(v) < 2:
        return False
    return all(b <= a + tolerance for a, b in zip(v, v[1:])) and v[-1] < v[0]
