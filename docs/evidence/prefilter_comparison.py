"""The LQR's reference prefilter: ledges course with the default sensor noise (docs/CONTROLLERS.md, section 4).

Designs the gain table with the shipped prefilter bandwidth, or with the one
given (e.g. 16 for the previous value), and runs the plain-Python closed loop
(``seavis_design.closed_loop.simulate_ledges``, noisy sensors, seed 0, 25 s):
flap travel, tracking, recovery after the ledge, command rates on the plateau.

Run: .venv/bin/python docs/evidence/prefilter_comparison.py [BANDWIDTH_RAD_PER_S]
"""
import sys, math
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "components"))
from seavis_design import lqr_design as L, closed_loop as CL
from seavis_core.lqr import LQRController
from seavis_core.sensors import SensorSuite, SensorParameters
D = 180 / math.pi
bw = float(sys.argv[1]) if len(sys.argv) > 1 else None
if bw: L.PREFILTER_BANDWIDTH = bw
table = L.gain_table()
r = CL.simulate_ledges(LQRController(table), duration=25.0, sensors=SensorSuite(SensorParameters(seed=0.0)))
e = r.altitude_error; x = r.x; t = r.time
tv = np.sum(np.abs(np.diff(r.delta, axis=0)), axis=0)
led = (x >= 69.3) & (x < 74.35)
w = (x >= 55) & (x < 69.2); dur = t[w][-1] - t[w][0]
crate = np.sum(np.abs(np.diff(r.command[w], axis=0)), axis=0) * D / dur
tf = np.interp(74.3, x, t); tu = np.interp(110.0, x, t)
def settle(band):
    out = np.nonzero((t >= tf) & (t < tu) & (np.abs(e) > band))[0]; return t[out[-1] + 1] - tf
seg = CL.segment_metrics(r)
print('bw %.3f kp5 %.3f ki5 %.3f wc5 %.3f' % (table['prefilter_bandwidth'], table['k_p'][-1], table['k_i'][-1], table['crossover'][-1]))
print('flap TV rad', tv.round(3), 'sum %.3f' % tv.sum(), ' slope x20-43 max|e| %.4f' % np.abs(e[(x >= 20) & (x < 43)]).max(),
      ' ledge peak %.3f' % np.abs(e[led]).max(), ' recovery 5cm %.2f 2cm %.2f' % (settle(0.05), settle(0.02)),
      ' plateau 55-69 max|e| %.4f' % np.abs(e[w]).max(), ' cmd rate flat', crate.round(1), ' max|delta| %.2f' % (np.abs(r.delta).max() * D),
      ' max|theta| %.2f' % (np.abs(r.theta[t >= 1]).max() * D))
for a, b in ((7.5, 11.6), (43.1, 69.2), (55, 69.2), (90, 110)):
    m = (x >= a) & (x < b)
    print('flat %g-%g delta TV sum %.3f rad' % (a, b, np.sum(np.abs(np.diff(r.delta[m], axis=0)))))
print('command TV sum %.2f rad' % np.sum(np.abs(np.diff(r.command, axis=0))))
r2 = CL.simulate_ledges(LQRController(table), duration=21.0, sensors=SensorSuite(SensorParameters(seed=0.0)))
print('21 s delta TV sum %.3f' % np.sum(np.abs(np.diff(r2.delta, axis=0))))
