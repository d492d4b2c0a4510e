"""Many instances of our FMUs in one process: what a campaign worker or a second run in a session does.

pythonfmu 0.7's binary releases, at every instantiation, one reference to the
slave script's module globals that it never took (docs/INTEROP.md, section 0).
The functions a script defines hold references of their own; a script that
defines none (as our LQR and PID scripts did once, with all their code in the
shared ControllerSlave) loses its globals at the second instance: the
instantiation fails ("module has no attribute ''") or the interpreter crashes
in its garbage collector. The check runs in a child process, so a crash is a
failed test, not a dead test session.
"""

import subprocess
import sys
import textwrap

from conftest import FMU_NAMES

ROUNDS = 10

CHILD = textwrap.dedent("""
    import gc, shutil, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    fmu_dir, rounds, names = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    for round_ in range(rounds):
        for name in names:
            folder = extract(f"{fmu_dir}/{name}.fmu")  # a fresh copy each time, deleted after use
            description = read_model_description(folder)
            fmu = FMU2Slave(guid=description.guid, unzipDirectory=folder, instanceName=f"{name}{round_}",
                            modelIdentifier=description.coSimulation.modelIdentifier)
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            fmu.doStep(0.0, 0.02)
            fmu.terminate()
            fmu.freeInstance()
            shutil.rmtree(folder)
            gc.collect()
        module = sys.modules[f"seavis_{names[-1].lower()}_fmu"]
        print(round_, module.__name__, flush=True)
""")


def test_every_fmu_instantiates_again_and_again_in_one_process(fmu_dir):
    done = subprocess.run([sys.executable, "-c", CHILD, str(fmu_dir), str(ROUNDS), *FMU_NAMES],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.split()
    # the slave module is intact after every round (a freed globals dict shows as a module named '?')
    assert lines == [token for r in range(ROUNDS) for token in (str(r), f"seavis_{FMU_NAMES[-1].lower()}_fmu")]
