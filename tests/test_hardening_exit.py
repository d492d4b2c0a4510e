"""Issue 13, item 4: exit status 0 means done.

The cause of the occasional abort at exit ("corrupted double-linked list",
exit 134): pythonfmu's ``findClass`` releases a borrowed reference to its
slave module's globals on every instantiation, so the interpreter frees that
dictionary during finalisation while it is still referenced. The master gives
the reference back (:func:`orchestrator.fmi.slave.balance_pythonfmu_globals`), and
the command line ends with ``os._exit`` after everything is written in any
case. Counted here in clean child processes, then 200 CLI runs two at a time.
"""

import json
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from hardening_support import ROOT, cli_command, cli_env, data_lines, lag_ssp

COUNT = """
import gc, json, sys
sys.path.insert(0, {root!r})
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from orchestrator.fmi.slave import FmuSlave, fmi_callbacks

fmu, how, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
if how == "master":
    for i in range(n):
        FmuSlave(f"x{{i}}", fmu, [], ["y"]).close()
else:  # fmpy alone, as any host would
    description = read_model_description(fmu)
    folder = extract(fmu)
    for i in range(n):
        slave = FMU2Slave(guid=description.guid, unzipDirectory=folder, modelIdentifier="Lag", instanceName=f"x{{i}}")
        slave.instantiate(callbacks=fmi_callbacks([]))
        slave.fmi2FreeInstance(slave.component)
gc.collect()
globals_ = vars(sys.modules["seavis_test_lag"])
print(json.dumps({{"references": sys.getrefcount(globals_) - 1, "holders": len(gc.get_referrers(globals_))}}))
sys.stdout.flush()
import os; os._exit(0)
"""


def count_references(fmu, how, n):
    done = subprocess.run([sys.executable, "-c", COUNT.format(root=str(ROOT)), str(fmu), how, str(n)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_pythonfmu_takes_one_reference_of_its_module_globals_per_instantiation(test_fmus):
    """The cause, shown with fmpy alone: after n instantiations the count is n short of its holders."""
    few, many = count_references(test_fmus["Lag"], "fmpy", 2), count_references(test_fmus["Lag"], "fmpy", 12)
    assert few["holders"] - few["references"] == 2
    assert many["holders"] - many["references"] == 12


def test_the_master_gives_the_reference_back(test_fmus):
    counted = count_references(test_fmus["Lag"], "master", 12)
    assert counted["references"] >= counted["holders"]


@pytest.fixture(scope="module")
def tiny(test_fmus, tmp_path_factory):
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("tiny") / "tiny.ssp", name="tiny", stop=0.05)


def test_200_cli_runs_two_at_a_time_all_exit_0_with_their_results(tiny, tmp_path):
    def run(index):
        out = tmp_path / f"run{index:03d}"
        done = subprocess.run(cli_command("run", tiny, "--out", out, "--quiet", "--no-report"), cwd=tmp_path,
                              env=cli_env(), capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
        return index, done.returncode, done.stderr

    with ThreadPoolExecutor(max_workers=2) as pool:
        ended = list(pool.map(run, range(200)))
    failures = [(index, code, stderr[-300:]) for index, code, stderr in ended if code != 0]
    assert failures == []
    for index in range(200):
        out = tmp_path / f"run{index:03d}"
        assert json.loads((out / "run.json").read_text())["status"] == "completed"
        assert len(data_lines(out / "results.csv")) == 6


# -- an FMU that breaks the process's exit: why the command line, the probe and the stepping processes end
# with os._exit (docs/ARCHITECTURE.md, "Where the master ends a process with os._exit") ----------------------

ABORTING_HOST = """
import sys
sys.path.insert(0, {root!r})
from orchestrator.fmi.slave import FmuSlave
FmuSlave("first", sys.argv[1], ["u"], ["y"]).close()
print("closed", flush=True)
"""


@pytest.fixture(scope="module")
def finaliser(tmp_path_factory):
    """The ``Finaliser`` test FMU: a lag whose instances make a normal process exit abort (SIGABRT)."""
    from pythonfmu.builder import FmuBuilder

    dest = tmp_path_factory.mktemp("finaliser")
    return Path(FmuBuilder.build_FMU(ROOT / "tests" / "fmu_sources" / "seavis_test_finaliser.py",
                                     dest=dest / "Finaliser.fmu"))


def test_a_host_that_exits_normally_after_the_finaliser_fmu_is_aborted(finaliser):
    """What the master guards against: the instance was freed, the work done, and the exit still aborts."""
    done = subprocess.run([sys.executable, "-c", ABORTING_HOST.format(root=str(ROOT)), str(finaliser)],
                          capture_output=True, text=True, timeout=120)
    assert done.stdout == "closed\n"
    assert done.returncode == -signal.SIGABRT


@pytest.mark.parametrize("processes", [1, 2])
def test_the_command_line_ends_with_its_own_status_after_the_finaliser_fmu(finaliser, tmp_path, processes):
    """Exit 0 with every result: the probe's child accepted the FMU (it was not aborted either), the command
    ended without the C library's exit handlers, and so did the second stepping process, forked after the
    instances were made (its exit handlers are the master's)."""
    ssp = lag_ssp(finaliser, tmp_path / "finaliser.ssp", name="finaliser", stop=3.0)
    out = tmp_path / "out"
    done = subprocess.run(cli_command("run", ssp, "--out", out, "--quiet", "--no-report", "--processes", processes),
                          cwd=tmp_path, env=cli_env(), capture_output=True, text=True, timeout=300,
                          stdin=subprocess.DEVNULL)
    assert (done.returncode, done.stderr) == (0, "")
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "completed" and record["master"]["processes"] == processes
    assert len(data_lines(out / "results.csv")) == 301
