"""OMSimulator (OpenModelica's co-simulation engine) as a benchmark peer, through its 3.x Python API.

OMSimulator is found through ``OMSIMULATOR_HOME``, its install prefix (the one
the OMSimulator tests use: ``lib/x86_64-linux-gnu/OMSimulator`` holds the
Python package), or else on this Python's import path. Each measurement runs in a child process, which imports
OMSimulator, loads the SSP, instantiates and initialises it, and then times
``simulate()`` alone: the stepping, as our master's benchmarks time
``Execution.run``. OMSimulator steps every component at the one fixed step it
is given (``setFixedStepSize``; the API ignores the SSD's step annotations).

Usage::

    OMSIMULATOR_HOME=/path/to/install .venv/bin/python benchmarks/omsimulator_peer.py SSP STOP STEP [--csv FILE]

prints one JSON object: ``{"seconds": ..., "values": {name: value}}`` with the
final values of the requested variables.
"""

import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

HOME_VARIABLE = "OMSIMULATOR_HOME"


def package_dir(home=None):
    """The folder holding OMSimulator's Python package: under ``OMSIMULATOR_HOME``, else where this Python
    would import it from; None when neither has it."""
    home = home or os.environ.get(HOME_VARIABLE)
    if not home:
        import importlib.util

        spec = importlib.util.find_spec("OMSimulator")
        return Path(spec.origin).parent.parent if spec and spec.origin else None
    folder = Path(home) / "lib" / "x86_64-linux-gnu"
    return folder if (folder / "OMSimulator" / "__init__.py").is_file() else None


def why_unavailable():
    """Why OMSimulator cannot be benchmarked here (a sentence), or None when it can."""
    home = os.environ.get(HOME_VARIABLE)
    if not home:
        if package_dir() is not None:
            return None
        return (f"OMSimulator cannot be imported and {HOME_VARIABLE} is not set "
                "(docs/INTEROP.md section 3 says how to build OMSimulator)")
    if package_dir(home) is None:
        return f"{HOME_VARIABLE}={home} holds no lib/x86_64-linux-gnu/OMSimulator Python package"
    return None


def measure(ssp, stop_time, step, result_file=None, variables=(), timeout=600):
    """One OMSimulator run of ``ssp`` in a child process; return ``(simulate seconds, {variable: final value})``.

    ``result_file``: a CSV path for OMSimulator's result file, or None to record nothing.
    ``variables``: ``(system, instance, variable)`` names read after the run.
    """
    environment = dict(os.environ)
    environment["PYTHONPATH"] = os.pathsep.join(filter(None, [str(package_dir()), environment.get("PYTHONPATH")]))
    # pythonfmu FMUs run on the host's Python: OMSimulator's own loading of them needs libpython in the process.
    environment.setdefault("LD_PRELOAD", str(Path(sysconfig.get_config_var("LIBDIR"))
                                             / sysconfig.get_config_var("LDLIBRARY")))
    arguments = [sys.executable, __file__, str(ssp), repr(stop_time), repr(step),
                 json.dumps({"result_file": result_file, "variables": list(variables)})]
    done = subprocess.run(arguments, env=environment, capture_output=True, text=True, timeout=timeout)
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"OMSimulator run of {ssp} failed (exit {done.returncode}): "
                           f"{(done.stderr or done.stdout).strip()[-500:]}")
    out = json.loads(lines[-1])
    return out["seconds"], out["values"]


def _child(ssp, stop_time, step, options):
    import tempfile
    import time

    from OMSimulator import SSP, CRef

    with tempfile.TemporaryDirectory() as tmp:
        model = SSP(ssp, temp_dir=tmp)
        instance = model.instantiate()
        instance.setResultFile(options["result_file"] or "")
        instance.setStopTime(stop_time)
        instance.setFixedStepSize(step)
        instance.initialize()
        began = time.perf_counter()
        instance.simulate()
        seconds = time.perf_counter() - began
        values = {".".join(name): instance.getValue(CRef(*name)) for name in options["variables"]}
        instance.terminate()
        instance.delete()
    print(json.dumps({"seconds": seconds, "values": values}), flush=True)
    os._exit(0)  # pythonfmu's finalisers in a C host may abort at interpreter exit (docs/INTEROP.md section 0)


if __name__ == "__main__":
    _child(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), json.loads(sys.argv[4]))
