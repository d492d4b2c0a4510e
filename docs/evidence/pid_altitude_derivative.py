"""The PID variant tried and not adopted: a derivative on the altitude channel (docs/CONTROLLERS.md, section 5).

Scans the altitude scale s (as ``pid_design.tune``: 13 geometric points over
its bracket) and a derivative time T_d (D = T_d·P on the measured depth rate),
keeps the pair whose 5 cm settling time of the tuning step is closest to the
LQR's, and runs the 0.5 m step at 2 m/s with it (pitch must stay within ±5°).

Run: .venv/bin/python docs/evidence/pid_altitude_derivative.py
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "components"))

from seavis_core.lqr import LQRController  # noqa: E402
from seavis_core.pid import PIDController  # noqa: E402
from seavis_core.units import DEG  # noqa: E402
from seavis_design import closed_loop as cl  # noqa: E402
from seavis_design import pid_design as pdz  # noqa: E402
from seavis_design.lqr_design import DEFAULT_SPEEDS, gain_table  # noqa: E402
from seavis_design.pid_tuning import PHYSICAL  # noqa: E402

DERIVATIVE_TIMES = (0.0, 0.1, 0.2, 0.3, 0.4)
SCALES = 13

target = PHYSICAL.measure(LQRController(gain_table())).settling_time
points = [pdz.design_point(float(U)) for U in DEFAULT_SPEEDS]
lo, hi = pdz.SCALE_BRACKET
best = None
for derivative_time in DERIVATIVE_TIMES:
    for k in range(SCALES):
        scale = lo * (hi / lo) ** (k / (SCALES - 1))
        table = pdz.pid_table(scale, DEFAULT_SPEEDS, points)
        for P, D in zip(table["P"], table["D"]):
            D[0] = derivative_time * P[0]
        settling = PHYSICAL.measure(PIDController(table)).settling_time
        if best is None or abs(settling - target) < abs(best[0] - target):
            best = (settling, scale, derivative_time, table)
settling, scale, derivative_time, table = best
r = cl.simulate(PIDController(table), 25.0, speed=cl.ramp_speed(2.0),
                altitude_ref=cl.step_reference(1.0, 5.0, 0.5), sensors=cl.exact_sensors())
print(f"LQR settles in {target:.3f} s; closest PID with an altitude derivative: {settling:.3f} s "
      f"(T_d = {derivative_time} s, s = {scale:.3f}); 0.5 m step at 2 m/s: max |pitch| "
      f"{np.max(np.abs(r.theta)) / DEG:.2f} deg")
