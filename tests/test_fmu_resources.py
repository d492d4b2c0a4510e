"""Each FMU carries only what it runs (components/build_fmus.py).

Every built FMU is extracted and its slave script imported from its resources
in a clean child interpreter (``python -I -S``): on its path only the FMU's
``resources/``, the standard library and numpy's site folder, where a finder
refuses scipy, python-control and ``seavis_design``. The child instantiates the
slave, initialises it (which builds the core and reads its data) and takes one
step, then reports every module it loaded. The ``seavis_core`` modules shipped
must be exactly those it loaded, and every other file in ``resources/`` must be
one the FMU needs: its script, the slave kit, pythonfmu's own copy, its data and
its build artefacts.
"""

import ast
import json
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from pathlib import Path

import numpy
import pytest
import pythonfmu

import build_fmus  # components/ is on pytest's path (pyproject.toml)

ROOT = Path(__file__).resolve().parents[1]
SUFFIX = sysconfig.get_config_var("EXT_SUFFIX")

#: Files besides the script, the kit, pythonfmu and the core modules: data and build artefacts.
EXTRA_FILES = {
    "Environment": {"seavis_core/data/seabed_ledges.csv"},
    "ROTV": set(),
    "ROTVReference": set(),
    "Sensors": set(),
    "Servos": set(),
    "LQR": {"lqr_gains.json", "lqr_gains_matched.json", "paper_lqr_gains.json"},
    "PID": {"pid_gains.json", "pid_gains_reference.json", "pid_gains_reference_script.json"},
}
SCRIPTS = {
    "Environment": "seavis_environment_fmu.py", "ROTV": "seavis_rotv_fmu.py",
    "ROTVReference": "seavis_rotvref_fmu.py", "Sensors": "seavis_sensors_fmu.py",
    "Servos": "seavis_servos_fmu.py", "LQR": "seavis_lqr_fmu.py", "PID": "seavis_pid_fmu.py",
}
KIT = {"seavis_resources.py", "seavis_slavekit.py"}
REFUSED = ("scipy", "control", "seavis_design")

CHILD = textwrap.dedent("""
    import importlib, importlib.abc, json, os, sys, sysconfig

    resources, numpy_site, refused = sys.argv[1], sys.argv[2], tuple(sys.argv[3].split(","))

    class Refuse(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in refused:
                raise ImportError(f"{name} refused: not available to an FMU at run time")
            return None

    sys.meta_path.insert(0, Refuse())
    for name in refused:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
        else:
            raise SystemExit(f"{name} was importable")
    sys.path.insert(0, resources)  # as pythonfmu does when it instantiates the FMU
    sys.path.append(numpy_site)
    module_name = open(os.path.join(resources, "slavemodule.txt")).read().strip()
    module = importlib.import_module(module_name)
    from pythonfmu import Fmi2Slave
    (cls,) = [c for c in vars(module).values()
              if isinstance(c, type) and issubclass(c, Fmi2Slave) and c.__module__ == module_name]
    slave = cls(instance_name="probe", resources=resources)
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, 0.02) is True
    files = sorted({os.path.realpath(m.__file__) for m in list(sys.modules.values())
                    if getattr(m, "__file__", None)})
    print(json.dumps({"class": cls.__name__, "files": files, "stdlib": sysconfig.get_paths()["stdlib"],
                      "platstdlib": sysconfig.get_paths()["platstdlib"]}))
""")


@pytest.fixture(scope="module")
def extracted(fmu_dir, tmp_path_factory):
    """``{name: (extracted folder, files in the archive's resources/)}`` of the project FMUs."""
    root = tmp_path_factory.mktemp("fmu_resources")
    fmus = {}
    for name in SCRIPTS:
        with zipfile.ZipFile(Path(fmu_dir) / f"{name}.fmu") as archive:
            archive.extractall(root / name)
            files = {member[len("resources/"):] for member in archive.namelist()
                     if member.startswith("resources/") and not member.endswith("/")}
        fmus[name] = (root / name, files)
    return fmus


def run_child(resources):
    numpy_site = str(Path(numpy.__file__).resolve().parents[1])
    done = subprocess.run([sys.executable, "-I", "-S", "-B", "-c", CHILD, str(resources), numpy_site, ",".join(REFUSED)],
                          capture_output=True, text=True, timeout=120, cwd=resources)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", list(SCRIPTS))
def test_resources_hold_exactly_what_the_fmu_runs(extracted, name):
    folder, files = extracted[name]
    files = {f for f in files if "/__pycache__/" not in f and not f.startswith("__pycache__/")}
    resources = folder / "resources"
    out = run_child(resources)
    real_resources = str(resources.resolve())
    numpy_dir = str(Path(numpy.__file__).resolve().parent)
    outside = [f for f in out["files"] if not (f.startswith(real_resources + "/") or f.startswith(numpy_dir)
                                                  or f.startswith(out["stdlib"] + "/")
                                                  or f.startswith(out["platstdlib"] + "/"))]
    assert outside == [], f"{name} imported code from outside its resources, numpy and the standard library"
    loaded_cores = {Path(f).relative_to(real_resources).as_posix() for f in out["files"]
                    if f.startswith(real_resources + "/seavis_core/")}
    # A compiled core (build_fmus.COMPILED_CORES) is loaded from its extension, with its mypyc runtime.
    compiled = {f for f in files if f.startswith("seavis_core/") and f.endswith(SUFFIX)}
    assert compiled <= loaded_cores, "the host interpreter must load the compiled modules shipped for it"
    loaded_modules = {f[:-len(SUFFIX)] + ".py" for f in compiled if not f.endswith("__mypyc" + SUFFIX)}
    loaded_modules |= loaded_cores - compiled

    shipped_cores = {f for f in files if f.startswith("seavis_core/") and f.endswith(".py")}
    assert shipped_cores == loaded_modules, "shipped seavis_core modules must be exactly those the FMU imports"
    pythonfmu_files = {f for f in files if f.startswith("pythonfmu/")}
    assert pythonfmu_files == {f"pythonfmu/{p.name}" for p in Path(pythonfmu.__file__).parent.glob("*.py")}
    assert files - shipped_cores - compiled - pythonfmu_files == {SCRIPTS[name], *KIT, "slavemodule.txt",
                                                                   *EXTRA_FILES[name]}
    assert not any("seavis_design" in f for f in files)


