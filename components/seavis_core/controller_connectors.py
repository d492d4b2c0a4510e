"""The controller's FMU connectors (ICD instance ``controller``): name, SI unit and meaning of each.

The LQR and the PID FMU both declare these, so that one replaces the other in an SSP.
"""

#: Inputs, in the order the FMUs declare them.
INPUTS = (
    ("altitude_meas", "m", "measured height above the seabed (sonar)"),
    ("z_dot_meas", "m/s", "measured depth rate, positive down"),
    ("phi_meas", "rad", "measured roll angle, positive starboard down"),
    ("theta_meas", "rad", "measured pitch angle, positive nose up"),
    ("p_meas", "rad/s", "measured roll rate (used as phi_dot)"),
    ("q_meas", "rad/s", "measured pitch rate (used as theta_dot)"),
    ("U", "m/s", "flow speed along the body x axis (scheduling variable)"),
    ("altitude_ref", "m", "wanted height above the seabed"),
    ("delta_port_meas", "rad", "measured port flap deflection (Hall sensor), trailing edge up positive; "
                         "used only with flap_angle_source = 'sensors' (not an ICD connector)"),
    ("delta_stbd_meas", "rad", "measured starboard flap deflection (Hall sensor), trailing edge up positive; "
                         "used only with flap_angle_source = 'sensors' (not an ICD connector)"),
    ("delta_tail_meas", "rad", "measured tail elevator deflection (Hall sensor), trailing edge up positive; "
                         "used only with flap_angle_source = 'sensors' (not an ICD connector)"),
)
#: Outputs.
OUTPUTS = (
    ("u_port", "rad", "commanded port flap deflection, trailing edge up positive, saturated"),
    ("u_stbd", "rad", "commanded starboard flap deflection, trailing edge up positive, saturated"),
    ("u_tail", "rad", "commanded tail elevator deflection, trailing edge up positive, saturated"),
)
