"""``python -m orchestrator export``: systems described in Python become SSPs the other masters accept.

Round trip for a user's Python file and for a registered scenario: export ->
``fmpy.ssp.ssd.read_ssd`` (and the SSP 1.0 schemas) -> libcosim -> our master;
both masters produce results, and they agree (see test_interop_libcosim.py for
the exchange-order rules behind the comparisons).
"""

import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree
# At collection, before any FMU runs here (an FMU's own pythonfmu copy would shadow the builder's binaries).
from pythonfmu.builder import FmuBuilder

from conftest import TEST_FMU_SOURCES

from orchestrator.cli import main as cli
from orchestrator.errors import InputError
from orchestrator.cli.export import load_system_description
from interop import compare_series, run_libcosim_isolated
from orchestrator.results.read import load_series
from orchestrator.run.runner import run_system
from orchestrator.ssp import read_system
from orchestrator.model.system import System

pytest.importorskip("libcosimpy")

ROOT = Path(__file__).resolve().parents[1]
SSD_SCHEMA = Path(fmpy.__file__).parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
TOLERANCE = 1e-6  # relative, as in test_interop_libcosim.py

USER_FILE = '''
"""A user's systems, described in Python."""
from orchestrator.ssp.builder import SystemBuilder
from orchestrator.seavis.scenarios import Scenario

LAG, STAMP = {lag!r}, {stamp!r}


def system():
    """Default function: a ramp (y = t) into a slow lag, whose output feeds a fast lag."""
    return (SystemBuilder("lags", description="ramp -> slow lag -> fast lag", stop_time=0.5, base_step=0.01)
            .add("ramp", STAMP)
            .add("slow", LAG, step_size=0.05, parameters={{"tau": 0.2}})
            .add("follower", LAG, parameters={{"tau": 0.02}})
            .connect("ramp.y", "slow.u")
            .connect("slow.y", "follower.u"))


def survey(fmu_dir):
    """The ICD system from the FMUs in fmu_dir, with bindings that differ from every FMU default."""
    return Scenario("survey", "LQR, flat seabed at 31 m, 2 m altitude, from x = 9 m", stop_time=3.0,
                    parameters={{"vehicle": {{"x0": 9.0}},
                                 "environment": {{"profile": "flat", "flat_depth": 31.0,
                                                  "altitude_ref_start": 2.0}}}})


def broken():
    raise ValueError("no such terrain")


def not_a_system():
    return 42
'''


@pytest.fixture(scope="module")
def user_file(test_fmus, tmp_path_factory):
    folder = tmp_path_factory.mktemp("user")
    stamp = FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_stamp.py", dest=folder / "Stamp.fmu")
    path = folder / "my_systems.py"
    path.write_text(USER_FILE.format(lag=str(test_fmus["Lag"]), stamp=str(stamp)))
    return path


