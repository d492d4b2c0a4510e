"""Our master runs FMI 3.0 co-simulation FMUs, alone and mixed with FMI 2.0 ones, with the FMI 2.0 system's numbers.

* ``run ssp/fmi3/ledges.ssp`` (every FMU an FMI 3.0 build, ``make fmus3``) and a ``ledges`` whose vehicle and
  controller are FMI 3.0 builds and the rest FMI 2.0 write the ``results.csv`` of ``run ssp/ledges.ssp``, byte
  for byte (sha256 50162217cf896aca...); so does every other system of ``ssp/fmi3/`` over its first 2 s.
* A system with an FMI 3.0 instance is stepped by the reference loop's Python step (``run.json``: ``step_loop``
  ``python``), whose calls are those the C loop makes for FMI 2.0 (the C loop calls ``fmi2`` functions only);
  ``--processes 2``, which needs the C loop, is refused in one line naming the FMI 3.0 instances.
* ``check`` finds the FMI 3.0 and the mixed system valid, as the FMI 2.0 one; ``describe`` lists an FMI 3.0
  build's variables as the FMI 2.0 build's, typed as the FMU declares them (``Float64``), plus ``time``.
* The run report and a campaign over the FMI 2.0, FMI 3.0 and mixed ``ledges`` give the same metrics.
* The model description of an FMI 3.0 FMU comes typed as the master exchanges it (``Float64`` as ``Real``);
  types the master does not exchange keep their names and are refused by them.
* The ``fmi3DoStep`` behind FMI 2.0's arguments turns a request to terminate into an error with the reason.
"""

import csv
import hashlib
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT
from orchestrator.algorithm import native_loop

#: sha256 of ``run ssp/ledges.ssp``'s results.csv (the common brief; also tests/test_generic_master.py).
LEDGES_DIGEST = "50162217cf896aca"
#: The FMUs of ``ledges`` given as FMI 3.0 builds in the mixed system (the rest stay FMI 2.0).
MIXED_FMI3 = ("ROTV.fmu", "LQR.fmu")


def mixed_archive(ssp_dir, fmu3_dir, name, folder):
    """``ssp_dir/name.ssp`` with the FMUs of :data:`MIXED_FMI3` replaced by their FMI 3.0 builds."""
    mixed = Path(folder) / f"{name}_mixed.ssp"
    with zipfile.ZipFile(ssp_dir / f"{name}.ssp") as source, zipfile.ZipFile(mixed, "w", zipfile.ZIP_DEFLATED) as out:
        for info in source.infolist():
            fmu = Path(info.filename).name
            data = (fmu3_dir / fmu).read_bytes() if info.filename == f"resources/{fmu}" and fmu in MIXED_FMI3 \
                else source.read(info)
            out.writestr(info, data)
    return mixed


def orchestrator(*arguments, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "orchestrator", *map(str, arguments)], cwd=cwd,
                          capture_output=True, text=True, timeout=900)


def run(system, out, *options):
    """``python -m orchestrator run SYSTEM --out OUT [options]``: the results folder."""
    done = orchestrator("run", system, "--out", out, *options)
    assert done.returncode == 0, done.stderr
    return Path(out)


def digest(folder):
    return hashlib.sha256((folder / "results.csv").read_bytes()).hexdigest()


def step_loop(folder):
    return json.loads((folder / "run.json").read_text())["master"]["step_loop"]


@pytest.fixture(scope="module")
def ledges_runs(ssp_dir, ssp3_dir, fmu3_dir, tmp_path_factory):
    """``{"fmi2"|"fmi3"|"mixed": results folder}`` of the whole ledges course."""
    folder = tmp_path_factory.mktemp("ledges_runs")
    systems = {"fmi2": ssp_dir / "ledges.ssp", "fmi3": ssp3_dir / "ledges.ssp",
               "mixed": mixed_archive(ssp_dir, fmu3_dir, "ledges", folder)}
    return {kind: run(system, folder / kind) for kind, system in systems.items()}


def test_fmi3_and_mixed_ledges_give_the_fmi2_results_bit_for_bit(ledges_runs):
    assert digest(ledges_runs["fmi2"]).startswith(LEDGES_DIGEST)
    fmi2 = (ledges_runs["fmi2"] / "results.csv").read_bytes()
    assert (ledges_runs["fmi3"] / "results.csv").read_bytes() == fmi2
    assert (ledges_runs["mixed"] / "results.csv").read_bytes() == fmi2
    assert fmi2.count(b"\n") == 5002  # the header and 5001 rows: the whole 25 s course at 5 ms


