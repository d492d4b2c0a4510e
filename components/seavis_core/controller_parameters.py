"""The controllers' run-time parameters: those the LQR and the PID share, and each one's own.

One module for the three dataclasses, because :class:`LQRParameters` and :class:`PIDParameters`
extend :class:`ControllerParameters`: the controller cores are compiled by mypyc one module at a
time, and a class compiled in one module cannot subclass a class of another
(``components/build_fmus.py``), so neither core module could define its own. The allowed values of
every choice parameter are tuples here too.
"""

from dataclasses import dataclass, fields

from .errors import ParameterError, require_finite, require_non_negative, require_positive
from .flap_angles import check_flap_angle_source
from .parameters import param
from .units import DEG


@dataclass
class ControllerParameters:
    """Run-time parameters shared by the scheduled LQR and PID (SI units)."""

    start_time: float = param(1.0, "s", "controller switched on at this time (after the speed ramp); outputs 0 before")
    enable_speed: float = param(0.5, "m/s", "below this flow speed the outputs are 0 and the integrators frozen; "
                                            "> 0 and covered by the gain table where gains are interpolated in U; "
                                            "0 (act at any U) allowed with the reference's per-bin gains")
    max_speed: float = param(5.0, "m/s", "highest flow speed of the operating range; the gain table must cover it")
    flap_limit: float = param(20.0 * DEG, "rad", "saturation of every commanded flap deflection (symmetric)")
    flap_angle_source: str = param("model", None, "flap angles fed back: 'model' (the controller's own copy of "
                                                  "the servo model; ICD connectors only) or 'sensors' (the "
                                                  "inputs delta_*_meas)")

    def validate(self) -> "ControllerParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        for f in fields(self):
            if f.type in (bool, "bool"):
                if not isinstance(getattr(self, f.name), bool):
                    raise ParameterError(f.name, f"must be a Boolean, got {getattr(self, f.name)!r}")
            elif f.type is not str and f.type != "str":
                require_finite(f.name, getattr(self, f.name))
        require_non_negative("start_time", self.start_time)
        require_non_negative("enable_speed", self.enable_speed)  # > 0 where interpolated: check_speed_range
        require_positive("flap_limit", self.flap_limit)
        check_flap_angle_source(self.flap_angle_source)
        if self.max_speed < self.enable_speed:
            raise ParameterError("max_speed", f"must be >= enable_speed ({self.enable_speed!r} m/s), "
                                              f"got {self.max_speed!r}")
        return self


#: Values of the LQR's ``design`` parameter: the project's cascaded servo-aware LQR, or the paper's as written.
LQR_DESIGNS = ("cascaded", "paper")
#: Values of ``design_model``: whose A(U), B(U) the paper design's K(U) was computed on.
DESIGN_MODELS = ("physical", "reference")
#: Values of ``paper_gains``: the paper's text, or the per-bin tables of one of the reference's scripts.
PAPER_GAINS = ("text", "final_script", "gain_scheduling_script")
#: Values of ``control_weight``: the cascaded design's table at the paper's R, or at r·R matched to the PID.
CONTROL_WEIGHTS = ("paper", "matched_to_pid")


