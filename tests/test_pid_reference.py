"""The PID on the reference plant, in the reference's structure: units, the reference's own gains, our design."""

import numpy as np
import pytest

from seavis_core.pid import PIDController
from seavis_core.units import DEG
from seavis_design import pid_reference_design as prd


def test_the_table_folds_the_degree_units_into_si_and_gives_the_references_flaps():
    P, I, D = (39.0, 1.6, 94.0), (3.1, 0.0, 0.0), (10.9, 0.125, 0.6)
    table = prd.reference_structure_table([0.5, 5.0], [prd.REFERENCE_T_DEG] * 2, [P] * 2, [I] * 2, [D] * 2)
    c = PIDController(table)
    assert table["flap_loop_gain"] == 0.0 and "demand_limit" not in table  # no flap loop, no demand limit
    # 0.02 m too low, 1° roll, −0.1° pitch, rates 0.05 m/s (down), 0.5 and 1 °/s (inside the ±20° clamp).
    u = c.update(1.0, 0.02, 0.98, 0.05, 1.0 * DEG, -0.1 * DEG, 0.5 * DEG, 1.0 * DEG, 5.0, 1.0)
    # The reference: f = [P e_h + D ė_h, −(P φ + D φ̇), −(P θ + D θ̇)], e_h = 0.1 m, ė_h = −ḣ = ż; u = T f (deg).
    f = np.array([39.0 * 0.02 + 10.9 * 0.05, -(1.6 * 1.0 + 0.125 * 0.5), -(94.0 * -0.1 + 0.6 * 1.0)])
    np.testing.assert_allclose(np.array(u) / DEG, np.array(prd.REFERENCE_T_DEG) @ f, rtol=1e-12)


@pytest.mark.parametrize("U", (1.0, 3.0, 5.0))
def test_the_references_own_gains_do_not_hold_this_plant(U):
    """Their sampled linear loop (reference plant, servo lag, delay) is unstable (README: "they do not hold")."""
    gains = prd.REFERENCE_GAINS["5 m/s"]
    g = (gains["P"][0], gains["I"][0], gains["D"][0], gains["P"][1], gains["D"][1], gains["P"][2], gains["D"][2])
    assert prd.spectral_radius(U, g) > 1.005


@pytest.mark.parametrize("U", (0.5, 2.0, 5.0))
def test_the_designed_gains_give_a_stable_sampled_loop(U):
    point = prd.design_point(U)
    assert point["spectral_radius"] < 0.9999
    assert point["spectral_radius"] <= point["start_spectral_radius"]
