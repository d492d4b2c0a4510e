"""Any SSP system runs through the CLI with default options: a generic results folder, no traceback.

A lag chain built here, and the SeaVis ledges system with an instance renamed
(the SeaVis application then no longer applies and the generic report is
written). The SeaVis systems themselves keep their results bit for bit: the
recorded hash below is that of the ledges results before the master was made
generic, and the plain reference loop reproduces it too.
"""

import dataclasses
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.ssp.builder import SystemBuilder
from orchestrator.cli.export import export_system
from orchestrator.algorithm.reference import ReferenceAlgorithm
from orchestrator.run.runner import SteppingOptions, run_system
from orchestrator.ssp import read_system
from orchestrator.model.system import Connection

ROOT = Path(__file__).resolve().parents[1]
#: sha256 of results.csv of `run ssp/ledges.ssp` (25 s) at commit 1b7338a, before the restructuring.
LEDGES_RESULTS_SHA256 = "cc4d5f4242724e0082ce6cb287980a7a0f26f12d001c68f31b171e7b2a691b2c"
#: Columns added since (the disturbance accelerations, zero in the nominal run): left out of the comparison.
ADDED_COLUMNS = ("environment.a_heave", "environment.alpha_roll", "environment.alpha_pitch")


def digest_without(csv_path, columns):
    """sha256 of a results.csv's text with ``columns`` cut out of every line (the rest byte for byte)."""
    lines = csv_path.read_text().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    keep = [i for i, name in enumerate(header) if name not in columns]
    text = "".join(",".join(line.rstrip("\n").split(",")[i] for i in keep) + "\n" for line in lines)
    return hashlib.sha256(text.encode()).hexdigest()


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "orchestrator", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=300, env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})


def assert_clean(done):
    assert "Traceback" not in done.stderr, done.stderr
    assert done.returncode == 0, done.stderr


@pytest.fixture(scope="module")
def lag_chain_ssp(test_fmus, tmp_path_factory):
    system = (SystemBuilder("lags", description="constant -> lag -> slow lag -> lag", stop_time=1.0, base_step=0.01)
              .add("first", test_fmus["Lag"], parameters={"tau": 0.1})
              .add("second", test_fmus["Lag"], step_size=0.03, parameters={"tau": 0.2})
              .add("third", test_fmus["Lag"], parameters={"tau": 0.05})
              .connect("first.y", "second.u").connect("second.y", "third.u")
              .build())
    system.component("first").parameters["u"] = 1.0  # a start value for the unconnected input (SSP allows it)
    return export_system(system, tmp_path_factory.mktemp("lags") / "lags.ssp")


def test_a_lag_chain_runs_with_default_options(lag_chain_ssp, tmp_path):
    done = cli("run", lag_chain_ssp, cwd=tmp_path)
    assert_clean(done)
    out = tmp_path / "reports" / "lags"
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed" and info["application"] == "generic"
    assert [c["name"] for c in info["columns"]] == ["time", "first.y", "second.y", "third.y"]
    assert info["columns"][0] == {"name": "time", "unit": "s", "description": "simulation time", "fmu": None}
    assert all(c["description"] for c in info["columns"][1:])
    assert all(c["fmu"] == "resources/Lag.fmu" for c in info["columns"][1:])
    page = (out / "report.html").read_text(encoding="utf-8")
    for instance in ("first", "second", "third"):
        assert f"Outputs of {instance}" in page
    assert not (out / "metrics.json").exists()  # the generic application computes no metrics
    assert cli("check", lag_chain_ssp, cwd=tmp_path).returncode == 0


@pytest.fixture(scope="module")
def renamed_ledges(ssp_dir, tmp_path_factory):
    """ssp/ledges.ssp with the instance ``vehicle`` renamed ``rotv``: valid, but no longer the ICD's system."""
    folder = tmp_path_factory.mktemp("renamed")
    system = read_system(ssp_dir / "ledges.ssp", work_dir=folder / "work")
    rename = {"vehicle": "rotv"}
    components = [dataclasses.replace(c, name=rename.get(c.name, c.name)) for c in system.components]
    connections = [Connection(rename.get(c.start_element, c.start_element), c.start_connector,
                              rename.get(c.end_element, c.end_element), c.end_connector) for c in system.connections]
    renamed = dataclasses.replace(system, name="ledges_renamed", components=components, connections=connections)
    return export_system(renamed, folder / "ledges_renamed.ssp")


def test_a_seavis_system_with_a_renamed_instance_gets_the_generic_report(renamed_ledges, tmp_path):
    done = cli("run", renamed_ledges, "--stop-time", "3", cwd=tmp_path)
    assert_clean(done)
    out = tmp_path / "reports" / "ledges_renamed"
    info = json.loads((out / "run.json").read_text())
    assert info["application"] == "generic" and info["status"] == "completed"
    assert "rotv.z" in [c["name"] for c in info["columns"]]
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "Outputs of rotv" in page and "Metrics per terrain segment" not in page


def test_the_ledges_system_gets_the_seavis_application(ssp_dir, tmp_path):
    done = cli("run", ssp_dir / "ledges.ssp", "--stop-time", "3", "--out", tmp_path / "out", cwd=tmp_path)
    assert_clean(done)
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["application"] == "seavis"
    assert "Metrics per terrain segment" in (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    assert (tmp_path / "out" / "metrics.json").exists()


@pytest.mark.parametrize("algorithm", [None, ReferenceAlgorithm], ids=["compiled", "reference"])
def test_ledges_results_are_those_recorded_before_the_restructuring(algorithm, ssp_dir, tmp_path):
    system = read_system(ssp_dir / "ledges.ssp", work_dir=tmp_path / "work")
    outcome, out = run_system(system, tmp_path / "out", stepping=SteppingOptions(algorithm), progress=False, report=False)
    assert outcome.status == "completed"
    assert digest_without(out / "results.csv", ADDED_COLUMNS) == LEDGES_RESULTS_SHA256
