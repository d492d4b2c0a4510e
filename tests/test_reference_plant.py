"""The reference plant (ROTVReference.fmu): the reference implementation's linear model as written, SI outside.

Not physics (docs/MODEL.md, "The reference plant"): the tests hold the matrices to the README's rows, the
meaning of its states to the signs of A and B, the SI boundary to one conversion, and the FMU to the core.
The closed loop with the paper's LQR is in tests/test_paper_lqr.py.
"""

import math
import xml.etree.ElementTree as ET
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import build_fmus
from seavis_core.errors import ParameterError
from seavis_core.reference_plant import HEAVE_INERTIA, ReferencePlant, angular_row_factor, reference_matrices
from seavis_core.units import DEG, RAD_TO_DEG
from seavis_design.linearise import linearise

DT = 0.005
ROTV_INPUTS = {"delta_port", "delta_stbd", "delta_tail", "U", "F_heave", "M_roll", "M_pitch",
               "a_heave", "alpha_roll", "alpha_pitch"}
ROTV_OUTPUTS = {"x", "z", "z_dot", "w", "phi", "theta", "p", "q", "a_z"}


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return str(build_fmus.build("ROTVReference", tmp_path_factory.mktemp("rotvref_fmu")))


def test_matrices_are_the_readmes_rows_as_written():
    A, B = reference_matrices(2.0)
    assert A[1] == [0.0, -0.0344, 0.0, 0.0, 0.228 * 4.0, -0.252 * 2.0]
    assert A[3] == [0.0, -0.019 * 2.0, 0.0, -0.345, 0.000683 * 4.0, 0.000875]
    assert A[5] == [0.0, 2.81 * 2.0, 0.0, 0.000554, -0.101 * 4.0, -0.129]
    assert [A[0], A[2], A[4]] == [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
                                  [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]
    assert B[1] == [-0.0506 * 4.0, -0.0506 * 4.0, -0.0471 * 4.0]
    assert B[3] == [-0.195 * 4.0, 0.195 * 4.0, -0.000614 * 4.0]
    assert B[5] == [-0.00723 * 4.0, -0.00797 * 4.0, 0.0906 * 4.0]


def test_its_pitch_state_is_our_theta_nose_up():
    """The README's "−pitch" state climbs the vehicle when positive, as our θ does, at the same rate.

    Our physical linearisation (SI, z down) gives z̈ = −327 θ [m/s² per rad] at 5 m/s; the reference's
    ḧ = 0.228 U² ϑ [per deg] is 5.70 per deg = 326.6 per rad: the same coefficient and sign with h = −z, ϑ = θ.
    A tail deflection trailing edge up raises ϑ, as it raises our θ.
    """
    A, B = reference_matrices(5.0)
    A_phys, B_phys = linearise(5.0)
    assert A[1][4] * RAD_TO_DEG == pytest.approx(-A_phys[1, 4], rel=0.005)
    assert B[5][2] > 0.0 and B_phys[5, 2] > 0.0
    # Roll: a port flap trailing edge up rolls to port (φ < 0) in both.
    assert B[3][0] < 0.0 and B_phys[3, 0] < 0.0


def test_the_boundary_is_si_and_converted_once():
    plant = ReferencePlant(x0=5.0, depth0=28.84)
    out = plant.outputs()
    assert (out["x"], out["z"], out["z_dot"], out["theta"]) == (5.0, 28.84, 0.0, 0.0)
    plant.state = [5.0, -28.0, 0.1, 2.0, -3.0, 1.5, 0.5]
    plant.set_inputs(4.0, 0.0, 0.0, 0.0)
    out = plant.outputs()
    assert out["z"] == 28.0 and out["z_dot"] == -0.1
    assert out["phi"] == pytest.approx(2.0 * DEG) and out["p"] == pytest.approx(-3.0 * DEG)
    assert out["theta"] == pytest.approx(1.5 * DEG) and out["q"] == pytest.approx(0.5 * DEG)
    assert out["w"] == pytest.approx(-0.1 + 4.0 * 1.5 * DEG)  # ż = w − Uθ
    plant.set_inputs(4.0, 2.0 * DEG, -1.0 * DEG, 3.0 * DEG)
    assert plant.deflections_deg == pytest.approx([2.0, -1.0, 3.0])


def test_it_integrates_x_dot_equal_to_a_x_plus_b_delta():
    plant = ReferencePlant()
    plant.state = [0.0, 0.0, 0.05, 0.5, 0.0, -0.3, 0.2]
    plant.set_inputs(3.0, 1.0 * DEG, 2.0 * DEG, -1.0 * DEG)
    A, B = (np.array(m) for m in reference_matrices(3.0))
    x0 = np.array(plant.state[1:])
    plant.step(DT)
    exact = x0 + DT * (A @ x0 + B @ [1.0, 2.0, -1.0])  # first order; RK4 agrees to O(dt²)
    np.testing.assert_allclose(plant.state[1:], exact, atol=5e-4)
    assert plant.state[0] == pytest.approx(3.0 * DT)


def test_disturbances_are_added_to_the_accelerations():
    plant = ReferencePlant()
    plant.set_inputs(0.0, 0.0, 0.0, 0.0, accelerations=(0.4, 0.1, -0.05))
    out = plant.outputs()
    assert out["a_z"] == pytest.approx(0.4)
    plant.step(0.1)
    out = plant.outputs()
    assert out["z_dot"] == pytest.approx(0.4 * 0.1, rel=0.01)
    assert out["p"] == pytest.approx(0.1 * 0.1, rel=0.03) and out["q"] == pytest.approx(-0.05 * 0.1, rel=0.03)  # damped
    forced = ReferencePlant()
    forced.set_inputs(0.0, 0.0, 0.0, 0.0, forces=(HEAVE_INERTIA * 0.4, 0.0, 0.0))
    assert forced.outputs()["a_z"] == pytest.approx(0.4)


# -- how the angular rows are read -----------------------------------------------------
def _one_step_rates(angular_rows, accelerations=(0.0, 0.0, 0.0)):
    """(ḧ, φ̈, ϑ̈) in the plant's degree units at a state and inputs that excite every row."""
    plant = ReferencePlant(angular_rows=angular_rows)
    plant.state = [0.0, 0.3, 0.2, 0.5, -0.4, 1.5, 0.7]
    plant.set_inputs(4.0, 0.02, -0.01, 0.03, accelerations=accelerations)
    A, B = plant.matrices()
    x, u, n = plant.state[1:], plant.deflections_deg, plant.disturbance
    rates = [sum(a * s for a, s in zip(ra, x)) + sum(b * v for b, v in zip(rb, u)) + d
             for ra, rb, d in zip(A, B, n)]
    return rates[1], rates[3], rates[5]


def test_as_simulated_multiplies_the_roll_and_pitch_rows_by_180_over_pi():
    """The reference's simulator read the rows' deg/s² as rad/s²: rows 4 and 6 × 180/π, the heave row as written."""
    written, simulated = _one_step_rates("as written"), _one_step_rates("as simulated")
    assert simulated[0] == written[0]
    assert simulated[1] == pytest.approx(written[1] * 180.0 / math.pi, rel=1e-14)
    assert simulated[2] == pytest.approx(written[2] * 180.0 / math.pi, rel=1e-14)
    A_written, B_written = reference_matrices(4.0)
    plant = ReferencePlant(angular_rows="as simulated")
    plant.set_inputs(4.0, 0.0, 0.0, 0.0)
    A, B = plant.matrices()
    assert [A[i] for i in (0, 1, 2, 4)] == [A_written[i] for i in (0, 1, 2, 4)]
    assert A[3] == [a * RAD_TO_DEG for a in A_written[3]] and B[5] == [b * RAD_TO_DEG for b in B_written[5]]


def test_disturbances_are_added_after_the_rows_are_read():
    """The final script added its draws to the accelerations it handed the simulator: not scaled by 180/π."""
    push = (0.0, 0.1, -0.05)  # rad/s²
    for rows in ("as written", "as simulated"):
        quiet, pushed = _one_step_rates(rows), _one_step_rates(rows, push)
        assert pushed[1] - quiet[1] == pytest.approx(0.1 * RAD_TO_DEG, rel=1e-12)
        assert pushed[2] - quiet[2] == pytest.approx(-0.05 * RAD_TO_DEG, rel=1e-12)


def test_as_written_is_the_default_and_keeps_the_rows():
    assert ReferencePlant().row_factor == 1.0 and angular_row_factor("as written") == 1.0
    assert angular_row_factor("as simulated") == RAD_TO_DEG


@pytest.mark.parametrize("value", ["as_simulated", "As simulated", "", "simulated"])
def test_a_bad_angular_rows_is_named(value):
    with pytest.raises(ParameterError) as info:
        ReferencePlant(angular_rows=value)
    assert info.value.name == "angular_rows" and "'as written', 'as simulated'" in str(info.value)


@pytest.mark.parametrize("name", ["heave_inertia", "roll_inertia", "pitch_inertia"])
def test_bad_inertias_are_named(name):
    with pytest.raises(ParameterError) as info:
        ReferencePlant(**{name: 0.0})
    assert info.value.name == name


# -- the FMU ---------------------------------------------------------------------------
def test_fmu_validates_and_has_the_rotv_connectors(fmu):
    assert validate_fmu(fmu) == []
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    by_name = {v.get("name"): v for v in root.find("ModelVariables")}
    assert {n for n, v in by_name.items() if v.get("causality") == "input"} == ROTV_INPUTS
    assert {n for n, v in by_name.items() if v.get("causality") == "output"} == ROTV_OUTPUTS
    assert {n for n, v in by_name.items() if v.get("causality") == "parameter"} == {
        "x0", "z0", "heave_inertia", "roll_inertia", "pitch_inertia", "angular_rows", "stationary"}
    assert by_name["angular_rows"].find("String").get("start") == "as written"
    assert by_name["stationary"].find("Boolean").get("start") == "false"
    assert by_name["theta"].find("Real").get("unit") == "rad"
    assert by_name["alpha_pitch"].find("Real").get("unit") == "rad/s2"


def test_fmu_matches_the_core(fmu):
    names = ["U", "delta_port", "delta_stbd", "delta_tail", "a_heave"]
    levels = [(0.0, [2.0, 0.02, -0.01, 0.03, 0.0]), (0.25, [5.0, -0.05, 0.04, 0.01, 0.3])]
    rows = [(0.0, *levels[0][1]), (0.25, *levels[0][1]), (0.25, *levels[1][1]), (0.5, *levels[1][1])]
    signal = np.array(rows, dtype=[("time", float)] + [(n, float) for n in names])
    result = fmpy.simulate_fmu(fmu, stop_time=0.5, step_size=DT, output_interval=DT, input=signal,
                               output=["x", "z", "theta", "phi", "a_z"])
    plant = ReferencePlant(5.0, 28.84)
    got = []
    for k in range(round(0.5 / DT)):
        U, port, stbd, tail, a = next(v for start, v in reversed(levels) if k * DT >= start - 1e-12)
        plant.set_inputs(U, port, stbd, tail, accelerations=(a, 0.0, 0.0))
        plant.step(DT)
        out = plant.outputs()
        got.append((out["x"], out["z"], out["theta"], out["phi"]))
    np.testing.assert_allclose(np.column_stack([result[n][1:] for n in ("x", "z", "theta", "phi")]),
                               np.array(got), rtol=0, atol=1e-12)
    assert np.max(np.abs(result["theta"])) > 1e-4  # it really moved
    assert math.isfinite(result["a_z"][-1])
