"""The controllers keep their own rate (issue 24.1): the same commands whatever communication step a master uses.

The LQR and PID FMUs sample their inputs and change their outputs only at their own instants
``t0 + k·sample_period`` (default 0.02 s, the ICD's 50 Hz; ``components/slaves/seavis_slavekit.py``,
``SampleClock``). Stepped through fmpy at 5 ms, with inputs that change at every 5 ms step, each FMU must
give the command sequence it gives stepped at its period with the inputs of its instants, bit for bit, and
hold each command for the steps in between. Each run is a fresh interpreter (pythonfmu runs the first-loaded
code of a slave script in a process; docs/INTEROP.md, section 0).
"""

import json
import subprocess
import sys

import pytest

from conftest import ROOT

#: Run one controller FMU through fmpy's FMU2Slave at a step of ``base_steps`` · 5 ms, with time points
#: ``t_k = 5k/1000`` in exact decimals (what our master passes) and inputs from ``signals(t)`` set before every
#: step. Prints ``[[t_end, u_port, u_stbd, u_tail], ...]`` (floats through JSON round-trip exactly).
_RUNNER = r"""
import json, math, os, sys
from fmpy import extract, read_model_description
from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)
path, base_steps, steps, start_values = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), json.loads(sys.argv[4])
messages = []
def logger(component, instance, status, category, message):
    messages.append(message.decode() if isinstance(message, bytes) else str(message))
def signals(t):
    return {"altitude_meas": 1.0 + 0.3 * math.sin(2.1 * t), "z_dot_meas": 0.2 * math.cos(1.3 * t),
            "phi_meas": 0.05 * math.sin(3.0 * t), "theta_meas": 0.04 * math.cos(2.7 * t),
            "p_meas": 0.1 * math.sin(5.0 * t), "q_meas": 0.1 * math.cos(4.0 * t),
            "U": 4.0 + 0.5 * math.sin(0.7 * t), "altitude_ref": 1.0 + 0.1 * math.sin(0.9 * t)}
description = read_model_description(path)
vr = {v.name: v.valueReference for v in description.modelVariables}
folder = extract(path)
fmu = FMU2Slave(guid=description.guid, unzipDirectory=folder, instanceName="controller",
                modelIdentifier=description.coSimulation.modelIdentifier)
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(logger)
callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
fmu.instantiate(loggingOn=True, callbacks=callbacks)
rows, failed = [], None
try:
    fmu.setupExperiment(startTime=0.0)
    for name, value in start_values.items():
        fmu.setReal([vr[name]], [value])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    outputs = [vr["u_port"], vr["u_stbd"], vr["u_tail"]]
    for k in range(0, steps * base_steps, base_steps):
        t, t_next = (5 * k) / 1000, (5 * (k + base_steps)) / 1000
        values = signals(t)
        fmu.setReal([vr[name] for name in values], list(values.values()))
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=t_next - t)
        rows.append([t_next] + fmu.getReal(outputs))
except Exception as error:
    failed = f"{type(error).__name__}: {error}"
print(json.dumps({"rows": rows, "failed": failed, "messages": messages}))
sys.stdout.flush(); os._exit(0)  # skip finalisation (pythonfmu 0.7's abort at exit, docs/INTEROP.md section 0)
"""

STOP_BASE_STEPS = 600  #: 3 s of 5 ms steps; the controllers act from t = 1 s (start_time)


def run_controller(fmu_dir, name, base_steps, start_values=None):
    """The controller ``name`` stepped at ``base_steps`` · 5 ms for 3 s: the runner's report."""
    done = subprocess.run([sys.executable, "-c", _RUNNER, str(fmu_dir / f"{name}.fmu"), str(base_steps),
                           str(STOP_BASE_STEPS // base_steps), json.dumps(start_values or {})],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0 and done.stdout.strip(), done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", ["LQR", "PID"])
@pytest.mark.parametrize("period_steps", [4, 8])
def test_stepped_at_5_ms_it_gives_the_commands_it_gives_at_its_period(fmu_dir, name, period_steps):
    """At 5 ms the commands change only at the own instants, and equal those of a run at the period, bit for bit."""
    start = {} if period_steps == 4 else {"sample_period": 0.005 * period_steps}
    fine = run_controller(fmu_dir, name, 1, start)
    coarse = run_controller(fmu_dir, name, period_steps, start)
    assert fine["failed"] is None and coarse["failed"] is None, (fine, coarse)
    assert len(fine["rows"]) == STOP_BASE_STEPS and len(coarse["rows"]) == STOP_BASE_STEPS // period_steps
    for j, (t_end, *command) in enumerate(coarse["rows"]):
        held = fine["rows"][j * period_steps:(j + 1) * period_steps]
        assert held[-1][0] == t_end
        assert [row[1:] for row in held] == [command] * period_steps, (j, held, command)
    commands = {tuple(row[1:]) for row in coarse["rows"]}
    assert len(commands) > STOP_BASE_STEPS // period_steps // 2  # the controller acts: commands change


@pytest.mark.parametrize("name", ["LQR", "PID"])
def test_a_period_twice_the_icd_rate_halves_the_updates(fmu_dir, name):
    """The period is the parameter's: at 0.04 s the 0.02 s run's commands change at every second instant only."""
    fine = run_controller(fmu_dir, name, 1, {"sample_period": 0.04})
    changes = [k for k in range(1, STOP_BASE_STEPS) if fine["rows"][k][1:] != fine["rows"][k - 1][1:]]
    assert changes and all(k % 8 == 0 for k in changes), changes


@pytest.mark.parametrize("name", ["LQR", "PID"])
@pytest.mark.parametrize("period", [0.0, -0.02, float("inf")])
def test_a_period_that_is_not_positive_fails_initialisation_naming_it(fmu_dir, name, period):
    report = run_controller(fmu_dir, name, 1, {"sample_period": period})
    assert report["failed"] is not None and report["rows"] == []
    expected = f"parameter 'sample_period': must be a finite number > 0 [s], got {period!r}"
    assert any(expected in message for message in report["messages"]), report["messages"]