@dataclass
class LQRParameters(ControllerParameters):
    """Run-time parameters of the scheduled LQR (SI units); see :class:`ControllerParameters`.

    ``seabed_feedforward`` and ``flap_angle_feedback`` switch parts of the cascaded design off, for
    ablation studies (docs/CONTROLLERS.md); the paper design has neither and ignores them.
    """

    design: str = param("cascaded", None, "'cascaded' (the project's servo-aware cascaded LQR, for the physical "
                                          "plant) or 'paper' (the paper's LQR as written, seavis_core.paper_lqr)")
    design_model: str = param("physical", None, "design 'paper' only: whose A(U), B(U) K(U) was computed on, "
                                                "'physical' (our linearisation) or 'reference' (the reference's "
                                                "hand-written model)")
    paper_gains: str = param("text", None, "design 'paper' only: 'text' (the paper's printed Q and R at every "
                                           "speed, K(U) on each A(U), B(U), interpolated), 'final_script' or "
                                           "'gain_scheduling_script' (the reference's per-bin Q and R, every K "
                                           "on the rows as written at 5 or 2 m/s, piecewise constant over its "
                                           "speed bins; design_model 'reference')")
    control_weight: str = param("paper", None, "design 'cascaded' only: 'paper' (the paper's R, lqr_gains.json) or "
                                               "'matched_to_pid' (R scaled by one factor until the flat-terrain "
                                               "settling time matches the physical PID's; this project's "
                                               "addition, lqr_gains_matched.json)")
    seabed_feedforward: bool = param(True, None, "cascaded design: the outer loop adds the estimated seabed "
                                                 "rate to the depth-rate command (false: that term is 0)")
    flap_angle_feedback: bool = param(True, None, "cascaded design: the inner LQR feeds back the flap angles "
                                                  "(false: the commanded angles, the servos taken as ideal)")

    def validate(self) -> "LQRParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        super().validate()
        if self.design not in LQR_DESIGNS:
            raise ParameterError("design", f"must be one of {', '.join(map(repr, LQR_DESIGNS))}, "
                                           f"got {self.design!r}")
        if self.design_model not in DESIGN_MODELS:
            raise ParameterError("design_model", f"must be one of {', '.join(map(repr, DESIGN_MODELS))}, "
                                                 f"got {self.design_model!r}")
        if self.paper_gains not in PAPER_GAINS:
            raise ParameterError("paper_gains", f"must be one of {', '.join(map(repr, PAPER_GAINS))}, "
                                                f"got {self.paper_gains!r}")
        if self.paper_gains != "text" and (self.design != "paper" or self.design_model != "reference"):
            raise ParameterError("paper_gains", f"{self.paper_gains!r} needs design = 'paper' and design_model = "
                                                f"'reference': the reference's scripts designed on its own rows")
        if self.control_weight not in CONTROL_WEIGHTS:
            raise ParameterError("control_weight", f"must be one of {', '.join(map(repr, CONTROL_WEIGHTS))}, "
                                                   f"got {self.control_weight!r}")
        if self.control_weight != "paper" and self.design != "cascaded":
            raise ParameterError("control_weight", f"{self.control_weight!r} needs design = 'cascaded': the paper "
                                                   f"design keeps the paper's R")
        if self.design == "cascaded" and self.design_model != "physical":
            raise ParameterError("design_model", f"{self.design_model!r} needs design = 'paper': the cascaded "
                                                 f"design is computed on the physical model only")
        return self


#: Values of the PID's ``plant`` parameter: whose gain table runs (the keys of ``seavis_core.pid.TABLE_FILES``).
PID_PLANTS = ("physical", "reference")
#: Values of the PID's ``gains`` parameter: this project's tuned table, or the reference's own controller.
PID_GAINS = ("tuned", "reference_script")


@dataclass
class PIDParameters(ControllerParameters):
    """Run-time parameters of the scheduled PID (:mod:`seavis_core.pid`; SI units); see :class:`ControllerParameters`.

    ``demand_limit`` and ``altitude_scale`` change the tuned design, for ablation studies
    (docs/CONTROLLERS.md); their defaults run the table as tuned.

    Defined here, next to its base class, and imported by :mod:`seavis_core.pid`: each compiled
    core module is its own mypyc group, and a compiled class cannot subclass a class of another
    module.
    """

    plant: str = param("physical", None, "whose gain table runs: 'physical' (tuned on the nonlinear model, "
                                         "pid_gains.json) or 'reference' (tuned on the reference's linear "
                                         "model, the reference's structure, pid_gains_reference.json)")
    gains: str = param("tuned", None, "'tuned' (the table of plant, designed and tuned by this project) or "
                                      "'reference_script' (the reference's own per-bin gains, allocation, "
                                      "integral and derivative as its scripts ran them; plant 'reference' only; "
                                      "seavis_core.reference_pid)")
    demand_limit: bool = param(True, None, "limit the altitude channel's demand to the table's +-v_max(U) "
                                           "(false: no limit)")
    altitude_scale: float = param(0.0, "1", "> 0: this altitude scale factor replaces the tuned one (the "
                                            "altitude channel's P, I, D scale with it); <= 0: the table's")

    def validate(self) -> "PIDParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        super().validate()
        if self.plant not in PID_PLANTS:
            raise ParameterError("plant", f"must be one of {', '.join(map(repr, PID_PLANTS))}, got {self.plant!r}")
        if self.gains not in PID_GAINS:
            raise ParameterError("gains", f"must be one of {', '.join(map(repr, PID_GAINS))}, got {self.gains!r}")
        if self.gains == "reference_script" and self.plant != "reference":
            raise ParameterError("gains", "'reference_script' needs plant = 'reference': the reference's gains "
                                          "were tuned in its simulator, on the reference plant")
        return self
