"""The linearisation check (components/seavis_design/linearisation_check.py) and its JSON command."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seavis_core.units import DEG
from seavis_design import linearisation_check as check
from seavis_design.linearise import linearise

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The JSON written by ``python -m seavis_design.linearisation_check --out FILE``."""
    out = tmp_path_factory.mktemp("lin") / "responses.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "components"))
    subprocess.run([sys.executable, "-m", "seavis_design.linearisation_check", "--out", str(out)],
                   check=True, cwd=ROOT, env=env, capture_output=True)
    return json.loads(out.read_text())["responses"]


def test_command_writes_the_responses_exactly(written):
    computed = check.linearisation_responses()
    assert [entry["U"] for entry in written] == [1.0, 3.0, 5.0]
    for entry, expected in zip(written, computed):
        assert sorted(entry) == sorted(["U", "delta", "t", "z", "theta", "z_lin", "theta_lin", "z_error",
                                        "theta_error", "eigenvalues"])
        for key in ("t", "z", "theta", "z_lin", "theta_lin"):
            assert np.array_equal(np.array(entry[key]), expected[key]), key  # floats survive JSON exactly
        assert entry["z_error"] == expected["z_error"] and entry["theta_error"] == expected["theta_error"]
        assert [complex(re, im) for re, im in entry["eigenvalues"]] == list(expected["eigenvalues"])
        assert entry["eigenvalues"] == [[v.real, v.imag] for v in np.linalg.eigvals(linearise(entry["U"])[0])]


def test_step_and_time_axis(written):
    for entry in written:
        assert entry["delta"] == 0.1 * DEG / entry["U"] ** 2
        assert len(entry["t"]) == 801 and entry["t"][0] == 0.0 and entry["t"][-1] == 4.0
        assert entry["z"][0] == entry["z_lin"][0] == entry["theta"][0] == entry["theta_lin"][0] == 0.0


def test_errors_are_the_relative_peak_differences_and_small(written):
    for entry in written:
        for name in ("z", "theta"):
            nonlinear, linear = np.array(entry[name]), np.array(entry[f"{name}_lin"])
            assert np.max(np.abs(nonlinear)) > 0
            assert entry[f"{name}_error"] == np.max(np.abs(nonlinear - linear)) / np.max(np.abs(nonlinear))
            # a 0.1 deg-equivalent step stays in the linear range: the two agree to better than 0.1 %
            assert 0 < entry[f"{name}_error"] < 1e-3


def test_speeds_and_duration_are_arguments():
    (entry,) = check.linearisation_responses(speeds=(2.0,), duration=0.1, dt=0.01)
    assert entry["U"] == 2.0 and len(entry["t"]) == 11
    assert math.isclose(entry["t"][-1], 0.1)
