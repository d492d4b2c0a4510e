"""The compiled core modules inside the FMUs compute what their sources compute, bit for bit.

``components/build_fmus.py`` ships every module of ``COMPILED_CORES`` that an FMU
carries twice: as its source and as a CPython extension compiled for the building
interpreter (by mypyc, or by Cython with the ``.pxd`` beside the source for
``PXD_TYPED_CORES``), which that interpreter imports first. These tests check that
each FMU carries the extensions it should, and that whole systems run through the
master write byte-identical results with the FMUs as built and with FMUs built
with ``--pure-python`` (sources only), each in its own process (two FMUs with the
same slave script cannot share one).
"""

import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

import build_fmus  # components/ is on pytest's path (pyproject.toml)

ROOT = Path(__file__).resolve().parents[1]
SUFFIX = sysconfig.get_config_var("EXT_SUFFIX")

#: Systems that together step every compiled module: the LQR and PID loops on our plant, with
#: disturbances and sensor noise, and the reference plant.
SYSTEMS = ("ledges_disturbed", "ledges_disturbed_pid", "paper_ledges_disturbed")


def compiled_modules_of(name):
    """The modules of :data:`build_fmus.COMPILED_CORES` that FMU ``name`` carries."""
    carried = build_fmus.core_modules(build_fmus.FMUS[name].script)
    return [m for m in build_fmus.COMPILED_CORES if f"{m}.py" in carried]


def extension_members(module):
    return {f"resources/seavis_core/{name}" for name in build_fmus.compiled_names(module)}


@pytest.fixture(scope="module")
def pure_fmu_dir(fmu_dir, tmp_path_factory):
    """The project FMUs, those with compiled modules rebuilt with ``--pure-python``."""
    dest = tmp_path_factory.mktemp("pure_fmus")
    rebuilt = [name for name in build_fmus.FMUS if compiled_modules_of(name)]
    for name in build_fmus.FMUS:
        if name not in rebuilt:
            shutil.copy2(Path(fmu_dir) / f"{name}.fmu", dest / f"{name}.fmu")
    done = subprocess.run([sys.executable, str(ROOT / "components" / "build_fmus.py"), "--pure-python",
                           "--dest", str(dest), *rebuilt], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return dest


def test_some_core_modules_are_compiled():
    assert {"vehicle", "servo"} <= set(build_fmus.COMPILED_CORES)
    assert set(build_fmus.COMPILED_CORES) <= {p.stem for p in build_fmus.CORE.glob("*.py")}
    assert set(build_fmus.PXD_TYPED_CORES) <= set(build_fmus.COMPILED_CORES)
    assert {p.stem for p in build_fmus.CORE.glob("*.pxd")} == set(build_fmus.PXD_TYPED_CORES)


def test_mypyc_ships_a_runtime_beside_each_module_and_cython_none():
    assert build_fmus.compiled_names("vehicle") == [f"vehicle{SUFFIX}", f"vehicle__mypyc{SUFFIX}"]
    assert build_fmus.compiled_names("servo") == [f"servo{SUFFIX}"]


@pytest.mark.parametrize("name", list(build_fmus.FMUS))
def test_each_fmu_ships_the_compiled_modules_it_carries(fmu_dir, pure_fmu_dir, name):
    expected = set().union(*(extension_members(m) for m in compiled_modules_of(name)))
    with zipfile.ZipFile(Path(fmu_dir) / f"{name}.fmu") as archive:
        extensions = {m for m in archive.namelist() if m.startswith("resources/") and m.endswith(".so")}
    assert extensions == expected
    with zipfile.ZipFile(Path(pure_fmu_dir) / f"{name}.fmu") as archive:
        assert not [m for m in archive.namelist() if m.startswith("resources/") and m.endswith(".so")]


def run(system, fmus, out):
    done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ROOT / "ssp" / system),
                           "--fmu-dir", str(fmus), "--out", str(out), "--no-report", "--quiet"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return (out / "results.csv").read_bytes()


@pytest.mark.parametrize("system", SYSTEMS)
def test_compiled_and_pure_cores_give_the_same_results(fmu_dir, pure_fmu_dir, tmp_path, system):
    compiled = run(system, fmu_dir, tmp_path / "compiled")
    pure = run(system, pure_fmu_dir, tmp_path / "pure")
    assert len(compiled.splitlines()) == len(pure.splitlines()) > 1000
    assert compiled == pure


