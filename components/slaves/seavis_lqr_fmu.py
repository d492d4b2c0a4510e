"""LQR FMU: the cascaded gain-scheduled LQR (default) or the paper's LQR as written (``design``), ICD ``controller``."""

from seavis_resources import use_own_copy

use_own_copy(__file__)  # this FMU's seavis_core and kit, not another FMU's (seavis_resources.py)

from seavis_slavekit import ControllerSlave

from seavis_core.controller_connectors import INPUTS, OUTPUTS
from seavis_core.controller_parameters import LQRParameters
from seavis_core.lqr_designs import lqr_controller


class LQR(ControllerSlave):
    """Scheduled LQR (paper Sec. IV); gains from the build-time tables ``resources/lqr_gains.json`` (cascaded)
    and ``resources/paper_lqr_gains.json`` (the paper's as written)."""

    description = ("SeaVis gain-scheduled LQR (paper Sec. IV): inner discrete LQR with the paper's Q, R on the "
                   "vehicle, servo and command delay, fed back the flap angles of its own servo model (or the Hall "
                   "sensors, flap_angle_source); outer altitude PI with seabed-rate feedforward giving the "
                   "depth-rate/pitch reference; conditional-integration anti-windup; gains interpolated in U; 50 Hz. "
                   "design = 'paper': the paper's LQR as written, u = -K(U)(x - x_ref) in degree units, K from "
                   "the continuous LQR on design_model's A(U), B(U), clamped at flap_limit, no integrator")
    parameters_class = LQRParameters
    make_controller = staticmethod(lqr_controller)
    inputs, outputs = INPUTS, OUTPUTS
    icd_period = 0.02  # s: the ICD's 50 Hz, the default of sample_period (the controller keeps its own rate)

    # Defined in this script, not only in the base: pythonfmu 0.7 releases one reference to this script's
    # globals at every instantiation that it never took (docs/INTEROP.md, section 0); the functions a script
    # defines hold them, and a script without any loses its globals at the second instance in a process.
    def do_step(self, current_time, step_size):
        return super().do_step(current_time, step_size)