def test_fmi3_instances_are_stepped_by_the_python_loop(ledges_runs):
    assert step_loop(ledges_runs["fmi3"]) == step_loop(ledges_runs["mixed"]) == native_loop.PYTHON
    expected = native_loop.NATIVE if native_loop.available() else native_loop.PYTHON
    assert step_loop(ledges_runs["fmi2"]) == expected  # the same numbers from the C loop, where it is built


def test_run_json_names_each_fmus_fmi_version(ledges_runs):
    for kind, fmi3 in (("fmi2", set()), ("fmi3", None), ("mixed", MIXED_FMI3)):
        fmus = json.loads((ledges_runs[kind] / "run.json").read_text())["fmus"]
        for info in fmus.values():
            built_fmi3 = fmi3 is None or Path(info["source"]).name in fmi3
            assert info["fmi_version"] == ("3.0" if built_fmi3 else "2.0"), (kind, info)
        if kind == "mixed":
            assert {info["fmi_version"] for info in fmus.values()} == {"2.0", "3.0"}


def test_the_run_reports_are_alike(ledges_runs):
    for kind in ("fmi3", "mixed"):
        written = sorted(p.name for p in ledges_runs[kind].iterdir())
        assert written == sorted(p.name for p in ledges_runs["fmi2"].iterdir())
        assert json.loads((ledges_runs[kind] / "metrics.json").read_text()) == \
            json.loads((ledges_runs["fmi2"] / "metrics.json").read_text())


SYSTEMS = sorted(path.stem for path in (ROOT / "ssp").glob("*.ssp") if path.stem != "ledges")


@pytest.mark.parametrize("name", SYSTEMS)
def test_every_system_with_fmi3_builds_gives_the_fmi2_results(ssp_dir, ssp3_dir, name, tmp_path):
    fmi2 = run(ssp_dir / f"{name}.ssp", tmp_path / "fmi2", "--stop-time", "2")
    fmi3 = run(ssp3_dir / f"{name}.ssp", tmp_path / "fmi3", "--stop-time", "2")
    assert (fmi3 / "results.csv").read_bytes() == (fmi2 / "results.csv").read_bytes()
    assert (fmi2 / "results.csv").read_bytes().count(b"\n") == 402


def test_fmi3_systems_have_the_fmi2_systems_sources(ssp_dir, ssp3_dir):
    """Only the FMUs differ: the SSD and every .ssv of each ssp/fmi3 archive are ssp/'s (why ssp/fmi3/ keeps none)."""
    names = sorted(path.stem for path in ssp3_dir.glob("*.ssp"))
    assert names == sorted(path.stem for path in ssp_dir.glob("*.ssp"))
    for name in names:
        with zipfile.ZipFile(ssp_dir / f"{name}.ssp") as fmi2, zipfile.ZipFile(ssp3_dir / f"{name}.ssp") as fmi3:
            assert fmi3.namelist() == fmi2.namelist()
            for member in fmi2.namelist():
                if not member.endswith(".fmu"):
                    assert fmi3.read(member) == fmi2.read(member), (name, member)
            for member in (m for m in fmi3.namelist() if m.endswith(".fmu")):
                assert b'fmiVersion="3.0"' in zipfile.ZipFile(fmi3.open(member)).read("modelDescription.xml")


def test_several_processes_need_the_c_loop_which_steps_fmi2_only(ssp3_dir, tmp_path):
    done = orchestrator("run", ssp3_dir / "ledges.ssp", "--out", tmp_path / "out", "--processes", "2")
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "processes = 2" in lines[0]
    assert "the C loop steps FMI 2.0 instances only, and environment, vehicle, sensors, controller, servos are " \
           "FMI 3.0" in lines[0]
    assert not (tmp_path / "out" / "results.csv").exists()


def test_check_finds_fmi3_and_mixed_systems_valid(ssp_dir, ssp3_dir, fmu3_dir, tmp_path):
    outputs = {}
    for kind, system in (("fmi2", ssp_dir / "ledges.ssp"), ("fmi3", ssp3_dir / "ledges.ssp"),
                         ("mixed", mixed_archive(ssp_dir, fmu3_dir, "ledges", tmp_path))):
        done = orchestrator("check", system)
        assert done.returncode == 0, done.stderr
        outputs[kind] = done.stdout.replace(str(system), "SYSTEM")
    assert outputs["fmi3"] == outputs["mixed"] == outputs["fmi2"]
    assert "is valid (5 components, 33 connections)" in outputs["fmi2"]


