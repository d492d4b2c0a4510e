"""The reference's own controllers as its scripts ran them: the per-bin LQR and the reference PID (cores and tables).

The numbers are the scripts' (shared/reference/README.md, "Controllers"); the tests hold the cores to the
scripts' arithmetic step by step, the bins to their edges and the tables to what they were designed on.
"""

import math

import control
import numpy as np
import pytest

from seavis_core.environment import EnvironmentModel, EnvironmentParameters
from seavis_core.errors import ParameterError
from seavis_core.controller_parameters import LQRParameters, PIDParameters
from seavis_core.controller_steps import speed_bin
from seavis_core.paper_lqr import PaperLQRController
from seavis_core.reference_pid import ReferencePIDController
from seavis_core.reference_plant import reference_matrices
from seavis_core.units import DEG
from seavis_design.paper_lqr_design import paper_gain_table
from seavis_design.reference_script import (BIN_EDGES, FINAL_SCRIPT_WEIGHTS, GAIN_SCHEDULING_SCRIPT_WEIGHTS,
                                            reference_pid_table, script_lqr_gains)

T_C = 0.02


@pytest.fixture(scope="module")
def lqr_table():
    return paper_gain_table()


def _pid(**overrides):
    return ReferencePIDController(reference_pid_table(),
                                  PIDParameters(plant="reference", gains="reference_script", **overrides).validate())


def _step(core, t, altitude=1.0, phi_deg=0.0, theta_deg=0.0, U=5.0):
    return list(core.update(t, T_C, altitude, 0.0, phi_deg * DEG, theta_deg * DEG, 0.0, 0.0, U, 1.0))


# -- speed bins ----------------------------------------------------------------------------
@pytest.mark.parametrize("U, index", [(0.0, 0), (0.7499, 0), (0.75, 1), (1.2499, 1), (1.25, 2), (4.7499, 8),
                                      (4.75, 9), (5.0, 9), (50.0, 9)])
def test_a_speed_belongs_to_the_bin_whose_lower_edge_it_reaches(U, index):
    assert speed_bin(BIN_EDGES, U) == index


# -- the reference PID -----------------------------------------------------------------------
def test_reference_pid_first_step_has_no_derivative_and_adds_the_error_once():
    core = _pid()
    # altitude 0.9 m: e_h = +0.1 m; pitch +0.5 deg: e_p = -0.5 deg; 5 m/s bin: P (39, 1.6, 94), I (3.1, 0, 0)
    command = _step(core, 1.0, altitude=0.9, theta_deg=0.5)
    f_h = 39.0 * 0.1 + 3.1 * 0.1 * T_C
    f_p = 94.0 * -0.5
    T = reference_pid_table()["T"]
    expected = [(T[j][0] * f_h + T[j][2] * f_p) * DEG for j in range(3)]
    assert command == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert core.sums == pytest.approx([0.1, 0.0, -0.5])


def test_reference_pid_derivative_is_the_change_over_one_period_divided_by_0_02_s():
    core = _pid()
    _step(core, 1.0, altitude=0.9)
    command = _step(core, 1.02, altitude=0.95)  # e_h 0.1 -> 0.05
    f_h = 39.0 * 0.05 + 3.1 * (0.1 + 0.05) * T_C + 10.9 * (0.05 - 0.1) / T_C
    T = reference_pid_table()["T"]
    assert command == pytest.approx([T[j][0] * f_h * DEG for j in range(3)], rel=1e-12)


def test_reference_pid_integral_resets_after_adding_the_error_that_changed_sign():
    core = _pid()
    _step(core, 1.0, altitude=0.9)
    _step(core, 1.02, altitude=0.8)
    assert core.sums[0] == pytest.approx(0.3)
    _step(core, 1.04, altitude=1.1)  # e_h -0.1: opposite sign, so the sum restarts at 0 (not at -0.1)
    assert core.sums[0] == 0.0
    _step(core, 1.06, altitude=1.05)  # same sign again: the error is added
    assert core.sums[0] == pytest.approx(-0.05)


def test_reference_pid_error_of_zero_does_not_reset():
    core = _pid()
    _step(core, 1.0, altitude=0.9)
    _step(core, 1.02, altitude=1.0)  # e_h exactly 0: neither sign, no reset
    assert core.sums[0] == pytest.approx(0.1)


def test_reference_pid_gains_are_piecewise_constant_over_the_bins():
    low, high = _pid(), _pid()
    below = _step(low, 1.0, altitude=0.9, U=4.7499)  # the 4.5 m/s bin: P 25, I 0
    at = _step(high, 1.0, altitude=0.9, U=4.75)  # the 5 m/s bin: P 39, I 3.1
    T = reference_pid_table()["T"]
    assert below[0] == pytest.approx(T[0][0] * 25.0 * 0.1 * DEG, rel=1e-12)
    assert at[0] == pytest.approx(T[0][0] * (39.0 * 0.1 + 3.1 * 0.1 * T_C) * DEG, rel=1e-12)


def test_reference_pid_saturates_at_the_flap_limit_and_waits_for_its_start():
    core = _pid()
    assert _step(core, 0.98, altitude=0.0) == [0.0, 0.0, 0.0] and not core.active
    command = _step(core, 1.0, altitude=0.0, theta_deg=5.0)  # e_h 1 m, e_p -5 deg: far beyond 20 deg
    assert core.active and max(abs(c) for c in command) == pytest.approx(20.0 * DEG, rel=1e-15)
    assert max(abs(u) for u in core.unsaturated) > 20.0 * DEG


