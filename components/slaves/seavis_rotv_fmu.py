"""ROTV FMU: the SeaVis 3-DOF (heave, roll, pitch) dynamics, ICD instance ``vehicle``."""

from seavis_resources import use_own_copy

use_own_copy(__file__)  # this FMU's seavis_core and kit, not another FMU's (seavis_resources.py)

from seavis_slavekit import SeaVisSlave

from seavis_core.errors import ParameterError
from seavis_core.vehicle import VehicleModel, VehicleParameters
from seavis_core.vehicle_connectors import INPUTS, OUTPUTS


class ROTV(SeaVisSlave):
    """SeaVis remotely operated towed vehicle: nonlinear heave/roll/pitch model (RK4)."""

    description = "SeaVis ROTV 3-DOF dynamics (heave, roll, pitch), paper Sec. III-A; fixed-step RK4"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(VehicleParameters)
        self.add_parameter("rk4_substeps", "1", "RK4 sub-steps per communication step (whole number >= 1)", 1.0)
        self.add_parameter("x0", "m", "initial along-track position", 5.0)
        self.add_parameter("z0", "m", "initial depth", 28.84)
        for name, unit, description in INPUTS:
            self.add_input(name, unit, description)
        for name, unit, description in OUTPUTS:
            self.add_output(name, unit, description)
        self.x, self.z = self.x0, self.z0
        self.model = None

    def build_core(self):
        params = self.parameter_values(VehicleParameters)
        substeps = self.rk4_substeps
        if int(substeps) != substeps or substeps < 1:
            raise ParameterError("rk4_substeps", f"must be a whole number >= 1, got {substeps!r}")
        self.model = VehicleModel(params, substeps=int(substeps), x0=self.x0, depth0=self.z0)
        self._publish()

    def _inputs(self):
        forces = self.model.disturbance_forces(self.F_heave, self.M_roll, self.M_pitch,
                                               self.a_heave, self.alpha_roll, self.alpha_pitch)
        return [self.U, self.delta_port, self.delta_stbd, self.delta_tail, *forces]

    def _publish(self):
        self.model.inputs = self._inputs()
        self._publish_state()

    def _publish_state(self):
        model = self.model
        self.x, self.z, self.w, self.phi, self.p, self.theta, self.q = model.state
        self.z_dot, self.a_z = model.outputs()

    def do_step(self, current_time, step_size):
        model = self.model
        model.inputs = self._inputs()
        model.step(step_size)
        self._publish_state()  # the inputs are still those of this step
        return True
