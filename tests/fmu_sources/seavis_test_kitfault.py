"""Test FMU ``KitFault``: built on the project's slave kit; do_step raises at ``fail_at``.

Shows that an exception in one of our slaves reaches the master's log with its
message (the kit catches it and returns fmi2Error instead of pythonfmu's
message-less fmi2Fatal).
"""

from seavis_resources import use_own_copy

use_own_copy(__file__)  # the kit's import header (components/slaves/seavis_resources.py), as every slave script

from seavis_slavekit import SeaVisSlave  # noqa: E402


class KitFault(SeaVisSlave):
    description = "Raises in do_step at fail_at (test FMU on the SeaVis slave kit)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameter("fail_at", "s", "time of the failure", 0.5)
        self.add_input("u", "m", "input")
        self.add_output("y", "m", "copy of the input")

    def build_core(self):
        pass

    def do_step(self, current_time, step_size):
        if current_time + 1e-12 >= self.fail_at:
            raise ZeroDivisionError("deliberate failure inside the model")
        self.y = self.u
        return True
