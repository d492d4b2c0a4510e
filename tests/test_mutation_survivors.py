"""Tests written for mutants that survived a mutation run (`make mutants`, docs/TESTING.md): each names what it
protects, and the mutant it was written against is in docs/TESTING.md."""

import numpy as np
import pytest
import scipy.linalg

from seavis_core.reference_plant import ReferencePlant, reference_matrices
from seavis_core.units import DEG


def test_one_reference_plant_step_is_the_exact_solution_to_rk4_accuracy():
    """x' = A x + B u with u held: one 0.02 s RK4 step is within 1e-7 of expm (its error here is 9e-9; an RK4
    with its last stage at half the step is 5e-4 off, which the first-order check of test_reference_plant.py
    allows)."""
    plant = ReferencePlant()
    plant.state = [0.0, 0.0, 0.05, 0.5, 0.0, -0.3, 0.2]
    plant.set_inputs(3.0, 1.0 * DEG, 2.0 * DEG, -1.0 * DEG)
    A, B = (np.array(m) for m in reference_matrices(3.0))
    x0, u = np.array(plant.state[1:]), np.array([1.0, 2.0, -1.0])
    n = len(x0)
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n], augmented[:n, n] = A, B @ u
    flow = scipy.linalg.expm(augmented * 0.02)
    exact = flow[:n, :n] @ x0 + flow[:n, n]
    plant.step(0.02)
    assert np.max(np.abs(np.array(plant.state[1:]) - exact)) < 1e-7
    assert plant.state[0] == pytest.approx(3.0 * 0.02)
