"""Where a controller takes the flap angles it feeds back: its own servo model, or the Hall sensors.

Both controllers feed back the actual flap deflections (the LQR's servo states,
the PID's flap-angle loop; docs/CONTROLLERS.md). The ICD gives the controller
no flap-angle input, so by default (``flap_angle_source = "model"``) each
controller predicts them with its own copy of the project's servo model
(:class:`seavis_core.servo.ServoBank`, default data) driven by its own
commands. Under the project's Jacobi master the servos act, during the
controller step ``[t_k, t_k + dt)``, on the command the controller computed
one step earlier (orchestrator/algorithm.py), and the copy does the same; with
the default servo data it then reproduces the Servos FMU's deflections exactly.

``flap_angle_source = "sensors"`` uses the optional inputs ``delta_*_meas``
instead (connect them to ``sensors.delta_*_meas``): the choice on hardware, or
with servos whose data differ from the defaults.
"""

from .errors import ParameterError
from .servo import ServoBank

#: Accepted values of the controllers' ``flap_angle_source`` parameter.
FLAP_ANGLE_SOURCES = ("model", "sensors")


def check_flap_angle_source(value):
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

    def __init__(self):
        self.servos = ServoBank()

    def begin(self, previous_command):
        """Predicted deflections at the start of this controller step [rad].

        ``previous_command`` (the controller's last output, [rad]) is what the
        servos act on during this step; :meth:`end` integrates it.
        """
        self.servos.commands[:] = previous_command
        return self.servos.angles

    def end(self, time, dt):
        """Advance the copy over the step ``[time, time + dt)``."""
        self.servos.step(dt, time)


class FlapFeedbackController:
    """Base of the LQR and PID cores: :meth:`update` supplies the flap angles their control law feeds back.

    Subclasses set ``flap_model`` (a :class:`FlapAngleModel`, or None for
    ``flap_angle_source = "sensors"``) and ``command`` (their last output), and
    implement ``_control`` with the arguments of :meth:`update`.
    """

    flap_model = None
    command = None

    def _use_flap_angle_source(self, source):
        """Set :attr:`flap_model` for ``flap_angle_source`` ``source`` (validated by the parameters)."""
        self.flap_model = FlapAngleModel() if source == "model" else None

    def update(self, time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref,
               delta_port=0.0, delta_stbd=0.0, delta_tail=0.0):
        """Commanded deflections for the step ``[time, time + dt)``.

        Parameters
        ----------
        time, dt : float
            Start of the step and its length [s].
        altitude, z_dot : float
            Measured height above the seabed [m] and depth rate [m/s].
        phi, theta, p, q : float
            Measured roll and pitch [rad] and body rates [rad/s].
        U : float
            Flow speed [m/s].
        altitude_ref : float
            Wanted height above the seabed [m].
        delta_port, delta_stbd, delta_tail : float, optional
            Measured flap angles [rad] (Hall sensors); used only with
            ``flap_angle_source = "sensors"``.

        Returns
        -------
        list of float
            ``[u_port, u_stbd, u_tail]`` [rad], saturated (the :attr:`command` list).
        """
        model = self.flap_model
        if model is None:
            return self._control(time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref,
                                 delta_port, delta_stbd, delta_tail)
        delta = model.begin(self.command)
        command = self._control(time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref, *delta)
        model.end(time, dt)
        return command
