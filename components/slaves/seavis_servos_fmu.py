"""Servos FMU: the three flap servos with inner PWM loop and dead zone, ICD instance ``servos``."""

from seavis_resources import use_own_copy

use_own_copy(__file__)  # this FMU's seavis_core and kit, not another FMU's (seavis_resources.py)

from seavis_slavekit import SeaVisSlave

from seavis_core.servo import FLAP_NAMES, ServoBank, ServoParameters

FLAP_DESCRIPTIONS = {"port": "port flap", "stbd": "starboard flap", "tail": "tail elevator"}


class Servos(SeaVisSlave):
    """Three identical flap servos (port, starboard, tail), see :mod:`seavis_core.servo`."""

    description = ("SeaVis flap servos: 50 Hz inner P loop on PWM duty, static-friction dead zone "
                   "with duty remap, rate law from the hardware (paper Sec. III-B)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(ServoParameters)
        for flap in FLAP_NAMES:
            self.add_input(f"u_{flap}", "rad",
                           f"commanded {FLAP_DESCRIPTIONS[flap]} deflection, trailing edge up positive")
        for flap in FLAP_NAMES:
            self.add_output(f"delta_{flap}", "rad",
                            f"actual {FLAP_DESCRIPTIONS[flap]} deflection, trailing edge up positive")
        for flap in FLAP_NAMES:
            self.add_output(f"pwm_{flap}", "%",
                            f"applied (dead-zone remapped) PWM duty of the {FLAP_DESCRIPTIONS[flap]} servo, "
                            "signed, held between 50 Hz updates")
        self.bank = None

    def build_core(self):
        params = self.parameter_values(ServoParameters)
        self.bank = ServoBank(params)
        self._publish()

    def _publish(self):
        self.delta_port, self.delta_stbd, self.delta_tail = self.bank.angles
        self.pwm_port, self.pwm_stbd, self.pwm_tail = self.bank.duties

    def do_step(self, current_time, step_size):
        bank = self.bank
        bank.commands[0] = self.u_port
        bank.commands[1] = self.u_stbd
        bank.commands[2] = self.u_tail
        bank.step(step_size, current_time)
        self._publish()
        return True
