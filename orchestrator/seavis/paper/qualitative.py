"""The paper's qualitative arguments (Q-1 … Q-6), each with the numbers that support or refute it."""

import math

from ..icd import ROLL, deflection
from .claims import (FAILS, HOLDS, angle, claim, course_of, length, ratio, seconds, steps_of)
from .course import NotComparable
from .claims_gain_schedule import SETTLING_TOLERANCE
from .measures import (HIGH_FREQUENCY, SETTLING_FRACTION, deg, flap_signals, is_decreasing, rms, spectral_measures,
                       total_variation)

#: The qualitative results, in the order of the report.
CLAIMS = []

#: Controller step [s] and master base step [s] when ``run.json`` does not give them.
DEFAULT_CONTROLLER_STEP, DEFAULT_BASE_STEP = 0.02, 0.005
#: The stretch [m] of Q-4: disturbed in the disturbed run and covered by the nominal one (which ends at 107.5 m).
ASYMMETRY_RANGE = (52.0, 107.5)


def actuation(c, mask):
    """``(total variation, RMS)`` [rad] of the three flaps' actual deflections in ``mask`` of course ``c``."""
    flaps = flap_signals(c.s)
    return (sum(total_variation(v, mask) for v in flaps.values()),
            math.sqrt(sum(rms(v, mask) ** 2 for v in flaps.values())))


@claim(CLAIMS, "Q-1", "abstract, V-B, V-C, conclusion",
       "The LQR needs markedly less flap actuation than the PID", "LQR < PID",
       "total variation Σ|Δδ| summed over the three flaps, and RMS deflection √(Σ RMS(δ)²), actual deflections, "
       "after the controller start; nominal and disturbed runs. Holds if the LQR is lower in all four",
       needs_match=True)
def _q_1(runs):
    parts, lower = [], []
    for group, (a, b) in (("nominal", ("ledges", "ledges_pid")), ("disturbed", ("ledges_disturbed",
                                                                               "ledges_disturbed_pid"))):
        lqr, pid = course_of(runs, a), course_of(runs, b)
        (tv_l, rms_l), (tv_p, rms_p) = actuation(lqr, lqr.after_start()), actuation(pid, pid.after_start())
        parts.append(f"{group}: TV LQR {angle(tv_l)} / PID {angle(tv_p)} (PID {ratio(tv_p, tv_l):.2f}×), "
                     f"RMS LQR {angle(rms_l)} / PID {angle(rms_p)} (PID {ratio(rms_p, rms_l):.2f}×)")
        lower += [tv_l < tv_p, rms_l < rms_p]
    return "; ".join(parts), *((HOLDS, "") if all(lower) else (FAILS, "the LQR is not lower in every measure"))


@claim(CLAIMS, "Q-2", "V-C", "Under disturbances the PID's deflections change more rapidly, with higher "
       "frequency content", "PID > LQR",
       f"in the disturbed window: RMS flap rate, spectral centroid of the flap rate and fraction of its power above "
       f"{HIGH_FREQUENCY:g} Hz (Hann periodogram, summed over the flaps), actual deflections at 200 Hz; commanded "
       f"(controller output at its own rate) in brackets. Holds if the PID is higher in all three (actual)",
       needs_match=True)
def _q_2(runs):
    values = {}
    for name in ("ledges_disturbed", "ledges_disturbed_pid"):
        c = course_of(runs, name)
        mask = c.disturbed_window()
        decimation = int(round(c.run.info.get("step_sizes", {}).get("controller", DEFAULT_CONTROLLER_STEP)
                               / c.run.info.get("base_step", DEFAULT_BASE_STEP)))
        values[name] = (spectral_measures(c.s, mask), spectral_measures(c.s, mask, "commanded", decimation))
    (la, lc), (pa, pc) = values["ledges_disturbed"], values["ledges_disturbed_pid"]
    text = (f"RMS rate LQR {deg(la['rms_rate']):.3g} / PID {deg(pa['rms_rate']):.3g} °/s "
            f"[{deg(lc['rms_rate']):.3g} / {deg(pc['rms_rate']):.3g}]; "
            f"centroid LQR {la['centroid']:.2f} / PID {pa['centroid']:.2f} Hz [{lc['centroid']:.2f} / "
            f"{pc['centroid']:.2f}]; power > {HIGH_FREQUENCY:g} Hz LQR {la['high_fraction']:.1%} / PID "
            f"{pa['high_fraction']:.1%} [{lc['high_fraction']:.1%} / {pc['high_fraction']:.1%}]")
    higher = [pa[k] > la[k] for k in ("rms_rate", "centroid", "high_fraction")]
    return text, *((HOLDS, "") if all(higher) else (FAILS, "the PID is not higher in every measure"))


