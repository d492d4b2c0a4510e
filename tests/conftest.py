"""Shared fixtures: the project's built FMUs and SSPs, and small test FMUs.

``make test`` builds ``fmus/`` and ``ssp/*.ssp`` first; when pytest is run on
its own and they are missing, the fixtures build them into a temporary folder,
so every test runs against real FMUs either way.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# Property tests (issue 25). "ci": the same examples on every run (derandomized, no example database, no
# deadline: a slow machine must not turn a test red), so a red CI run is red again on a re-run and locally with
# HYPOTHESIS_PROFILE=ci. "dev": random examples, more of them where a test does not set its own max_examples,
# and the failures remembered in .hypothesis/ (replayed first next time). CI=true (as CI services set it)
# selects "ci", anything else "dev"; HYPOTHESIS_PROFILE overrides both. A test's own @settings values win.
settings.register_profile("ci", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("dev", max_examples=300)
HYPOTHESIS_PROFILE = os.environ.get("HYPOTHESIS_PROFILE") or (
    "ci" if os.environ.get("CI", "").strip().lower() in ("true", "1", "yes") else "dev")
settings.load_profile(HYPOTHESIS_PROFILE)
# Imported when pytest starts, before any FMU runs in this process: an FMU's own copy of pythonfmu
# (in its resources) would otherwise be the `pythonfmu` that builds the test FMUs, and it has no binaries.
from pythonfmu.builder import FmuBuilder

ROOT = Path(__file__).resolve().parents[1]
FMU_NAMES = ("Environment", "ROTV", "ROTVReference", "Sensors", "Servos", "LQR", "PID")
TEST_FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"


def _project_fmus(folder, tmp_path_factory, *build_options):
    """``ROOT/folder`` if every project FMU is built there, else a fresh build with ``build_options``."""
    built = ROOT / folder
    if all((built / f"{name}.fmu").exists() for name in FMU_NAMES):
        return built
    dest = tmp_path_factory.mktemp(folder)
    subprocess.run([sys.executable, str(ROOT / "components" / "build_fmus.py"), *build_options, "--dest", str(dest)],
                   check=True, cwd=ROOT, capture_output=True)
    return dest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """Folder holding all the project FMUs (``fmus/`` if built, else a fresh build)."""
    return _project_fmus("fmus", tmp_path_factory)


@pytest.fixture(scope="session")
def fmu3_dir(tmp_path_factory):
    """Folder holding the FMI 3.0 builds of all the project FMUs (``fmus3/`` if built, else a fresh build)."""
    return _project_fmus("fmus3", tmp_path_factory, "--fmi", "3")


@pytest.fixture(scope="session")
def ssp_dir(fmu_dir, tmp_path_factory):
    """Folder holding the packed project SSPs (``ssp/`` if built, else a fresh build)."""
    from orchestrator.seavis.scenarios import build_all

    if fmu_dir == ROOT / "fmus" and (ROOT / "ssp" / "ledges.ssp").exists():
        return ROOT / "ssp"
    dest = tmp_path_factory.mktemp("ssp")
    build_all(fmu_dir=fmu_dir, ssp_dir=dest)
    return dest


@pytest.fixture(scope="session")
def ssp3_dir(fmu3_dir, tmp_path_factory):
    """Folder holding the systems of ``ssp/`` packed with the FMI 3.0 builds (``ssp/fmi3/`` if built, else fresh)."""
    from orchestrator.seavis.scenarios import build_all

    if fmu3_dir == ROOT / "fmus3" and (ROOT / "ssp" / "fmi3" / "ledges.ssp").exists():
        return ROOT / "ssp" / "fmi3"
    dest = tmp_path_factory.mktemp("ssp3")
    build_all(fmu_dir=fmu3_dir, ssp_dir=dest)
    return dest


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory):
    """Build the small test FMUs (Lag, Faulty) once: ``{name: path}``."""
    dest = tmp_path_factory.mktemp("test_fmus")
    paths = {}
    for script, name in (("seavis_test_lag.py", "Lag"), ("seavis_test_faulty.py", "Faulty")):
        paths[name] = Path(FmuBuilder.build_FMU(TEST_FMU_SOURCES / script, dest=dest / f"{name}.fmu"))
    kit = [ROOT / "components" / "seavis_core", ROOT / "components" / "slaves" / "seavis_slavekit.py",
           ROOT / "components" / "slaves" / "seavis_resources.py"]
    if str(ROOT / "components" / "slaves") not in sys.path:  # pythonfmu imports the script to describe it
        sys.path.insert(0, str(ROOT / "components" / "slaves"))
    paths["KitFault"] = Path(FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_kitfault.py",
                                                  dest=dest / "KitFault.fmu", project_files=kit))
    return paths


@pytest.fixture
def tmpfs(tmp_path):
    """A 1 MB tmpfs mounted at ``tmp_path/mnt`` (root only), unmounted afterwards: a disk that fills up."""
    import os

    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mount = tmp_path / "mnt"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)], capture_output=True,
                          text=True)
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=True)
