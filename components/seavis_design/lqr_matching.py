"""Build-time: the cascaded LQR's control weight scaled to the physical PID's settling time (this project's addition).

The paper compares its LQR and PID "for the same depth settling time on flat
terrain". Its rule tunes the PID to the LQR (:func:`seavis_design.pid_design.tune`,
the PID FMU's ``pid_gains.json``); on the physical plant the rule-tuned PID cannot
reach the LQR's settling time (its record says ``matched: false``). This module
matches the other way, a rule of this project and not the paper's: the cascaded
LQR's control weight R becomes r·R, ONE scalar r for the three flaps and every
grid speed, Q unchanged, the outer loop loop-shaped again by the design's own
rule (:func:`seavis_design.lqr_design.gain_table` with ``R_deg`` scaled), so
that the LQR's settling time equals the PID's within
:data:`seavis_design.pid_tuning.TOLERANCE` (relative), in the PID tuning's own
experiment (:data:`seavis_design.pid_tuning.PHYSICAL`).

Search. The PID as tuned is designed again here (:func:`~seavis_design.pid_design.tune`,
deterministic: the table of ``pid_gains.json``) and its settling time is the
target. r is scanned over :data:`SCALE_BRACKET`, :data:`SCAN_POINTS`
log-spaced values with both ends; where two neighbouring scan values settle on
either side of the target, :data:`BISECTION_STEPS` bisections in log r between
them follow (stopping early inside the tolerance). The closest of all the
values tried is kept (the smaller r on a tie); if none is within the
tolerance the record says ``matched: false`` and why. A scan, not a bisection
alone: the settling time need not be monotonic in r (a residual oscillation
can leave the 5 cm band again and make it jump).

Cost. Each candidate of the search is designed only at :data:`SCAN_SPEEDS`,
the grid speeds the experiment's controller reads (it switches on at t = 1 s,
when the tow-speed ramp has just reached 5 m/s: its first step reads 4.975 m/s,
every later one 5 m/s), and run with ``enable_speed`` 4.5 m/s, which changes
nothing before the switch-on. The kept r is then designed on the whole grid
and run again; the record holds that run's numbers and whether it agreed with
the search's (``search_agrees_with_full_table``).
"""

import math

from seavis_core.controller_parameters import LQRParameters
from seavis_core.lqr import LQRController

from . import pid_design, pid_tuning
from .lqr_design import DEFAULT_SPEEDS, PAPER_R_DEG, gain_table

#: Range of the control-weight scale r scanned (r = 1: the paper's R; larger r: cheaper-looking error, slower).
SCALE_BRACKET = (1.0, 100.0)
#: Values of r tried over the bracket, geometrically spaced, both ends included.
SCAN_POINTS = 17
#: Bisection steps in log r between two neighbouring scan values that settle on either side of the target.
BISECTION_STEPS = 8
#: Grid speeds the search designs each candidate at (see the module docstring) [m/s].
SCAN_SPEEDS = (4.5, 5.0)
#: How the record labels this rule.
ADDITION = "this project's, not the paper's"


def scaled_weight(r, R_deg=PAPER_R_DEG):
    """The control weight r·R in the paper's degree units (list of 3)."""
    return [r * value for value in R_deg]


def _run(r, speeds, params):
    table = gain_table(speeds, R_deg=scaled_weight(r), params=params)
    range_covered = LQRParameters(enable_speed=speeds[0], max_speed=speeds[-1])
    settling, pitch, _ = pid_tuning.PHYSICAL.measure(LQRController(table, range_covered))
    return settling, pitch


def _entry(r, settling, pitch):
    return [round(r, 6), round(settling, 6) if math.isfinite(settling) else None, round(pitch, 6)]


def _search(target, tolerance, speeds, params, bracket, scan_points):
    """``(scan, bisection)``: lists of ``(r, settling time [s], max |θ| [rad])``."""
    lo, hi = bracket
    scan = []
    for k in range(scan_points):
        r = lo * (hi / lo) ** (k / (scan_points - 1))
        scan.append((r, *_run(r, speeds, params)))
    bisection = []
    if not math.isfinite(target):
        return scan, bisection
    for (r_a, s_a, _), (r_b, s_b, _) in zip(scan, scan[1:]):
        if math.isfinite(s_a) and math.isfinite(s_b) and (s_a - target) * (s_b - target) < 0.0:
            below_a = s_a < target
            for _ in range(BISECTION_STEPS):
                r = math.sqrt(r_a * r_b)
                settling, pitch = _run(r, speeds, params)
                bisection.append((r, settling, pitch))
                if math.isfinite(settling) and abs(settling - target) <= tolerance * target:
                    break
                if math.isfinite(settling) and (settling < target) == below_a:
                    r_a = r
                else:
                    r_b = r
            break  # the first crossing (the smallest r) only
    return scan, bisection


