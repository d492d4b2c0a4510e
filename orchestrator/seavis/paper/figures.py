"""The report's figures: the paper's course and gain-scheduling figures, settling against speed, linearisation.

Each ``figure_*`` returns ``(title, svg)`` for :func:`orchestrator.report.html.figure_section`.
Angles are drawn in display units (degrees), depth errors in cm.
"""

import math

import numpy as np

from ...report.display import DISPLAY_ANGLE_UNIT, to_display_angle
from ...report.mplsvg import plt, svg_of
from ..icd import (ALTITUDE_REF, DEPTH, DISTURBANCE_ACCEL_HEAVE, DISTURBANCE_ACCEL_PITCH, DISTURBANCE_ACCEL_ROLL,
                   DISTURBANCE_HEAVE, DISTURBANCE_PITCH, DISTURBANCE_ROLL, FLAPS, PITCH, ROLL,
                   SEABED_DEPTH, TIME, TOW_SPEED, X, deflection)
from ..metrics import altitude_error
from .course import course_segments
from .measures import deg, reference_steps

COLORS = {"LQR": "tab:blue", "PID": "tab:orange"}
#: In a comparison panel, a run whose peak exceeds the other's this many times is drawn off scale (and noted).
OFF_SCALE_RATIO = 5.0
FLAP_LABELS = ("u1 port", "u2 stbd", "u3 tail")
LINEARISATION_TITLE = "Linearisation: nonlinear model against A(U), B(U) after a tail-flap step"


def fixed_layout(fig):
    """Fixed margins for the tall multi-panel figures: tight_layout measures every tick label of every panel,
    which costs more than drawing them (about 1 s of each 8-panel figure)."""
    fig.subplots_adjust(left=0.08, right=0.92, top=0.95, bottom=0.06, hspace=0.12)


def shade_course(ax, disturbed=None):
    """Grey behind the ledges course's non-flat segments; a red tint over ``disturbed = (x_start, x_end)`` [m]."""
    for segment in course_segments():
        if segment["kind"] != "flat":
            ax.axvspan(segment["x_start"], segment["x_end"], color="0.85", lw=0, zorder=0)
    if disturbed:
        ax.axvspan(*disturbed, color="tab:red", alpha=0.05, lw=0, zorder=0)


def panel(ax, x_by_label, y_by_label, ylabel):
    """Plot one quantity of each run; a run that dwarfs the other (it diverged) leaves the scale, with a note."""
    peaks = {}
    for label, y in y_by_label.items():
        ax.plot(x_by_label[label], y, color=COLORS.get(label), lw=1, label=label)
        finite = y[np.isfinite(y)]
        peaks[label] = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 0.0)
    ax.set_ylabel(ylabel)
    if len(peaks) < 2:
        return
    size = {label: max(abs(lo), abs(hi)) for label, (lo, hi) in peaks.items()}
    small, big = sorted(size, key=size.get)[0], sorted(size, key=size.get)[-1]
    if size[small] > 0 and size[big] > OFF_SCALE_RATIO * size[small]:
        lo, hi = peaks[small]
        centre, half = 0.5 * (lo + hi), max(0.5 * (hi - lo), 0.1 * size[small])
        ax.set_ylim(centre - 3 * half, centre + 3 * half)
        ax.text(0.99, 0.95, f"{big} off scale (reaches {peaks[big][0]:.3g} … {peaks[big][1]:.3g})",
                transform=ax.transAxes, ha="right", va="top", fontsize=7, color=COLORS.get(big))


def state_panels(axes, abscissa, present):
    """Altitude error, roll, pitch and the three flaps of the runs ``present`` into ``axes[1:7]``."""
    panel(axes[1], abscissa, {r.label: altitude_error(r.series) * 100 for r in present}, "alt. error [cm]")
    panel(axes[2], abscissa, {r.label: to_display_angle(r.series[ROLL]) for r in present},
          f"roll φ [{DISPLAY_ANGLE_UNIT}]")
    panel(axes[3], abscissa, {r.label: to_display_angle(r.series[PITCH]) for r in present},
          f"pitch θ [{DISPLAY_ANGLE_UNIT}]")
    for ax, flap, name in zip(axes[4:7], FLAPS, FLAP_LABELS):
        panel(ax, abscissa, {r.label: to_display_angle(r.series[deflection(flap)]) for r in present},
              f"{name} [{DISPLAY_ANGLE_UNIT}]")


