"""Ecos (NTNU's C++ co-simulation engine, ``ecospy``) as a benchmark peer on ``ssp/ledges.ssp``.

Each measurement is one child process (pythonfmu runs one copy of each slave script per process, and may
abort a process at exit; docs/INTEROP.md, section 0). The child loads the SSP unchanged with
``EcosSimulation(ssp_path=..., step_size=h)``, sets the SSD's parameter bindings through Ecos's API (Ecos
applies no ``.ssv`` by itself, docs/INTEROP.md section 6.2), initialises, and then times ``step(n)`` alone:
the stepping, as our master's benchmarks time ``Execution.run``, with nothing recorded. The parent also times
the child as a whole process (start-up, import, loading, initialisation, stepping), beside the whole
``python -m orchestrator run`` process. Ecos steps the controller at its ``osp:StepSizeHint``, as our master.

Usage::

    .venv/bin/python benchmarks/ecos_peer.py SSP STOP

prints one JSON object: ``{"stepping_s": ..., "steps": n, "vehicle_z": final vehicle.z}``.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def why_unavailable():
    """None when ``ecospy`` loads in a child process, else why not (one line)."""
    done = subprocess.run([sys.executable, "-c", "import ecospy; print(ecospy.EcosLib.version())"],
                          capture_output=True, text=True, timeout=60)
    if done.returncode:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return f"ecospy does not load ({tail}); `make setup` installs it and Debian's libtbb12"
    return None


def measure(ssp, stop):
    """One child run of ``ssp`` for ``stop`` s: ``(whole process wall s, stepping s, final vehicle.z)``."""
    began = time.perf_counter()
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), str(Path(ssp).resolve()), repr(stop)],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    whole = time.perf_counter() - began
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode or not lines:
        raise RuntimeError(f"Ecos run failed (exit {done.returncode}): {done.stderr.strip()[-300:]}")
    data = json.loads(lines[-1])
    return whole, data["stepping_s"], data["vehicle_z"]


def main(argv=None):
    ssp, stop = (argv or sys.argv[1:])[:2]
    sys.path.insert(0, str(ROOT))
    from ecospy import EcosLib, EcosSimulation

    from orchestrator.ssp import read_system

    system = read_system(ssp)
    steps = round((float(stop) - system.start_time) / system.base_step)
    EcosLib.set_log_level("warn")
    simulation = EcosSimulation(ssp_path=ssp, step_size=system.base_step)
    setters = {bool: simulation.set_bool, str: simulation.set_string, int: simulation.set_integer,
               float: simulation.set_real}
    for component in system.components:
        for name, value in component.parameters.items():
            setters[type(value)](f"{component.name}::{name}", value)
    simulation.init(start_time=system.start_time)
    began = time.perf_counter()
    simulation.step(steps)
    stepping = time.perf_counter() - began
    z = simulation.get_real("vehicle::z")
    simulation.terminate()
    print(json.dumps({"stepping_s": stepping, "steps": steps, "vehicle_z": z}))
    sys.stdout.flush()
    os._exit(0)  # skip finalisation (pythonfmu 0.7's abort at exit, docs/INTEROP.md section 0)


if __name__ == "__main__":
    main()
