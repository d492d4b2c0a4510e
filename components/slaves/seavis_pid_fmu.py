"""PID FMU: gain-scheduled PID baseline (paper Sec. V), ICD instance ``controller``."""

import os
import sys

# pythonfmu runs every FMU in one interpreter: import this FMU's own copy of the
# shared modules, never one left by another FMU (possibly deleted or another version).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
for _module in [m for m in sys.modules if m.split(".")[0] in ("seavis_core", "seavis_slavekit")]:
    del sys.modules[_module]

from seavis_slavekit import SeaVisSlave

from seavis_core.lqr import CONTROLLER_INPUTS, CONTROLLER_OUTPUTS
from seavis_core.pid import TABLE_FILE, PIDController, PIDParameters, load_pid_table


class PID(SeaVisSlave):
    """Scheduled PID baseline; gains and allocation from the build-time table ``resources/pid_gains.json``."""

    description = ("SeaVis gain-scheduled PID baseline (paper Sec. V): altitude, roll and pitch PID with "
                   "integrator reset on error sign change, flap allocation from the model's control "
                   "effectiveness, flap-angle loop (flap angles from its own servo model or the Hall sensors, "
                   "flap_angle_source), gains interpolated in U; 50 Hz")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(PIDParameters)
        for name, unit, description in CONTROLLER_INPUTS:
            self.add_input(name, unit, description)
        for name, unit, description in CONTROLLER_OUTPUTS:
            self.add_output(name, unit, description, discrete=True)
        self.controller = None

    def build_core(self):
        params = self.parameter_values(PIDParameters)
        table = load_pid_table(os.path.join(self.resources, TABLE_FILE))
        self.controller = PIDController(table, params)

    def do_step(self, current_time, step_size):
        self.u_port, self.u_stbd, self.u_tail = self.controller.update(
            current_time, step_size, self.altitude_meas, self.z_dot_meas, self.phi_meas, self.theta_meas,
            self.p_meas, self.q_meas, self.U, self.altitude_ref,
            self.delta_port_meas, self.delta_stbd_meas, self.delta_tail_meas)
        return True
