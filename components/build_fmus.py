"""Build the SeaVis FMUs into ``fmus/`` with pythonfmu.

Usage: ``python components/build_fmus.py [--dest fmus] [NAME ...]``

Each FMU carries, in its ``resources/``: its slave script (a unique file name,
since pythonfmu FMUs sharing a script name collide in one process), the shared
``seavis_slavekit.py``, the whole ``seavis_core`` package (numpy-only model
code, with the shipped seabed profile) and any build-time artefacts such as the
LQR gain table. Nothing that is only needed at build time (python-control,
scipy) is imported by the slaves at run time.
"""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from pythonfmu.builder import FmuBuilder  # noqa: E402

CORE = HERE / "seavis_core"
KIT = HERE / "slaves" / "seavis_slavekit.py"


def _lqr_artefacts(workdir):
    from seavis_core.lqr_design import write_gain_table

    return [write_gain_table(Path(workdir) / "lqr_gains.json")]


def _pid_artefacts(workdir):
    from seavis_core.pid_design import write_pid_table

    return [write_pid_table(Path(workdir) / "pid_gains.json")]


#: FMU name -> (slave script, function making build-time resource files)
FMUS = {
    "Environment": ("seavis_environment_fmu.py", None),
    "ROTV": ("seavis_rotv_fmu.py", None),
    "Sensors": ("seavis_sensors_fmu.py", None),
    "Servos": ("seavis_servos_fmu.py", None),
    "LQR": ("seavis_lqr_fmu.py", _lqr_artefacts),
    "PID": ("seavis_pid_fmu.py", _pid_artefacts),
}


def build(name, dest):
    """Build one FMU and return its path."""
    script, artefacts = FMUS[name]
    with tempfile.TemporaryDirectory(prefix=f"seavis_{name}_") as workdir:
        extra = artefacts(workdir) if artefacts else []
        return FmuBuilder.build_FMU(
            HERE / "slaves" / script,
            dest=Path(dest) / f"{name}.fmu",
            project_files=[CORE, KIT, *extra],
            needsExecutionTool="true",
        )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", choices=[*FMUS, []], help="FMUs to build (default: all)")
    parser.add_argument("--dest", default="fmus", help="output folder (default: fmus)")
    args = parser.parse_args(argv)
    Path(args.dest).mkdir(parents=True, exist_ok=True)
    names = args.names or list(FMUS)
    if len(names) == 1:
        print(f"built {build(names[0], args.dest)}")
        return
    # One process per FMU: building imports the slave script, which re-points the shared
    # modules at the FMU's temporary build folder (see the slaves' import header).
    for name in names:
        subprocess.run([sys.executable, __file__, "--dest", args.dest, name], check=True)


if __name__ == "__main__":
    main()