def _reason(target, r, achieved, scan, bisection, bracket):
    if not math.isfinite(target):
        return "the PID as tuned does not settle in the experiment: there is no settling time to match"
    text = (f"no control-weight scale r in {bracket[0]:g}..{bracket[1]:g} matches: the closest, r = {r:.4g}, "
            f"settles in {achieved:.3f} s against the PID's {target:.3f} s")
    below = [(s, rr) for rr, s, _ in scan if math.isfinite(s) and s < target]
    if below and max(below)[1] != r:
        s, rr = max(below)
        text += f"; the slowest settling below the PID's in the scan is {s:.3f} s (r = {rr:.4g})"
    if bisection:
        rs = sorted(rr for rr, _, _ in bisection)
        values = [s for _, s, _ in bisection]
        shown = ", ".join(f"{s:.3f}" if math.isfinite(s) else "never" for s in values)
        text += (f"; bisecting where the scan steps past the PID's settling time (r = {rs[0]:.4g}..{rs[-1]:.4g}) "
                 f"found only {shown} s: the settling time jumps there, it does not pass through the PID's")
    return text


def matched_table(speeds=DEFAULT_SPEEDS, params=None, pid_table=None, bracket=SCALE_BRACKET,
                  scan_points=SCAN_POINTS):
    """The cascaded LQR's gain table at the control weight r·R matched to the PID, with its ``"tuning"`` record.

    Parameters
    ----------
    speeds : sequence of float
        Grid speeds [m/s] of the table (those of the LQR's and the PID's tables).
    params : VehicleParameters, optional
        Vehicle parameters of the designs.
    pid_table : dict, optional
        The PID table as tuned (with its ``"tuning"`` record); default :func:`seavis_design.pid_design.tune`.
    bracket : (float, float)
        Range of r scanned.
    scan_points : int
        Values of r scanned (at least 2).

    Returns
    -------
    dict
        A table of :func:`seavis_design.lqr_design.gain_table`'s format plus ``"tuning"``.
    """
    speeds = [float(s) for s in speeds]
    paper = gain_table(speeds, params=params)
    pid = pid_table or pid_design.tune(speeds, params=params, lqr_table=paper)
    pid_record = pid["tuning"]
    target = pid_record["pid_settling_time_s"]
    target = math.inf if target is None else float(target)
    tolerance = pid_tuning.TOLERANCE
    search_speeds = list(SCAN_SPEEDS) if set(SCAN_SPEEDS) <= set(speeds) else speeds
    scan, bisection = _search(target, tolerance, search_speeds, params, bracket, scan_points)
    tried = scan + bisection
    if math.isfinite(target):
        r, search_settling, _ = min(tried, key=lambda e: (abs(e[1] - target), e[0]))
    else:
        r, search_settling = 1.0, scan[0][1]
    table = gain_table(speeds, R_deg=scaled_weight(r), params=params)
    achieved, pitch, _ = pid_tuning.PHYSICAL.measure(LQRController(table))
    matched = bool(math.isfinite(achieved) and math.isfinite(target)
                   and abs(achieved - target) <= tolerance * target)
    table["tuning"] = {
        "rule": "the cascaded LQR's control weight R scaled by one factor r (all flaps, all speeds; Q unchanged, "
                "outer loop loop-shaped again) so that its settling time is within tolerance (relative) of the "
                "physical PID's as tuned by the paper's rule (pid_gains.json), same plant, same experiment",
        "addition": ADDITION,
        "plant": "physical", "lqr": "cascaded servo-aware LQR (design cascaded), R_deg scaled by r",
        "pid": "the PID as tuned by the paper's rule (seavis_design.pid_design.tune, pid_gains.json)",
        "experiment": pid_record["experiment"],
        "speed_m_s": pid_tuning.TUNING_SPEED, "step_m": pid_tuning.TUNING_STEP,
        "band_m": pid_tuning.PHYSICAL.band, "tolerance": tolerance,
        "r_scale": r, "R_deg": scaled_weight(r), "paper_R_deg": list(PAPER_R_DEG),
        "bracket": list(bracket), "scan_points": scan_points,
        "lqr_settling_time_s": achieved if math.isfinite(achieved) else None,
        "lqr_max_abs_pitch_rad": pitch, "pitch_objective_rad": pid_tuning.PITCH_OBJECTIVE,
        "pitch_within_objective": bool(pitch <= pid_tuning.PITCH_OBJECTIVE),
        "pid_settling_time_s": pid_record["pid_settling_time_s"],
        "pid_altitude_scale": pid_record["altitude_scale"],
        "paper_weight_lqr_settling_time_s": pid_record["lqr_settling_time_s"],
        "relative_difference": ((achieved - target) / target
                                if math.isfinite(achieved) and math.isfinite(target) else None),
        "matched": matched,
        "reason": "" if matched else _reason(target, r, achieved, scan, bisection, bracket),
        "search_speeds": search_speeds,
        "search_settling_time_s": search_settling if math.isfinite(search_settling) else None,
        "search_agrees_with_full_table": bool(search_settling == achieved),
        "scan": [_entry(*e) for e in scan],
        "bisection": [_entry(*e) for e in bisection],
        "scan_columns": ["r_scale", "lqr_settling_time_s", "max_abs_pitch_rad"],
    }
    return table