@pytest.mark.parametrize("name", list(SCRIPTS))
def test_every_python_file_ships_with_checked_hash_bytecode_of_its_source(extracted, name):
    import importlib.util

    folder, files = extracted[name]
    resources = folder / "resources"
    tag = sys.implementation.cache_tag
    bytecode = {f for f in files if "__pycache__" in f}
    sources = {f for f in files - bytecode if f.endswith(".py")}
    expected = {(Path(f).parent / "__pycache__" / f"{Path(f).stem}.{tag}.pyc").as_posix()
                for f in sources}
    assert bytecode == expected
    for source in sources:
        cached = resources / Path(source).parent / "__pycache__" / f"{Path(source).stem}.{tag}.pyc"
        header = cached.read_bytes()[:16]
        assert header[:4] == importlib.util.MAGIC_NUMBER, source
        assert int.from_bytes(header[4:8], "little") == 0b11, f"{source}: not checked-hash bytecode"
        assert header[8:16] == importlib.util.source_hash((resources / source).read_bytes()), source


def test_the_build_script_ships_what_the_slaves_import(extracted):
    """The build's computed core set is what each real import loaded (here: what was shipped and checked above)."""
    for name, spec in build_fmus.FMUS.items():
        assert spec.script == SCRIPTS[name]
        shipped = {f for f in extracted[name][1] if f.startswith("seavis_core/") and f.endswith(".py")}
        assert shipped == {f"seavis_core/{module}" for module in build_fmus.core_modules(spec.script)}, name


def test_imported_cores_reads_every_import_form(tmp_path):
    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent("""
        import os
        import seavis_core.vehicle
        from seavis_core import servo, units
        from seavis_core.errors import ParameterError
        from seavis_slavekit import SeaVisSlave

        def later():
            from seavis_core.sensors import SensorSuite
    """))
    assert build_fmus.imported_cores(script) == {"vehicle", "servo", "units", "errors", "sensors"}
    core_module = tmp_path / "module.py"
    core_module.write_text("from . import lqr\nfrom .units import DEG\nfrom seavis_core.pid import PIDController\n")
    assert build_fmus.imported_cores(core_module, package="seavis_core") == {"lqr", "units", "pid"}
    assert build_fmus.imported_cores(core_module) == {"pid"}  # relative imports only count inside seavis_core


def test_core_modules_follow_the_cores_own_imports():
    # the PID script imports the controller connectors, parameters and .pid; the parameters need flap_angles,
    # which needs servo; pid needs the gain schedule, the table reader and reference_pid (the reference's own
    # PID), which needs the controller steps; not the LQR
    assert build_fmus.core_modules("seavis_pid_fmu.py") == [
        "__init__.py", "controller_connectors.py", "controller_parameters.py", "controller_steps.py", "errors.py",
        "flap_angles.py", "gain_schedule.py", "gain_tables.py", "parameters.py", "pid.py", "reference_pid.py",
        "servo.py", "units.py"]
    # the LQR FMU runs the paper's LQR too, which shares the controller steps with the reference's PID, not the PID
    lqr_modules = build_fmus.core_modules("seavis_lqr_fmu.py")
    assert "paper_lqr.py" in lqr_modules and "controller_steps.py" in lqr_modules
    assert "reference_pid.py" not in lqr_modules and "pid.py" not in lqr_modules
    assert build_fmus.core_modules("seavis_rotv_fmu.py") == [
        "__init__.py", "errors.py", "parameters.py", "units.py", "vehicle.py", "vehicle_connectors.py"]


def test_seavis_core_is_numpy_only():
    """No run-time core imports scipy, python-control or the design package (they are build-time only)."""
    for path in sorted((ROOT / "components" / "seavis_core").glob("*.py")):
        imported = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                imported.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                imported.add(node.module.split(".")[0])
        assert imported <= {"numpy", "seavis_core", *sys.stdlib_module_names}, (path.name, imported)


def test_run_time_code_imports_only_at_module_level():
    """No import inside a function in the cores or the slaves: run later, in a process where several FMUs
    run, it would resolve against whichever FMU last pointed ``seavis_core`` at its own (partial) copy."""
    folders = (ROOT / "components" / "seavis_core", ROOT / "components" / "slaves")
    for path in sorted(p for folder in folders for p in folder.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        top_level = {id(node) for node in tree.body}
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                assert id(node) in top_level, f"{path.name}:{node.lineno} imports inside a function or block"
