"""Helpers of the signal tests: the CLI as a child process in its own session, signals at chosen points."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

from hardening_support import cli_command, cli_env

#: Seconds a child may take to reach a point, or to end after a signal, before the test fails (not a speed goal:
#: a stuck child must fail the test instead of hanging it).
PATIENCE = 120


def start(*args, cwd):
    """``python -m orchestrator ARGS`` in its own session (its process group: the target of a terminal's Ctrl-C)."""
    return subprocess.Popen(cli_command(*args), cwd=cwd, env=cli_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL, start_new_session=True)


def wait_until(child, condition, what):
    """Poll ``condition()`` every 10 ms while ``child`` runs; fail with its output if it ends first."""
    deadline = time.monotonic() + PATIENCE
    while not condition():
        if child.poll() is not None:
            out, err = child.communicate()
            raise AssertionError(f"the child ended (exit {child.returncode}) before {what}:\n{out}\n{err}")
        if time.monotonic() > deadline:
            child.kill()
            raise AssertionError(f"no {what} within {PATIENCE} s")
        time.sleep(0.01)


def send(child, how):
    """``"SIGINT"``: Ctrl-C as a terminal sends it, to the whole process group; ``"SIGTERM"``: to the process."""
    if how == "SIGINT":
        os.killpg(child.pid, signal.SIGINT)
    else:
        child.send_signal(signal.SIGTERM)


def finish(child):
    """Wait for ``child`` (killing its group if it hangs); ``(exit status, stdout, stderr)``."""
    try:
        out, err = child.communicate(timeout=PATIENCE)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        out, err = child.communicate()
        raise AssertionError(f"still running {PATIENCE} s after the signal:\n{err}")
    return child.returncode, out, err


#: The exit status and the reason a record gives for each signal.
EXPECTED = {"SIGINT": (130, "interrupted (Ctrl-C)"), "SIGTERM": (143, "terminated (SIGTERM)")}


def record(path):
    """A JSON record, or None while it does not exist or is being replaced (read as the tests' poll sees it)."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def status_of(path):
    info = record(path)
    return info.get("status") if isinstance(info, dict) else None


def assert_one_run(folder, start_time=0.0):
    """The results folder's ``results.csv`` holds exactly one run's rows, and ``run.json`` says where they end.

    One run: the first row at ``start_time``, every next row one recorded step later (time never goes back or
    repeats, as it did when a second run's rows followed the first's), as many rows as ``base_steps`` says.
    """
    info = json.loads((Path(folder) / "run.json").read_text())
    data = np.loadtxt(Path(folder) / "results.csv", delimiter=",", skiprows=1, ndmin=2)
    times = data[:, 0]
    step = info["output_interval"]
    assert times[0] == start_time
    np.testing.assert_allclose(np.diff(times), step, rtol=1e-6)
    every = round(step / info["base_step"])
    assert len(times) == info["base_steps"] // every + 1, (len(times), info["base_steps"])
    assert times[-1] == info["end_time"], (times[-1], info["end_time"])
    return info