def test_a_failed_compilation_names_the_module_and_its_log(tmp_path, monkeypatch):
    broken = tmp_path / "seavis_core"
    shutil.copytree(build_fmus.CORE, broken, ignore=shutil.ignore_patterns("__pycache__", "data"))
    (broken / "vehicle.py").write_text("def f(x: int) -> str:\n    return x\n", encoding="utf-8")
    monkeypatch.setattr(build_fmus, "CORE", broken)
    with pytest.raises(build_fmus.CompileError, match=r"seavis_core/vehicle\.py .*vehicle\.log"):
        build_fmus.compiled_core("vehicle", cache=tmp_path / "cache")
    assert "Incompatible return value type" in (tmp_path / "cache" / "vehicle.log").read_text()


def test_a_failed_cython_compilation_names_the_module_and_its_log(tmp_path, monkeypatch):
    broken = tmp_path / "seavis_core"
    shutil.copytree(build_fmus.CORE, broken, ignore=shutil.ignore_patterns("__pycache__", "data"))
    pxd = broken / "servo.pxd"
    pxd.write_text(pxd.read_text().replace("cdef double _gain,", "cdef double _gain, _gain,"), encoding="utf-8")
    monkeypatch.setattr(build_fmus, "CORE", broken)
    with pytest.raises(build_fmus.CompileError, match=r"cython could not compile seavis_core/servo\.py .*servo\.log"):
        build_fmus.compiled_core("servo", cache=tmp_path / "cache")
    assert "_gain" in (tmp_path / "cache" / "servo.log").read_text()


#: A child's script: drive ``seavis_core.servo`` through random commands, step sizes and edge values
#: and print where it was imported from and a hash of the exact bits of everything it returned.
SERVO_SCENARIO = r'''
import hashlib, math, random, struct, sys
import seavis_core.servo as servo
digest = hashlib.sha256()
def record(*values):
    for value in values:
        digest.update(struct.pack("<d", value))
rng = random.Random(20261221)
variants = [servo.ServoParameters(),
            servo.ServoParameters(remap_duty_min=9.0, error_deadband=0.0, travel_limit=0.2),
            servo.ServoParameters(duty_update_period=0.013, rate_offset=0.0, command_limit=0.5)]
for params in variants:
    bank = servo.ServoBank(params, angle0=rng.uniform(-0.5, 0.5))
    time = 0.0
    for k in range(4000):
        if k % 3 == 0:
            bank.commands[:] = [rng.choice([rng.gauss(0.0, 0.2), rng.uniform(-1.0, 1.0), 0.0,
                                            bank.angles[i] + rng.uniform(-0.005, 0.005)]) for i in range(3)]
        dt = rng.choice([0.005, 0.005, 0.02, 0.04, 0.0031, 1e-9])
        angles = bank.step(dt, time if k % 50 else None)
        time = bank.time
        record(*angles, *bank.duties, bank.time, float(bank.updates))
    edges = [0.0, -0.0, 1e-300, -1e-300, params.error_deadband, -params.error_deadband, 0.0035, 0.2, -0.2,
             1.0, math.inf, -math.inf, *[rng.uniform(-2.0, 2.0) for _ in range(300)]]
    for x in edges:
        record(bank.raw_duty(x), bank.remap(x * 100.0), bank.rate(x * 100.0), bank.saturate_command(x))
print(servo.__file__)
print(digest.hexdigest())
'''


def servo_run(folder):
    done = subprocess.run([sys.executable, "-c", SERVO_SCENARIO], cwd=folder, capture_output=True, text=True,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(folder)}, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_the_cython_compiled_servo_gives_the_bits_of_its_source(tmp_path):
    for flavour in ("pure", "compiled"):
        shutil.copytree(build_fmus.CORE, tmp_path / flavour / "seavis_core",
                        ignore=shutil.ignore_patterns("__pycache__", "data", "*.pxd"))
    for extension in build_fmus.compiled_core("servo"):
        shutil.copy2(extension, tmp_path / "compiled" / "seavis_core" / extension.name)
    pure_file, pure_digest = servo_run(tmp_path / "pure")
    compiled_file, compiled_digest = servo_run(tmp_path / "compiled")
    assert pure_file.endswith("servo.py") and compiled_file.endswith("servo" + SUFFIX)
    assert compiled_digest == pure_digest