@pytest.mark.parametrize("name", ["Environment", "LQR", "Servos"])
def test_describe_lists_an_fmi3_build_as_its_fmi2_build(fmu_dir, fmu3_dir, name):
    described = {}
    for kind, folder in (("fmi2", fmu_dir), ("fmi3", fmu3_dir)):
        done = orchestrator("describe", folder / f"{name}.fmu")
        assert done.returncode == 0, done.stderr
        described[kind] = done.stdout.replace(str(folder / f"{name}.fmu"), "FMU").splitlines()
    fmi3 = described["fmi3"]
    assert fmi3[1] == "  independent Float64 time [s]  simulation time"
    assert [fmi3[0], *fmi3[2:]] == [line.replace(" Real    ", " Float64 ") for line in described["fmi2"]]
    assert any(" Real    " in line for line in described["fmi2"])


def test_a_campaign_treats_fmi2_fmi3_and_mixed_systems_alike(ssp_dir, ssp3_dir, fmu3_dir, tmp_path):
    systems = [ssp_dir / "ledges.ssp", ssp3_dir / "ledges.ssp", mixed_archive(ssp_dir, fmu3_dir, "ledges", tmp_path)]
    done = orchestrator("sweep", *systems, "--seeds", "2", "--workers", "0", "--stop-time", "3", "--quiet",
                        "--out", tmp_path / "campaign")
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "campaign" / "metrics.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [(row["system"], row["seed_index"], row["status"]) for row in rows] == [
        (system, str(seed), "completed") for system in ("ledges#1", "ledges#2", "ledges_mixed") for seed in (0, 1)]

    def metrics(row):
        return {key: value for key, value in row.items() if key not in ("case_id", "case_index", "system",
                                                                         "wall_time_s")}

    for seed in (0, 1):
        fmi2, fmi3, mixed = (metrics(row) for row in rows if row["seed_index"] == str(seed))
        assert fmi3 == mixed == fmi2
    assert rows[0]["environment.seed"] != rows[1]["environment.seed"]  # two replicates, two noise draws


# -- the pieces ------------------------------------------------------------------------------------------------------

def test_fmi3_model_descriptions_come_typed_as_the_master_exchanges_them(fmu_dir, fmu3_dir, tmp_path):
    from orchestrator.fmi.model_description import FMI3_AS_FMI2_TYPES, as_exchanged_types, load_model_description

    fmi2 = load_model_description(fmu_dir / "Sensors.fmu")
    fmi3 = load_model_description(fmu3_dir / "Sensors.fmu")
    assert fmi3.fmiVersion == "3.0"
    types2 = {v.name: v.type for v in fmi2.modelVariables}
    types3 = {v.name: v.type for v in fmi3.modelVariables}
    assert types3.pop("time") == "Real" and types3 == types2 and set(types2.values()) == {"Real"}
    assert as_exchanged_types(fmi3) is fmi3 and {v.name: v.type for v in fmi3.modelVariables}["seed"] == "Real"
    assert FMI3_AS_FMI2_TYPES["Enumeration"] not in ("Enumeration", "Integer")  # an Int64: not exchanged
    # An FMI 3.0 Float32 keeps its name, so the master refuses it by that name.
    folder = tmp_path / "float32"
    shutil.unpack_archive(fmu3_dir / "Sensors.fmu", folder, "zip")
    description = folder / "modelDescription.xml"
    description.write_text(description.read_text().replace('<Float64 name="altitude_meas"',
                                                           '<Float32 name="altitude_meas"'))
    variables = {v.name: v for v in load_model_description(folder).modelVariables}
    assert variables["altitude_meas"].type == "Float32" and variables["depth_meas"].type == "Real"


def test_a_step_that_asks_to_terminate_is_an_error_with_its_reason():
    from orchestrator.fmi.fmi3_slave import fmi3_step_function

    calls = []

    def fmi3_do_step(instance, time, step_size, no_prior_state, event, terminate, early, last):
        calls.append((instance, time, step_size, no_prior_state))
        terminate._obj.value = time >= 1.0
        return 0

    messages = []
    step = fmi3_step_function(fmi3_do_step, messages)
    assert step(7, 0.5, 0.005, 1) == 0 and messages == []
    assert step(7, 1.0, 0.005, 1) == 3
    assert messages == ["fmi3DoStep at t = 1 s: the FMU asks to terminate the simulation"]
    assert calls == [(7, 0.5, 0.005, 1), (7, 1.0, 0.005, 1)]
