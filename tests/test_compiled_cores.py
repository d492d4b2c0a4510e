"""The mypyc-compiled core modules inside the FMUs compute what their sources compute, bit for bit.

``components/build_fmus.py`` ships every module of ``COMPILED_CORES`` that an FMU
carries twice: as its source and as a CPython extension compiled with mypyc for the
building interpreter, which that interpreter imports first. These tests check that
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
    return {f"resources/seavis_core/{module}{SUFFIX}", f"resources/seavis_core/{module}__mypyc{SUFFIX}"}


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
    assert "vehicle" in build_fmus.COMPILED_CORES
    assert set(build_fmus.COMPILED_CORES) <= {p.stem for p in build_fmus.CORE.glob("*.py")}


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
