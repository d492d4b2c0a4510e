"""The vehicle's FMU connectors (ICD instance ``vehicle``): name, SI unit and meaning of each.

Every plant FMU (the nonlinear ROTV, the reference's linear plant) declares
these, so one replaces the other in an SSP; a plant says where a connector
means something particular to it with :func:`with_descriptions`.
"""

INPUTS = (
    ("delta_port", "rad", "actual port flap deflection u1, trailing edge up positive"),
    ("delta_stbd", "rad", "actual starboard flap deflection u2, trailing edge up positive"),
    ("delta_tail", "rad", "actual tail elevator deflection u3, trailing edge up positive"),
    ("U", "m/s", "flow speed along the body x axis (tow speed)"),
    ("F_heave", "N", "disturbance heave force, positive down"),
    ("M_roll", "N.m", "disturbance roll moment, positive starboard down"),
    ("M_pitch", "N.m", "disturbance pitch moment, positive nose up"),
    ("a_heave", "m/s2", "disturbance heave acceleration, positive down (added to the heave acceleration)"),
    ("alpha_roll", "rad/s2", "disturbance roll angular acceleration, positive starboard down"),
    ("alpha_pitch", "rad/s2", "disturbance pitch angular acceleration, positive nose up"),
)
OUTPUTS = (
    ("x", "m", "along-track position"),
    ("z", "m", "depth of the centre of mass, positive down"),
    ("z_dot", "m/s", "depth rate"),
    ("w", "m/s", "body-frame heave velocity"),
    ("phi", "rad", "roll angle, positive starboard down"),
    ("theta", "rad", "pitch angle, positive nose up"),
    ("p", "rad/s", "roll rate"),
    ("q", "rad/s", "pitch rate"),
    ("a_z", "m/s2", "body-frame heave acceleration felt by an IMU (gravity excluded)"),
)


def with_descriptions(connectors, **descriptions):
    """``connectors`` with the descriptions of the named ones replaced (names and units never change)."""
    unknown = set(descriptions) - {name for name, _, _ in connectors}
    if unknown:
        raise KeyError(f"no such connectors: {sorted(unknown)}")
    return tuple((name, unit, descriptions.get(name, text)) for name, unit, text in connectors)