def disturbance_panel(ax, s):
    """The disturbances along x: the accelerations where the run has them (the reference's reading), else forces."""
    accelerations = (DISTURBANCE_ACCEL_HEAVE, DISTURBANCE_ACCEL_ROLL, DISTURBANCE_ACCEL_PITCH)
    if all(c in s for c in accelerations) and any(np.any(s[c] != 0.0) for c in accelerations):
        ax.plot(s[X], s[DISTURBANCE_ACCEL_HEAVE], lw=0.8, label="a_heave [m/s²]")
        ax.plot(s[X], to_display_angle(s[DISTURBANCE_ACCEL_ROLL]), lw=0.8, label=f"α_roll [{DISPLAY_ANGLE_UNIT}/s²]")
        ax.plot(s[X], to_display_angle(s[DISTURBANCE_ACCEL_PITCH]), lw=0.8,
                label=f"α_pitch [{DISPLAY_ANGLE_UNIT}/s²]")
    else:
        ax.plot(s[X], s[DISTURBANCE_HEAVE], lw=0.8, label="F_heave [N]")
        ax.plot(s[X], s[DISTURBANCE_ROLL], lw=0.8, label="M_roll [N·m]")
        ax.plot(s[X], s[DISTURBANCE_PITCH], lw=0.8, label="M_pitch [N·m]")
    ax.set_ylabel("disturbance")
    ax.legend(fontsize=7, ncol=3, loc="upper left")


def figure_course(runs, title, disturbed=None):
    """The paper's nominal / disturbed figure: track, altitude error, roll, pitch, flaps (and disturbances) along x.

    Parameters
    ----------
    runs : sequence of Run
        The runs compared (a run without results is left out).
    title : str
    disturbed : (float, float), optional
        The disturbed stretch [m]: shaded, and the disturbances get a panel of their own.
    """
    rows = 8 if disturbed else 7
    fig, axes = plt.subplots(rows, 1, figsize=(10, 1.55 * rows + 0.6), sharex=True)
    present = [r for r in runs if r.series is not None]
    xs = {r.label: r.series[X] for r in present}
    for run in present:
        axes[0].plot(run.series[X], run.series[DEPTH], color=COLORS.get(run.label), lw=1,
                     label=f"{run.label} vehicle")
    state_panels(axes, xs, present)
    if present:
        s = present[0].series
        axes[0].plot(s[X], s[SEABED_DEPTH], color="saddlebrown", lw=2, label="seabed")
        axes[0].plot(s[X], s[SEABED_DEPTH] - s[ALTITUDE_REF], color="grey", ls=":", lw=1, label="reference")
        if disturbed:
            disturbance_panel(axes[7], s)
        x_all = np.concatenate([xs[label] for label in xs])
        axes[0].set_xlim(float(x_all.min()), float(x_all.max()))
    axes[0].invert_yaxis()
    axes[0].set_ylabel("depth [m]")
    axes[0].legend(fontsize=7, ncol=4, loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False)
    axes[1].legend(fontsize=7, loc="lower right")
    for ax in axes:
        shade_course(ax, disturbed=disturbed)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("x along track [m] (grey: slope and ledges" + (", red tint: disturbed window)" if disturbed
                                                                        else ")"))
    fixed_layout(fig)
    return title, svg_of(fig)