def test_reference_script_gains_need_the_reference_plant():
    with pytest.raises(ParameterError) as info:
        PIDParameters(plant="physical", gains="reference_script").validate()
    assert info.value.name == "gains" and "plant = 'reference'" in str(info.value)
    with pytest.raises(ParameterError) as info:
        PIDParameters(gains="script").validate()
    assert info.value.name == "gains" and "'tuned', 'reference_script'" in str(info.value)


# -- the reference's per-bin LQR ----------------------------------------------------------------
def test_final_script_gains_are_designed_at_5_m_s_and_gain_scheduling_at_2_m_s(lqr_table):
    tables = lqr_table["script_designs"]["tables"]
    for name, weights, speed in (("final_script", FINAL_SCRIPT_WEIGHTS, 5.0),
                                 ("gain_scheduling_script", GAIN_SCHEDULING_SCRIPT_WEIGHTS, 2.0)):
        A, B = (np.array(m) for m in reference_matrices(speed))
        K3 = np.asarray(control.lqr(A, B, np.diag(weights[3][0]), np.diag(weights[3][1]))[0])
        assert tables[name]["design_speed"] == speed
        assert np.array(tables[name]["K"][3]) == pytest.approx(K3, rel=1e-12)
        assert len(tables[name]["K"]) == len(BIN_EDGES) + 1


def test_final_script_5_m_s_bin_is_the_papers_printed_pair(lqr_table):
    """Its 5 m/s bin holds the paper's Q and R, designed at 5 m/s: the same K as the paper's text at 5 m/s."""
    assert FINAL_SCRIPT_WEIGHTS[-1] == ((500, 30, 20, 10, 50, 30), (11.0, 11.0, 19.0))
    K_script = np.array(lqr_table["script_designs"]["tables"]["final_script"]["K"][-1])
    K_text = np.array(lqr_table["designs"]["reference"]["K"][lqr_table["speeds"].index(5.0)])
    assert K_script == pytest.approx(K_text, rel=1e-12)


def test_script_lqr_holds_its_bin_while_the_text_interpolates(lqr_table):
    def command(paper_gains, U):
        core = PaperLQRController(lqr_table, LQRParameters(design="paper", design_model="reference",
                                                            paper_gains=paper_gains))
        return list(core.update(1.0, T_C, 0.9, 0.01, 0.002, 0.003, 0.001, -0.002, U, 1.0))
    assert command("final_script", 4.8) == command("final_script", 4.99) == command("text", 5.0)
    assert command("text", 4.8) != command("text", 5.0)
    K = np.array(script_lqr_gains(FINAL_SCRIPT_WEIGHTS, 5.0)[8])  # U = 4.7 m/s: the 4.5 m/s bin
    x = np.array([0.9 - 1.0, -0.01, 0.002 / DEG, 0.001 / DEG, 0.003 / DEG, -0.002 / DEG])
    assert command("final_script", 4.7) == pytest.approx(list(-K @ x * DEG), rel=1e-9)


@pytest.mark.parametrize("overrides, message", [
    ({"design": "paper", "design_model": "physical", "paper_gains": "final_script"}, "design_model = 'reference'"),
    ({"paper_gains": "gain_scheduling_script"}, "design = 'paper'"),
    ({"design": "paper", "design_model": "reference", "paper_gains": "scripts"}, "'text', 'final_script'"),
])
def test_script_lqr_gains_are_refused_off_the_reference_design(overrides, message):
    with pytest.raises(ParameterError) as info:
        LQRParameters(**overrides).validate()
    assert info.value.name == "paper_gains" and message in str(info.value)


def test_angles_in_the_tables_are_the_scripts_degrees():
    table = reference_pid_table()
    assert table["P"][-1] == [39.0, 1.6, 94.0] and table["I"][-1] == [3.1, 0.0, 0.0]
    assert table["D"][-1] == [10.9, 0.125, 0.6] and table["control_period"] == T_C
    assert table["T"][2] == [-0.014, 0.0, 0.165] and table["flap_limit_deg"] == 20.0
    assert math.isclose(20.0 * DEG, PIDParameters().flap_limit)


# -- the final script's disturbance scaling ----------------------------------------------------
def test_final_script_reading_scales_the_same_draws_by_the_scripts_gains():
    common = dict(disturbance_sigma=0.4, disturbance_hold=1.0, disturbance_x_start=0.0, seed=3.0)
    script = EnvironmentModel(EnvironmentParameters(disturbance_reading="final_script", **common))
    paper = EnvironmentModel(EnvironmentParameters(disturbance_reading="acceleration", **common))
    for t in (0.5, 1.5, 7.25):
        s, p = script.outputs(t, 60.0), paper.outputs(t, 60.0)
        assert s[3:6] == (0.0, 0.0, 0.0)
        draws = [p[6] / (2.0 * 0.4), p[7] / (15.0 * DEG * 0.4), p[8] / (5.0 * DEG * 0.4)]
        assert list(s[6:9]) == pytest.approx([0.5 * 0.4 * draws[0], 10.0 * DEG * 0.4 * draws[1],
                                              5.0 * DEG * 0.4 * draws[2]], rel=1e-12)
    assert script.outputs(0.5, 60.0)[6:9] != script.outputs(1.5, 60.0)[6:9]  # a new draw every second
