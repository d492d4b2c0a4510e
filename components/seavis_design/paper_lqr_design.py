"""Build-time design of the paper's LQR as written (paper §IV; shared/reference/README.md, "Controllers").

The paper's design, without the project's cascade: state and input in the paper's degree units,

    x = [h, ḣ, φ, φ̇, θ, θ̇]  (m, m/s, deg, deg/s, deg, deg/s),   u = [port, starboard, tail]  (deg),

with h the altitude (up positive) and ḣ = −ż its rate, the printed weights
Q = diag(500, 30, 20, 10, 50, 30), R = diag(11, 11, 19), and

    K(U) = control.lqr(A(U), B(U), Q, R)        (continuous LQR, as the reference computed it),
    u = −K(U) (x − x_ref),   x_ref = [altitude_ref, 0, 0, 0, 0, 0],   clamped to ±20°,

on the scheduling grid 0.5, 1.0, …, 5.0 m/s, interpolated linearly in U at run
time (:class:`seavis_core.paper_lqr.PaperLQRController`). The design has no
integrator, so the paper's anti-windup has nothing to act on.

Two design models, both tabulated (``paper_lqr_gains.json``):

* ``"reference"``: the reference's hand-written A(U), B(U)
  (:func:`seavis_core.reference_plant.reference_matrices`), already in these units;
* ``"physical"``: our linearisation of the nonlinear model
  (:func:`seavis_design.linearise.linearise`, SI, z down) in the same units:
  x_deg = S x_SI with S = diag(−1, −1, 180/π, 180/π, 180/π, 180/π) and
  u_deg = (180/π) u_SI, so A = S A_SI S⁻¹ and B = S B_SI π/180.

Neither model holds the servos (first-order lag, dead band, 12 °/s) or the
50 Hz sampling: that is the paper's design as written. On the reference
plant the loop is stable (tests/test_paper_lqr.py); on the nonlinear plant the
same design diverges, its pitch loop asking for far more than the servos give
(docs/CONTROLLERS.md).
"""

import control
import numpy as np

from seavis_core.controller_parameters import DESIGN_MODELS
from seavis_core.paper_lqr import TABLE_FORMAT
from seavis_core.reference_plant import reference_matrices
from seavis_core.units import RAD_TO_DEG

from .linearise import linearise
from .lqr_design import DEFAULT_SPEEDS, PAPER_Q_DEG, PAPER_R_DEG
from .reference_script import script_lqr_tables

#: The paper's flap clamp [deg].
FLAP_LIMIT_DEG = 20.0
#: x_deg = S x_SI for the paper's state (h = −z, ḣ = −ż, angles and rates in degrees).
_STATE_SCALE = np.diag([-1.0, -1.0, RAD_TO_DEG, RAD_TO_DEG, RAD_TO_DEG, RAD_TO_DEG])


def physical_matrices(U, params=None):
    """Our linearisation at speed ``U`` [m/s] in the paper's degree units: ``(A, B)`` (6×6, 6×3)."""
    A, B = linearise(U, params)
    S = _STATE_SCALE
    return S @ A @ np.linalg.inv(S), S @ B / RAD_TO_DEG


def design_matrices(U, model, params=None):
    """``(A, B)`` of design model ``model`` (``"reference"`` or ``"physical"``) at ``U``, degree units."""
    if model == "reference":
        A, B = reference_matrices(U)
        return np.array(A), np.array(B)
    if model == "physical":
        return physical_matrices(U, params)
    raise ValueError(f"design model must be one of {DESIGN_MODELS}, got {model!r}")


def paper_gain(U, model, Q_deg=PAPER_Q_DEG, R_deg=PAPER_R_DEG, params=None):
    """K(U) (3×6, deg per state unit) of the continuous LQR on the design model, and the closed-loop poles."""
    A, B = design_matrices(U, model, params)
    K, _, poles = control.lqr(A, B, np.diag(Q_deg), np.diag(R_deg))
    return np.asarray(K), np.asarray(poles)


def paper_gain_table(speeds=DEFAULT_SPEEDS, params=None):
    """Both designs' schedules as a JSON-ready dict (format :data:`seavis_core.paper_lqr.TABLE_FORMAT`)."""
    speeds = [float(s) for s in speeds]
    designs = {}
    for model in DESIGN_MODELS:
        gains, poles = zip(*(paper_gain(U, model, params=params) for U in speeds))
        designs[model] = {
            "K": [K.tolist() for K in gains],
            # Continuous closed-loop poles of the design model (no servo, no sampling) [1/s]: the design's own view.
            "fastest_pole": [float(np.max(np.abs(p))) for p in poles],
            "slowest_pole": [float(np.min(np.abs(p))) for p in poles],
            "max_real_part": [float(np.max(p.real)) for p in poles],
        }
    return {
        "format": TABLE_FORMAT,
        "design": "the paper's LQR as written: K(U) = control.lqr(A(U), B(U), Q, R) on the design model, "
                  "u = -K(U)(x - x_ref), x_ref = [altitude_ref, 0, 0, 0, 0, 0], clamped at +-20 deg, no "
                  "integrator; see seavis_design.paper_lqr_design",
        "state": ["altitude", "altitude_rate", "phi", "phi_dot", "theta", "theta_dot"],
        "inputs": ["delta_port", "delta_stbd", "delta_tail"],
        "units": {"state": ["m", "m/s", "deg", "deg/s", "deg", "deg/s"], "inputs": "deg",
                  "K": "deg per state unit", "speeds": "m/s", "poles": "1/s", "flap_limit_deg": "deg"},
        "design_models": {"reference": "the reference implementation's hand-written A(U), B(U), as written",
                          "physical": "our linearisation of the nonlinear model (seavis_design.linearise) "
                                      "in the same degree units"},
        "Q_deg": list(PAPER_Q_DEG),
        "R_deg": list(PAPER_R_DEG),
        "speeds": speeds,
        "flap_limit_deg": FLAP_LIMIT_DEG,
        "designs": designs,
        # The reference's own per-bin tables (design_model "reference", paper_gains "final_script" and
        # "gain_scheduling_script"): seavis_design.reference_script.
        "script_designs": script_lqr_tables(),
    }
