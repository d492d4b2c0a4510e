"""ROTVReference FMU: the reference implementation's linear plant (not physics), ICD instance ``vehicle``.

A drop-in for the ROTV FMU (same connectors and units, SI) that runs the hand-written
A(U), B(U) of the paper's reference implementation as the plant, in its degree units,
converted once at the boundary (:mod:`seavis_core.reference_plant`, docs/MODEL.md).
"""

from seavis_resources import use_own_copy

use_own_copy(__file__)  # this FMU's seavis_core and kit, not another FMU's (seavis_resources.py)

from seavis_slavekit import SeaVisSlave

from seavis_core.reference_plant import HEAVE_INERTIA, PITCH_INERTIA, ROLL_INERTIA, ReferencePlant
from seavis_core.vehicle_connectors import INPUTS as VEHICLE_INPUTS
from seavis_core.vehicle_connectors import OUTPUTS as VEHICLE_OUTPUTS
from seavis_core.vehicle_connectors import with_descriptions

INPUTS = with_descriptions(
    VEHICLE_INPUTS,
    F_heave="disturbance heave force, positive down (divided by heave_inertia)",
    M_roll="disturbance roll moment, positive starboard down (divided by roll_inertia)",
    M_pitch="disturbance pitch moment, positive nose up (divided by pitch_inertia)")
OUTPUTS = with_descriptions(
    VEHICLE_OUTPUTS,
    w="body-frame heave velocity (linearised kinematics: z_dot + U theta)",
    a_z="heave acceleration (second derivative of the depth in this linear model)")

class ROTVReference(SeaVisSlave):
    """The reference's linear plant x' = A(U) x + B(U) delta (degree units inside), RK4, SI connectors."""

    description = ("SeaVis reference plant: the paper's reference implementation's hand-written linear model "
                   "A(U), B(U) run as the plant, in its degree units (not physics; docs/MODEL.md), its roll and pitch "
                   "rows as written or as the reference simulated them (angular_rows); fixed-step RK4")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameter("x0", "m", "initial along-track position", 5.0)
        self.add_parameter("z0", "m", "initial depth", 28.84)
        self.add_parameter("heave_inertia", "kg", "turns the disturbance force F_heave into an acceleration "
                                                  "(m + Z_wdot)", HEAVE_INERTIA)
        self.add_parameter("roll_inertia", "kg.m2", "turns the disturbance moment M_roll into an angular "
                                                    "acceleration (I_x + K_pdot)", ROLL_INERTIA)
        self.add_parameter("pitch_inertia", "kg.m2", "turns the disturbance moment M_pitch into an angular "
                                                     "acceleration (I_y + M_qdot)", PITCH_INERTIA)
        self.add_string_parameter("angular_rows", "how the roll and pitch acceleration rows are read: 'as written' "
                                                  "(deg/s2, the rows as printed) or 'as simulated' (x 180/pi: the "
                                                  "reference's simulator read them as rad/s2; docs/MODEL.md)",
                                  "as written")
        self.add_boolean_parameter("stationary", "true: the vehicle does not move along track (x stays x0); U "
                                                 "then enters only A(U), B(U) (the reference's gain-scheduling "
                                                 "test)", False)
        for name, unit, description in INPUTS:
            self.add_input(name, unit, description)
        for name, unit, description in OUTPUTS:
            self.add_output(name, unit, description)
        self.x, self.z = self.x0, self.z0
        self.plant = None

    def build_core(self):
        self.plant = ReferencePlant(self.x0, self.z0, self.heave_inertia, self.roll_inertia, self.pitch_inertia,
                                    self.angular_rows, bool(self.stationary))
        self._take_inputs()
        self._publish()

    def _take_inputs(self):
        self.plant.set_inputs(self.U, self.delta_port, self.delta_stbd, self.delta_tail,
                              (self.F_heave, self.M_roll, self.M_pitch),
                              (self.a_heave, self.alpha_roll, self.alpha_pitch))

    def _publish(self):
        out = self.plant.outputs()
        (self.x, self.z, self.z_dot, self.w, self.phi, self.theta, self.p, self.q,
         self.a_z) = (out["x"], out["z"], out["z_dot"], out["w"], out["phi"], out["theta"], out["p"], out["q"],
                      out["a_z"])

    def do_step(self, current_time, step_size):
        self._take_inputs()
        self.plant.step(step_size)
        self._publish()  # the inputs are still those of this step
        return True