def figure_gain_schedule(runs, title="Gain scheduling: LQR and PID while accelerating 0 → 5 m/s"):
    """The paper's gain-scheduling figure over time: U and the altitude reference, error, attitude, flaps."""
    fig, axes = plt.subplots(7, 1, figsize=(10, 12), sharex=True)
    present = [r for r in runs if r.series is not None]
    state_panels(axes, {r.label: r.series[TIME] for r in present}, present)
    if present:
        s = present[0].series
        axes[0].plot(s[TIME], s[TOW_SPEED], color="k", lw=1.2, label="U [m/s]")
        twin = axes[0].twinx()
        twin.plot(s[TIME], s[ALTITUDE_REF], color="tab:green", lw=1.2, label="altitude ref [m]")
        twin.set_ylabel("alt. ref [m]", color="tab:green")
        for row in reference_steps(s):
            for ax in axes:
                ax.axvline(s[TIME][row], color="grey", ls=":", lw=0.8)
    axes[0].set_ylabel("U [m/s]")
    axes[1].legend(fontsize=7, loc="lower left")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s] (dotted: the altitude-reference steps)")
    fixed_layout(fig)
    return title, svg_of(fig)


def figure_step(runs, band, title="The tuning experiment: a 0.5 m altitude-reference step on flat terrain"):
    """Altitude error, pitch and the tail flap over time after one reference step; ``band`` [m] shaded."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 6), sharex=True)
    present = [r for r in runs if r.series is not None]
    abscissa = {r.label: r.series[TIME] for r in present}
    panel(axes[0], abscissa, {r.label: altitude_error(r.series) * 100 for r in present}, "alt. error [cm]")
    axes[0].axhspan(-band * 100, band * 100, color="tab:green", alpha=0.1, lw=0)
    panel(axes[1], abscissa, {r.label: to_display_angle(r.series[PITCH]) for r in present},
          f"pitch θ [{DISPLAY_ANGLE_UNIT}]")
    panel(axes[2], abscissa, {r.label: to_display_angle(r.series[deflection(FLAPS[2])]) for r in present},
          f"{FLAP_LABELS[2]} [{DISPLAY_ANGLE_UNIT}]")
    if present:
        axes[0].legend(fontsize=7, loc="lower right")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(f"time [s] (green: the ±{band * 100:g} cm settling band)")
    fig.tight_layout()
    return title, svg_of(fig)


def figure_settling(step_tables, title="Settling time and flap deflection per reference step against speed"):
    """Settling times and the largest flap change per reference step against U; ``{label: step_responses}``."""
    fig, (ax_s, ax_d) = plt.subplots(1, 2, figsize=(10, 3.6))
    styles = {"depth_settling": "-", "pitch_settling": "--", "roll_settling": ":"}
    for label, steps in step_tables.items():
        if not steps:
            continue
        U = [s["U"] for s in steps]
        for key, ls in styles.items():
            values = [math.nan if s[key] is None else s[key] for s in steps]
            ax_s.plot(U, values, ls, marker="o", color=COLORS.get(label), label=f"{label} {key.split('_')[0]}")
        ax_d.plot(U, [deg(s["deflection"]) for s in steps], marker="o", color=COLORS.get(label), label=label)
    ax_s.set_xlabel("U at the step [m/s]")
    ax_s.set_ylabel("settling time [s] (unsettled: gap)")
    ax_d.set_xlabel("U at the step [m/s]")
    ax_d.set_ylabel("largest flap change [deg]")
    for ax in (ax_s, ax_d):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return title, svg_of(fig)


def figure_linearisation(responses):
    """Nonlinear against linear depth and pitch after the tail-flap step, one column per speed."""
    fig, axes = plt.subplots(2, len(responses), figsize=(11, 5), sharex=True)
    axes = np.atleast_2d(axes).reshape(2, len(responses))
    for col, r in enumerate(responses):
        axes[0, col].plot(r["t"], r["z"] * 100, lw=1.5, label="nonlinear")
        axes[0, col].plot(r["t"], r["z_lin"] * 100, "--", lw=1.2, label="linear A(U), B(U)")
        axes[1, col].plot(r["t"], np.degrees(r["theta"]), lw=1.5)
        axes[1, col].plot(r["t"], np.degrees(r["theta_lin"]), "--", lw=1.2)
        axes[0, col].set_title(f"U = {r['U']:g} m/s, δ_tail = {np.degrees(r['delta']):.3g}°", fontsize=9)
        axes[1, col].set_xlabel("time [s]")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("depth change [cm]")
    axes[1, 0].set_ylabel("pitch [deg]")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return LINEARISATION_TITLE, svg_of(fig)