def export(*args):
    """The real command line, in a fresh process."""
    return subprocess.run([sys.executable, "-m", "orchestrator", "export", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def check_with_fmpy(archive, instances):
    ssd = read_ssd(str(archive))  # validates the SSD and every .ssv against fmpy's SSP 1.0 schemas
    assert [element.name for element in ssd.system.elements] == instances
    with zipfile.ZipFile(archive) as zf:
        schema = etree.XMLSchema(file=str(SSD_SCHEMA))
        assert schema.validate(etree.fromstring(zf.read("SystemStructure.ssd"))), schema.error_log
    return ssd


def run_ours(archive, folder):
    outcome, results = run_system(read_system(archive), folder, progress=False, report=False)
    assert outcome.status == "completed", outcome.error
    return load_series(results / "results.csv")


def test_round_trip_of_a_users_file(user_file, tmp_path):
    archive = tmp_path / "lags.ssp"
    done = export(user_file, "--out", archive, "--sources", tmp_path / "lags")
    assert done.returncode == 0, done.stderr
    assert "wrote" in done.stdout and archive.is_file()
    assert (tmp_path / "lags" / "SystemStructure.ssd").is_file()
    assert sorted(p.name for p in (tmp_path / "lags" / "resources").glob("*.ssv")) == ["follower.ssv", "slow.ssv"]
    check_with_fmpy(archive, ["ramp", "slow", "follower"])
    theirs = run_libcosim_isolated(archive, tmp_path / "libcosim")
    ours = run_ours(archive, tmp_path / "ours")
    assert theirs.step_sizes == {"ramp": 0.01, "slow": 0.05, "follower": 0.01}
    assert len(theirs.series["time"]) == len(ours["time"]) == 51
    assert compare_series(ours, theirs.series, ["ramp.y"])["ramp.y"].within(TOLERANCE)
    # the slow lag (n = 5) steps with the same inputs; libcosim records it when its step ends: n - 1 rows later
    assert np.ptp(ours["slow.y"]) > 0.05
    assert compare_series(ours, theirs.series, ["slow.y"], shift=4)["slow.y"].within(TOLERANCE)
    # ... and hands it to the follower n - 1 = 4 base steps later than ours (a 40 ms later staircase)
    follower = compare_series(ours, theirs.series, ["follower.y"])["follower.y"].max_abs
    assert 1e-4 < follower < 0.25 * np.ptp(ours["follower.y"])


def test_round_trip_of_a_users_scenario_function(user_file, fmu_dir, tmp_path):
    archive = tmp_path / "survey.ssp"
    done = export(f"{user_file}:survey", "--out", archive, "--fmus", fmu_dir)
    assert done.returncode == 0, done.stderr
    ssd = check_with_fmpy(archive, ["environment", "vehicle", "sensors", "controller", "servos"])
    bound = {e.name: {p.name: p.value for p in e.parameterBindings[0].parameterValues[0].parameters}
             for e in ssd.system.elements if e.parameterBindings}
    assert bound["vehicle"]["x0"] == "9.0" and bound["vehicle"]["z0"] == "29.0"
    assert bound["environment"]["profile"] == "flat"
    theirs = run_libcosim_isolated(archive, tmp_path / "libcosim").series
    ours = run_ours(archive, tmp_path / "ours")
    assert theirs["time"][-1] == ours["time"][-1] == 3.0
    for series in (theirs, ours):  # the bindings reached both masters
        assert series["vehicle.x"][0] == 9.0 and series["vehicle.z"][0] == 29.0
        assert series["environment.seabed_depth"][0] == 31.0 and series["environment.altitude_ref"][0] == 2.0
    plant = [v for v in ours if v != "time" and not v.startswith("controller.")]
    assert [str(d) for d in compare_series(ours, theirs, plant, first_row=1).values() if not d.within(TOLERANCE)] == []


def test_export_of_a_scenario_in_process(fmu_dir, tmp_path, capsys):
    archive = tmp_path / "pid.ssp"
    assert cli.main(["export", "ledges_pid", "--out", str(archive), "--fmus", str(fmu_dir)]) == 0
    assert "ledges_pid" in capsys.readouterr().out
    ssd = check_with_fmpy(archive, ["environment", "vehicle", "sensors", "controller", "servos"])
    assert next(e for e in ssd.system.elements if e.name == "controller").source == "resources/PID.fmu"
    system = read_system(archive)
    assert system.component("controller").step_size == 0.02 and system.base_step == 0.005


def test_load_system_description_accepts_system_builder_and_scenario(user_file, fmu_dir):
    lags = load_system_description(str(user_file), fmu_dir)          # default function `system`: a SystemBuilder
    assert isinstance(lags, System) and lags.base_step == 0.01 and lags.component("slow").step_size == 0.05
    survey = load_system_description(f"{user_file}:survey", fmu_dir)  # a Scenario, with fmu_dir passed in
    assert survey.component("vehicle").parameters["x0"] == 9.0
    assert survey.component("vehicle").fmu == Path(fmu_dir) / "ROTV.fmu"


@pytest.mark.parametrize("function, message", [
    ("broken", "raised ValueError: no such terrain"),
    ("not_a_system", "returned int, not a System"),
    ("missing", "is not a function defined in the file"),
])
def test_bad_user_functions_are_input_errors(user_file, tmp_path, function, message):
    archive = tmp_path / "x.ssp"
    done = export(f"{user_file}:{function}", "--out", archive)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert not archive.exists()


def test_an_invalid_system_is_not_written(tmp_path, test_fmus):
    user = tmp_path / "bad.py"
    user.write_text(textwrap.dedent(f"""
        from orchestrator.ssp.builder import SystemBuilder
        def system():
            return SystemBuilder("bad", stop_time=1.0).add("a", {str(test_fmus["Lag"])!r}).add(
                "b", "no/such.fmu").connect("a.y", "b.u")
    """))
    archive = tmp_path / "bad.ssp"
    done = export(user, "--out", archive)
    assert done.returncode == 2 and "no/such.fmu" in done.stderr, done.stderr
    assert not archive.exists()
    with pytest.raises(InputError):
        load_system_description(str(user))


def test_export_in_the_omsimulator_dialect(fmu_dir, ssp_dir, tmp_path, capsys):
    """``export NAME --dialect omsimulator`` writes what the dialect writer makes of the shipped archive;
    a system with String values OMSimulator cannot apply is refused, one line each, and nothing is written."""
    from orchestrator.ssp.omsimulator import omsimulator_dialect

    out = tmp_path / "ledges_omsim.ssp"
    assert cli.main(["export", "ledges", "--out", str(out), "--fmus", str(fmu_dir), "--dialect", "omsimulator"]) == 0
    assert "every component steps at the base step" in capsys.readouterr().out
    omsimulator_dialect(ssp_dir / "ledges.ssp", tmp_path / "from_archive.ssp")
    with zipfile.ZipFile(out) as ours, zipfile.ZipFile(tmp_path / "from_archive.ssp") as theirs:
        assert ours.read("SystemStructure.ssd") == theirs.read("SystemStructure.ssd")
    refused = tmp_path / "gain_schedule_omsim.ssp"
    assert cli.main(["export", "gain_schedule", "--out", str(refused), "--fmus", str(fmu_dir),
                     "--dialect", "omsimulator"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and all("OMSimulator does not apply String parameters" in line for line in lines)
    assert not refused.exists()