@claim(CLAIMS, "Q-3", "abstract", "The LQR is markedly more robust to disturbances than the PID", "LQR < PID",
       "RMS e and RMS φ in the disturbed window x = 52–148 m; holds if the LQR is lower in both", needs_match=True)
def _q_3(runs):
    lqr, pid = course_of(runs, "ledges_disturbed"), course_of(runs, "ledges_disturbed_pid")
    (e_l, r_l), (e_p, r_p) = ((rms(c.e, c.disturbed_window()), rms(c.s[ROLL], c.disturbed_window()))
                              for c in (lqr, pid))
    text = f"RMS e LQR {length(e_l)} / PID {length(e_p)}; RMS roll LQR {angle(r_l)} / PID {angle(r_p)}"
    return text, *((HOLDS, "") if e_l < e_p and r_l < r_p else (FAILS, "the LQR is not lower in both"))


@claim(CLAIMS, "Q-4", "V-C LQR", "Under disturbances the LQR's port and starboard flaps move asymmetrically "
       "(active roll-disturbance rejection)", "asymmetric",
       "RMS of the differential deflection (δ_port − δ_stbd)/2 over x = 52–107.5 m, disturbed against nominal LQR "
       "run; holds if the disturbed one is more than twice the nominal")
def _q_4(runs):
    nominal, disturbed = course_of(runs, "ledges"), course_of(runs, "ledges_disturbed")
    lo, hi = ASYMMETRY_RANGE
    values = []
    for c in (nominal, disturbed):
        mask = c.check((c.x >= lo) & (c.x <= hi), f"x = {lo:g}–{hi:g} m")
        values.append(rms(0.5 * (c.s[deflection("port")] - c.s[deflection("stbd")]), mask))
    text = f"nominal {angle(values[0])}, disturbed {angle(values[1])}"
    return text, *((HOLDS, f"{ratio(values[1], values[0]):.1f}×") if values[1] > 2 * values[0]
                   else (FAILS, "the differential deflection is not markedly larger"))


@claim(CLAIMS, "Q-5", "V-D", "Settling time falls and deflections shrink as the speed rises (both controllers)",
       "decreasing", "the step table of the gain-scheduling figure: depth settling and largest flap deflection change "
                     "per step (as D-1, D-4) for LQR and PID")
def _q_5(runs):
    parts, good = [], []
    for name, label in (("gain_schedule", "LQR"), ("gain_schedule_pid", "PID")):
        steps = steps_of(runs, name)
        settle = [s["depth_settling"] for s in steps]
        defl = [s["deflection"] for s in steps]
        parts.append(f"{label}: settling {' → '.join(seconds(v) for v in settle)}; deflection "
                     f"{' → '.join(angle(v) for v in defl)}")
        good.append(is_decreasing(settle, SETTLING_TOLERANCE) and is_decreasing(defl))
    return "; ".join(parts), *((HOLDS, "") if all(good) else
                               (FAILS, "not for " + " and ".join(l for l, g in zip(("LQR", "PID"), good) if not g)))


@claim(CLAIMS, "Q-6", "V-A", "The PID was tuned to the LQR's depth settling time on flat terrain", "equal",
       "the study's tuning record (read from its PID FMU, or measured on its flat-step runs: a flat-terrain "
       "altitude-reference step on the same plant, settling band and tolerance as recorded; holds if it says "
       f"matched); beside it, the depth settling (within {SETTLING_FRACTION:.0%} of the step) after the "
       "gain_schedule runs' last step",
       uses_tuning=True)
def _q_6(runs, tuning):
    if tuning is None:
        raise NotComparable("no tuning record")
    if tuning.error:
        raise NotComparable(tuning.describe())
    text = f"tuning record: {tuning.describe()}"
    try:
        a, b = steps_of(runs, "gain_schedule")[-1], steps_of(runs, "gain_schedule_pid")[-1]
        text += (f"; gain-schedule step at {a['U']:.1f} m/s: LQR {seconds(a['depth_settling'])}, "
                 f"PID {seconds(b['depth_settling'])}")
    except NotComparable as why:
        text += f"; gain-schedule step: {why}"
    if tuning.matched:
        return text, HOLDS, ""
    return text, FAILS, "the tuning record says the PID did not meet the rule"
