"""The FMI 3.0 builds (``ssp/fmi3/``) in other masters: what runs them, and what cannot, with the reason.

* **Ecos** (``ecospy``) runs ``ssp/fmi3/*.ssp`` unchanged, as it runs ``ssp/*.ssp``: over 10 s its values of
  every output are those it computes with the FMI 2.0 builds, bit for bit (``ledges``, ``ledges_pid``,
  ``paper_ledges_pid``: every one of the seven FMUs). Its run of the FMI 2.0 builds is compared with our
  master in ``tests/test_interop_ecos.py`` (within 1e-10: Ecos accumulates its time), and our master's
  FMI 3.0 run equals its FMI 2.0 run bit for bit (``tests/test_fmi3_master.py``).
* **libcosim** 0.11.2 (libcosimpy 0.0.6) reads FMI 1.0 and 2.0 only: it refuses the archive
  ("Unsupported FMI version").
* **FMPy's** ``simulate_ssp`` (0.3.32) instantiates every FMU of a system as an FMI 2.0 ``FMU2Slave``: it looks
  for the FMI 2.0 binary (``binaries/linux64/``) and stops. ``fmpy.simulate_fmu`` runs each FMI 3.0 FMU alone
  (``tests/test_fmi3_fmus.py``).
"""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from interop import run_libcosim_isolated
from orchestrator.fmi.model_description import load_model_description
from orchestrator.ssp import read_system

#: Systems run in Ecos with both builds: between them every FMU (PID, ROTVReference in paper_ledges_pid).
ECOS_SYSTEMS = ("ledges", "ledges_pid", "paper_ledges_pid")


def _outputs(archive):
    """Every output of every instance of ``archive``: ``["environment.U", ...]``."""
    system = read_system(archive)
    return [f"{component.name}.{variable.name}" for component in system.components
            for variable in load_model_description(component.fmu).modelVariables if variable.causality == "output"]


@pytest.mark.parametrize("name", ECOS_SYSTEMS)
def test_ecos_runs_the_fmi3_systems_as_the_fmi2_ones_bit_for_bit(ssp_dir, ssp3_dir, name, tmp_path):
    pytest.importorskip("ecospy")
    from test_interop_ecos import STEPS, bindings, run_ecos  # skips without Ecos's library (libtbb12)

    columns = _outputs(ssp_dir / f"{name}.ssp")
    assert columns == _outputs(ssp3_dir / f"{name}.ssp") and len(columns) > 30
    parameters = bindings(read_system(ssp_dir / f"{name}.ssp"))
    assert parameters == bindings(read_system(ssp3_dir / f"{name}.ssp"))
    fmi2 = run_ecos(ssp_dir / f"{name}.ssp", columns, parameters, tmp_path / "fmi2.npz")
    fmi3 = run_ecos(ssp3_dir / f"{name}.ssp", columns, parameters, tmp_path / "fmi3.npz")
    assert len(fmi3["time"]) == STEPS + 1
    for column in ["time", *columns]:
        assert np.array_equal(fmi3[column], fmi2[column]), column
    assert np.ptp(fmi3["vehicle.z"]) > 0.1 and np.ptp(fmi3["controller.u_tail"]) > 0.0  # the loop is closed


def test_libcosim_refuses_fmi3_fmus(ssp3_dir, tmp_path):
    pytest.importorskip("libcosimpy")
    with pytest.raises(RuntimeError) as refused:
        run_libcosim_isolated(ssp3_dir / "ledges.ssp", tmp_path / "libcosim", stop_time=0.1)
    assert "Unsupported FMI version for FMU" in str(refused.value)


SIMULATE_SSP = textwrap.dedent("""
    import json, os, sys
    from fmpy.ssp.simulation import simulate_ssp
    try:
        simulate_ssp(sys.argv[1], stop_time=0.1, step_size=0.005)
        print(json.dumps("ran"), flush=True)
    except Exception as error:
        print(json.dumps(f"{type(error).__name__}: {error}"), flush=True)
    os._exit(0)  # docs/INTEROP.md section 0
""")


def test_fmpy_simulate_ssp_takes_every_fmu_for_fmi2(ssp3_dir, tmp_path):
    done = subprocess.run([sys.executable, "-c", SIMULATE_SSP, str(ssp3_dir / "ledges.ssp")], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    said = json.loads(done.stdout.strip().splitlines()[-1])
    assert said.startswith("Exception: Cannot find shared library ") and said.endswith(
        "/binaries/linux64/Environment.so."), said
