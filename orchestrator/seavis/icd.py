"""The SeaVis interface contract (``shared/ICD.md``) as names: instances, connectors, result columns.

Every SeaVis module takes its instance and connector names from here, so a
renamed connector is one change. Result columns are ``instance.connector``.
"""

ENVIRONMENT, VEHICLE, SENSORS, CONTROLLER, SERVOS = "environment", "vehicle", "sensors", "controller", "servos"
INSTANCES = (ENVIRONMENT, VEHICLE, SENSORS, CONTROLLER, SERVOS)

#: Flap names, in the order of the controllers' command vector [port, starboard, tail].
FLAPS = ("port", "stbd", "tail")

TIME = "time"
ALTITUDE_REF = f"{ENVIRONMENT}.altitude_ref"
SEABED_DEPTH = f"{ENVIRONMENT}.seabed_depth"
TOW_SPEED = f"{ENVIRONMENT}.U"
X = f"{VEHICLE}.x"
DEPTH = f"{VEHICLE}.z"
ROLL = f"{VEHICLE}.phi"
PITCH = f"{VEHICLE}.theta"
ALTITUDE_MEAS = f"{SENSORS}.altitude_meas"


def deflection(flap):
    """Column of the actual deflection of ``flap`` [rad]."""
    return f"{SERVOS}.delta_{flap}"


def command(flap):
    """Column of the commanded deflection of ``flap`` [rad]."""
    return f"{CONTROLLER}.u_{flap}"


def duty(flap):
    """Column of the servo duty of ``flap`` [%]."""
    return f"{SERVOS}.pwm_{flap}"


#: Columns the SeaVis metrics and report need: a system whose results have them is a SeaVis system.
REQUIRED_COLUMNS = (ALTITUDE_REF, SEABED_DEPTH, X, DEPTH, ROLL, PITCH) + tuple(deflection(f) for f in FLAPS)

#: The trajectory other masters' results are compared on: position, depth, attitude, commands, deflections.
TRAJECTORY_COLUMNS = (X, DEPTH, PITCH, ROLL) + tuple(command(f) for f in FLAPS) + tuple(deflection(f) for f in FLAPS)

#: Disturbance generalised forces of the environment: heave force [N], roll and pitch moments [N·m].
DISTURBANCE_HEAVE = f"{ENVIRONMENT}.F_heave"
DISTURBANCE_ROLL = f"{ENVIRONMENT}.M_roll"
DISTURBANCE_PITCH = f"{ENVIRONMENT}.M_pitch"

#: Disturbance accelerations of the environment (the reference's reading of n): heave [m/s^2], roll and pitch
#: [rad/s^2]; zero in the force reading.
DISTURBANCE_ACCEL_HEAVE = f"{ENVIRONMENT}.a_heave"
DISTURBANCE_ACCEL_ROLL = f"{ENVIRONMENT}.alpha_roll"
DISTURBANCE_ACCEL_PITCH = f"{ENVIRONMENT}.alpha_pitch"
