"""Where a controller takes the flap angles it feeds back: its own servo model, or the Hall sensors.

Both controllers feed back the actual flap deflections (the LQR's servo states,
the PID's flap-angle loop; docs/CONTROLLERS.md). The ICD gives the controller
no flap-angle input, so by default (``flap_angle_source = "model"``) each
controller predicts them with its own copy of the project's servo model
(:class:`seavis_core.servo.ServoBank`, default data) driven by its own
commands. Under the project's Jacobi master the servos act, during the
controller step ``[t_k, t_k + dt)``, on the command the controller computed
one step earlier (orchestrator/algorithm/reference.py), and the copy does the same; with
the default servo data it then reproduces the Servos FMU's deflections exactly.

``flap_angle_source = "sensors"`` uses the optional inputs ``delta_*_meas``
instead (connect them to ``sensors.delta_*_meas``): the choice on hardware, or
with servos whose data differ from the defaults.
"""

from typing import Any, Optional

from .errors import ParameterError
from .servo import ServoBank

#: Accepted values of the controllers' ``flap_angle_source`` parameter.
FLAP_ANGLE_SOURCES = ("model", "sensors")


def check_flap_angle_source(value: object) -> None:
    """Raise :class:`~seavis_core.errors.ParameterError` unless ``value`` is a known source."""
    if value not in FLAP_ANGLE_SOURCES:
        raise ParameterError("flap_angle_source", f"must be one of {', '.join(map(repr, FLAP_ANGLE_SOURCES))}, "
                                                  f"got {value!r}")


class FlapAngleModel:
    """The controller's copy of the three servos, driven by the controller's own commands.

    Attributes
    ----------
    servos : ServoBank
        The copy; ``servos.angles`` are the predicted deflections [rad].
    """

    def __init__(self) -> None:
        self.servos = ServoBank()

    def begin(self, previous_command: list[float]) -> list[float]:
        """Predicted deflections at the start of this controller step [rad].

        ``previous_command`` (the controller's last output, [rad]) is what the
        servos act on during this step; :meth:`end` integrates it.
        """
        self.servos.commands[:] = previous_command
        return self.servos.angles

    def end(self, time: float, dt: float) -> None:
        """Advance the copy over the step ``[time, time + dt)``."""
        self.servos.step(dt, time)


def flap_angle_model(source: str) -> Optional[FlapAngleModel]:
    """The ``flap_model`` of a controller core for ``flap_angle_source`` ``source`` (validated by the parameters).

    A :class:`FlapAngleModel` for ``"model"``, None for ``"sensors"`` (see :func:`control_step`).
    """
    return FlapAngleModel() if source == "model" else None


def control_step(core: Any, time: float, dt: float, altitude: float, z_dot: float, phi: float, theta: float,
                 p: float, q: float, U: float, altitude_ref: float,
                 delta_port: float, delta_stbd: float, delta_tail: float) -> list[float]:
    """One step of a controller core's control law, fed the flap angles its ``flap_angle_source`` names.

    The ``update`` of both cores (LQR and PID): ``core._control`` with the measured flap angles
    (``delta_*``, ``"sensors"``), or with those its :attr:`flap_model` predicts from ``core.command``,
    its previous output (``"model"``), which then advances over the step. A function rather than
    a base class: each core module is compiled with mypyc as its own group, and a compiled class
    cannot subclass a class of another group.

    Returns
    -------
    list of float
        The core's ``command``, ``[u_port, u_stbd, u_tail]`` [rad].
    """
    model = core.flap_model
    if model is None:
        return core._control(time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref,
                             delta_port, delta_stbd, delta_tail)
    delta_port, delta_stbd, delta_tail = model.begin(core.command)
    command = core._control(time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref,
                            delta_port, delta_stbd, delta_tail)
    model.end(time, dt)
    return command
