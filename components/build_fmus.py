"""Build the SeaVis FMUs into ``fmus/`` with pythonfmu (FMI 2.0), or into ``fmus3/`` with pythonfmu3 (FMI 3.0).

Usage: ``python components/build_fmus.py [--fmi {2,3}] [--dest DIR] [NAME ...]``

Both FMI versions are built from the same slave scripts, slave kit and cores. ``--fmi 3`` writes
:data:`FMI_VERSION_FILE` (``3.0``) beside the kit, which then builds its slaves on pythonfmu3's
``Fmi3Slave`` (``slaves/seavis_slavekit.py``), and adds a generated entry module
(:func:`fmi3_entry`): pythonfmu3 instantiates the class that a line ``class NAME(... Fmi3Slave ...):``
of the FMU's slave module names, and the FMI 2.0 build's module name must stay free for that build in
the same process. The entry imports the unchanged slave script under a name of its own and
subclasses its slave class, adding nothing.

An FMU's ``resources/`` hold only what it runs: its slave script (a unique
file name, since pythonfmu FMUs sharing a script name collide in one process),
the slave kit (:data:`KIT`), the ``seavis_core`` modules that script imports
(directly or through other cores, found by reading the imports, see
:func:`core_modules`), the data files it reads and its build artefacts (the
controllers' gain tables, designed here at build time with ``seavis_design``,
scipy and python-control, none of which is shipped). A gain table is designed once
per state of the sources and kept in ``build/artefacts/`` (:func:`built_artefact`):
the FMI 2.0 and FMI 3.0 builds ship the same tables, and a rebuild reuses them.

To add an FMU: write its script in ``components/slaves/`` (starting with the
kit's two-line import header, see ``slaves/seavis_resources.py``), add one row
to :data:`FMUS`, its name to ``FMU_NAMES`` in the Makefile and
``tests/conftest.py``, and its expected data and artefacts to
``tests/test_fmu_resources.py``.

The hot core modules (:data:`COMPILED_CORES`: the physics, the servos and the controllers
stepped at every base step) are also shipped compiled, as CPython extension modules for
the building interpreter (``seavis_core/vehicle.cpython-311-x86_64-linux-gnu.so``), next
to their sources. A host running that Python imports the extension, which the import
system prefers to the source; any other host imports the source. Most are compiled by
mypyc from their type annotations (each with its ``<module>__mypyc`` runtime beside it);
``servo.py`` carries no annotations and stays as it is, so Cython compiles it with the
types declared in ``servo.pxd`` beside it (:data:`PXD_TYPED_CORES`). Both compute the
same doubles: they turn the float arithmetic into C arithmetic on doubles in the same
order, and ``math`` functions into the same libm calls, compiled with
``-ffp-contract=off`` so that no multiply-add is fused (``tests/test_compiled_cores.py``
checks whole systems bit for bit against FMUs built with ``--pure-python``). Each module
is its own extension inside ``seavis_core``, so the import header's module-cache reset
(``slaves/seavis_resources.py``) covers it too. Compiling takes about 10 s a module; the
results are kept in ``build/compiled/``, keyed by the sources, the compiler's version and
the interpreter.

Every Python file in ``resources/`` also gets its bytecode for the building
interpreter (``__pycache__/NAME.cpython-311.pyc``, checked-hash: the
interpreter compares it with the source's hash and recompiles if they
differ), so that a host running the same Python does not compile the
sources again each time it extracts the FMU (about 0.2 s for the five FMUs
of a SeaVis system). Other Python versions ignore it.
"""

import argparse
import ast
import hashlib
import os
import py_compile
import shutil
import subprocess
import sys
import tempfile
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Tuple
import sysconfig

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from pythonfmu.builder import FmuBuilder  # noqa: E402

CORE = HERE / "seavis_core"
#: Where compiled core modules are kept between builds (see :func:`compiled_core`).
COMPILED_CACHE = HERE.parent / "build" / "compiled"
#: Where the artefacts (the gain tables) are kept between builds (see :func:`built_artefact`).
ARTEFACT_CACHE = HERE.parent / "build" / "artefacts"
#: The libraries whose versions an artefact depends on (they design the gain tables).
ARTEFACT_LIBRARIES = ("numpy", "scipy", "control")
#: ``seavis_core`` modules shipped compiled too (see the module docstring).
COMPILED_CORES = ("vehicle", "environment", "sensors", "lqr", "gain_schedule", "flap_angles", "pid", "servo")
#: Those of :data:`COMPILED_CORES` that Cython compiles with the types of ``<module>.pxd``; mypyc compiles the others.
PXD_TYPED_CORES = ("servo",)
#: C flags added to the interpreter's own for every compiled core: no fused multiply-add, so the doubles are
#: those of the sources; no debug information, which would only make the FMUs larger.
COMPILE_CFLAGS = "-ffp-contract=off -g0"
SLAVES = HERE / "slaves"
#: The slave kit every FMU carries next to its script: the import header and the base classes.
KIT = ("seavis_resources.py", "seavis_slavekit.py")


def gain_table(name):
    """The artefact (see :class:`FmuSpec`) writing the build-time table ``name`` into ``workdir``.

    ``name`` is a file name of ``seavis_design.gain_tables.DESIGNS``; its design runs when the FMU is
    built, and ``seavis_design.gain_tables.write_design`` writes it.
    """
    def write(workdir):
        from seavis_design.gain_tables import write_design

        return write_design(name, workdir)

    return write


@dataclass(frozen=True)
class FmuSpec:
    """What goes into one FMU besides pythonfmu itself.

    Attributes
    ----------
    script : str
        Slave script in ``components/slaves/``.
    data : tuple of str
        Data files it reads, relative to ``seavis_core/`` (shipped at the same place).
    artefacts : tuple of callable
        Functions ``f(workdir) -> Path`` writing a build-time file into ``workdir``; each file goes
        to the top of ``resources/``.
    """

    script: str
    data: Tuple[str, ...] = ()
    artefacts: Tuple[Callable[[Path], Path], ...] = ()


#: The FMUs, by model name (the ``.fmu`` file name).
FMUS = {
    "Environment": FmuSpec("seavis_environment_fmu.py", data=("data/seabed_ledges.csv",)),
    "ROTV": FmuSpec("seavis_rotv_fmu.py"),
    "ROTVReference": FmuSpec("seavis_rotvref_fmu.py"),
    "Sensors": FmuSpec("seavis_sensors_fmu.py"),
    "Servos": FmuSpec("seavis_servos_fmu.py"),
    "LQR": FmuSpec("seavis_lqr_fmu.py", artefacts=(gain_table("lqr_gains.json"), gain_table("lqr_gains_matched.json"),
                                                   gain_table("paper_lqr_gains.json"))),
    "PID": FmuSpec("seavis_pid_fmu.py", artefacts=(gain_table("pid_gains.json"), gain_table("pid_gains_reference.json"),
                                                   gain_table("pid_gains_reference_script.json"))),
}


def imported_cores(path, package=None):
    """Names of the ``seavis_core`` modules that the Python file ``path`` imports, anywhere in it.

    Parameters
    ----------
    path : Path
        A slave script, kit module or core module.
    package : str, optional
        ``"seavis_core"`` if ``path`` is one of its modules (relative imports are then resolved).

    Returns
    -------
    set of str
        Module names inside ``seavis_core`` (``"vehicle"``, ...).
    """
    names = set()
    for node in ast.walk(ast.parse(Path(path).read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[1] for alias in node.names
                         if alias.name.startswith("seavis_core."))
        elif isinstance(node, ast.ImportFrom):
            if node.level == 1 and package == "seavis_core":
                base = node.module
            elif node.level == 0 and node.module and node.module.split(".")[0] == "seavis_core":
                base = node.module.partition(".")[2]
            else:
                continue
            if base:
                names.add(base.split(".")[0])
            else:  # from seavis_core import vehicle, or from . import vehicle
                names.update(alias.name for alias in node.names if (CORE / f"{alias.name}.py").exists())
    return names


def core_modules(script):
    """The ``seavis_core`` modules an FMU with slave script ``script`` needs: what it and the kit import, transitively.

    Parameters
    ----------
    script : str
        Slave script in ``components/slaves/``.

    Returns
    -------
    list of str
        File names in ``seavis_core/``, sorted, ``__init__.py`` included.
    """
    wanted = set()
    for path in (SLAVES / script, *(SLAVES / name for name in KIT)):
        wanted |= imported_cores(path)
    done = set()
    while wanted - done:
        name = min(wanted - done)
        done.add(name)
        wanted |= imported_cores(CORE / f"{name}.py", package="seavis_core")
    return sorted(["__init__.py", *(f"{name}.py" for name in done)])


class CompileError(RuntimeError):
    """A core module that its compiler could not compile (the message names it and the log)."""


def _compiler(module):
    """``(name, version)`` of the compiler of ``module``: Cython for :data:`PXD_TYPED_CORES`, else mypyc.

    Raises :class:`CompileError` if that compiler is not installed.
    """
    try:
        if module in PXD_TYPED_CORES:
            from Cython import __version__ as version

            return "cython", version
        from mypy.version import __version__ as version

        return "mypyc", version
    except ImportError:
        tool = "Cython" if module in PXD_TYPED_CORES else "mypyc"
        raise CompileError(f"compiling seavis_core.{module} needs {tool} (pip install -r requirements-build.lock), "
                           "or build with --pure-python") from None


def compiled_names(module):
    """File names of the extension of ``seavis_core.<module>``: the module, and mypyc's runtime for mypyc."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    if module in PXD_TYPED_CORES:
        return [f"{module}{suffix}"]
    return [f"{module}{suffix}", f"{module}__mypyc{suffix}"]


def _compile_key(module, compiler):
    """What a compiled ``module`` depends on: every core source and .pxd, the compiler and flags, the interpreter."""
    digest = hashlib.sha256()
    for part in (module, *compiler, COMPILE_CFLAGS, sys.version, sysconfig.get_config_var("EXT_SUFFIX") or ""):
        digest.update(part.encode() + b"\0")
    for source in sorted([*CORE.glob("*.py"), *CORE.glob("*.pxd")]):
        digest.update(source.name.encode() + b"\0" + source.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def _compile_command(module, compiler):
    """The command that compiles ``seavis_core/<module>.py`` in place, run in a copy of the package's parent."""
    if compiler == "mypyc":
        return [sys.executable, "-m", "mypyc", f"seavis_core/{module}.py"]
    # cythonize reads seavis_core/<module>.pxd beside the source; -i builds the extension in place.
    return [sys.executable, "-m", "Cython.Build.Cythonize", "-i", "-q", "-3", f"seavis_core/{module}.py"]


def compiled_core(module, cache=COMPILED_CACHE):
    """The extension files of ``seavis_core.<module>`` compiled for this interpreter.

    mypyc compiles it from its annotations, or Cython with the types of its ``.pxd``
    (:data:`PXD_TYPED_CORES`). Compiled once per state of the sources (:func:`_compile_key`)
    and kept in ``cache``.

    Parameters
    ----------
    module : str
        A name in :data:`COMPILED_CORES`, e.g. ``"vehicle"``.
    cache : Path
        Folder of compiled modules, one sub-folder per module and key.

    Returns
    -------
    list of Path
        The module's extension (``vehicle.<EXT_SUFFIX>``) and, from mypyc, its runtime
        (``vehicle__mypyc.<EXT_SUFFIX>``); see :func:`compiled_names`.

    Raises
    ------
    CompileError
        If the compiler is missing or fails; the message names the module and the log to read.
    """
    compiler, version = _compiler(module)
    cache = Path(cache)
    target = cache / f"{module}-{_compile_key(module, (compiler, version))}"
    files = [target / name for name in compiled_names(module)]
    if all(f.is_file() for f in files):
        return files
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{compiler}_{module}_", dir=cache) as workdir:
        shutil.copytree(CORE, Path(workdir) / "seavis_core", ignore=shutil.ignore_patterns("__pycache__", "data"))
        env = dict(os.environ, MYPYC_DEBUG_LEVEL="0",
                   CFLAGS=(os.environ.get("CFLAGS", "") + " " + COMPILE_CFLAGS).strip())
        done = subprocess.run(_compile_command(module, compiler), cwd=workdir, env=env,
                              capture_output=True, text=True)
        missing = [f.name for f in files if not (Path(workdir) / "seavis_core" / f.name).is_file()]
        if done.returncode != 0 or missing:
            log = cache / f"{module}.log"
            log.write_text(done.stdout + done.stderr, encoding="utf-8")
            raise CompileError(f"{compiler} could not compile seavis_core/{module}.py (exit status "
                               f"{done.returncode}{', no ' + ', '.join(missing) if missing else ''}); "
                               f"its output is in {log}")
        staged = Path(workdir) / "staged"
        staged.mkdir()
        for f in files:
            shutil.copy2(Path(workdir) / "seavis_core" / f.name, staged / f.name)
        try:
            staged.rename(target)
        except OSError:  # another build put it there first
            if not all(f.is_file() for f in files):
                raise
    for older in cache.glob(f"{module}-*"):  # compiled from sources that have changed since
        if older != target and older.is_dir():
            shutil.rmtree(older, ignore_errors=True)
    return files


def stage_resources(name, workdir, compiled=True):
    """Assemble, in ``workdir``, the project files of FMU ``name`` (everything but its script and pythonfmu).

    Parameters
    ----------
    name : str
        A key of :data:`FMUS`.
    workdir : Path
        An empty folder.
    compiled : bool
        Ship the :data:`COMPILED_CORES` among its modules compiled too (:func:`compiled_core`).

    Returns
    -------
    list of Path
        The kit's files, a ``seavis_core`` folder with only the needed modules (and their compiled
        extensions) and data, and the artefacts.
    """
    spec = FMUS[name]
    workdir = Path(workdir)
    core = workdir / "seavis_core"
    modules = core_modules(spec.script)
    for relative in (*modules, *spec.data):
        (core / relative).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(CORE / relative, core / relative)
    if compiled:
        for module in [m for m in COMPILED_CORES if f"{m}.py" in modules]:
            for extension in compiled_core(module):
                shutil.copy2(extension, core / extension.name)
    artefacts = workdir / "artefacts"
    artefacts.mkdir()
    return [*(SLAVES / kit for kit in KIT), core, *(built_artefact(make, artefacts) for make in spec.artefacts)]


def _artefact_identity(make):
    """Which artefact ``make`` writes: its qualified name and the values it closes over (``gain_table``'s name).

    A value whose ``repr`` is not stable (an object at an address) makes every build's identity new: no reuse.
    """
    cells = tuple(repr(cell.cell_contents) for cell in (make.__closure__ or ()))
    return f"{make.__module__}.{make.__qualname__}{cells}"


def _artefact_key(make):
    """What the artefact ``make`` writes depends on: which it is, the sources it can read, the interpreter, the
    libraries."""
    from importlib.metadata import version

    digest = hashlib.sha256()
    for part in (_artefact_identity(make), sys.version, *(f"{name} {version(name)}" for name in ARTEFACT_LIBRARIES)):
        digest.update(part.encode() + b"\0")
    for source in sorted([Path(__file__).resolve(), *CORE.rglob("*.py"), *CORE.rglob("*.pxd"),
                          *(CORE / "data").rglob("*"), *(HERE / "seavis_design").rglob("*.py")]):
        if source.is_file() and "__pycache__" not in source.parts:
            digest.update(source.relative_to(HERE.parent).as_posix().encode() + b"\0" + source.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def built_artefact(make, workdir, cache=ARTEFACT_CACHE):
    """The file the artefact function ``make`` writes (a gain table), made once per state of its sources.

    The controllers' gain tables take most of a build's time, and the FMI 2.0 and FMI 3.0 builds ship the
    same ones: the first build keeps each in ``cache`` under :func:`_artefact_key`, later builds copy it
    into ``workdir``.

    Returns
    -------
    Path
        The file in ``workdir``.
    """
    label = hashlib.sha256(_artefact_identity(make).encode()).hexdigest()[:8]  # one folder name per artefact
    target = Path(cache) / f"{label}-{_artefact_key(make)}"
    kept = sorted(target.glob("*")) if target.is_dir() else []
    if len(kept) == 1:
        return Path(shutil.copy2(kept[0], Path(workdir) / kept[0].name))
    made = Path(make(workdir))
    Path(cache).mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{label}_", dir=cache) as staging:
        staged = Path(staging) / "kept"
        staged.mkdir()
        shutil.copy2(made, staged / made.name)
        try:
            staged.rename(target)
        except OSError:  # another build kept it first
            pass
    for older in Path(cache).glob(f"{label}-*"):  # made from sources that have changed since
        if older != target and older.is_dir():
            shutil.rmtree(older, ignore_errors=True)
    return made


#: The FMI versions built (``--fmi``): pythonfmu builds 2.0, pythonfmu3 builds 3.0.
FMI_VERSIONS = ("2", "3")
#: Beside the kit in an FMI 3.0 FMU's resources: its FMI version, which the kit reads
#: (``seavis_slavekit.FMI_VERSION_FILE``).
FMI_VERSION_FILE = "seavis_fmi_version.txt"
#: The FMI 3.0 entry module of an FMU (:func:`fmi3_entry`); pythonfmu3 finds its class by the line ``class ...``.
FMI3_ENTRY = '''"""FMI 3.0 entry of the {name} FMU, written by components/build_fmus.py --fmi 3.

Its slave is {name} of {script}, the slave script of the FMI 2.0 build, here on the slave kit's
FMI 3.0 flavour ({version_file}). pythonfmu3 instantiates the class that this file's class
statement names; the script is imported as the module {module}, a name of its own, so that the
FMI 2.0 build of the same FMU runs in the same process.
"""

import importlib.util
import os
import sys

from pythonfmu3 import Fmi3Slave

_spec = importlib.util.spec_from_file_location(
    "{module}", os.path.join(os.path.dirname(os.path.abspath(__file__)), "{script}"))
_script = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = _script
_spec.loader.exec_module(_script)


class {name}(_script.{name}, Fmi3Slave):
    """{name} of {script} (FMI 3.0)."""
'''


def fmi3_modules(name):
    """``(entry, script)``: the module names of FMU ``name``'s FMI 3.0 entry and of its slave script in it."""
    stem = Path(FMUS[name].script).stem
    return f"{stem}_fmi3", f"{stem}_fmi3_slave"


def fmi3_entry(name, folder):
    """Write FMU ``name``'s FMI 3.0 entry module (:data:`FMI3_ENTRY`) into ``folder``; return its path."""
    entry, module = fmi3_modules(name)
    path = Path(folder) / f"{entry}.py"
    path.write_text(FMI3_ENTRY.format(name=name, script=FMUS[name].script, module=module,
                                      version_file=FMI_VERSION_FILE), encoding="utf-8")
    return path


@contextmanager
def _imports_from_the_source_tree(script, *modules):
    """Import the shared modules from ``components/`` while building, and give back the caller's afterwards.

    pythonfmu imports the slave script to describe it, in this process. In a process that has run
    FMUs, ``sys.path`` starts with their resources folders and the module cache holds their copies
    (each with only its own cores); the build must see the source tree's instead. The script's
    header then points the shared modules at the build's temporary folder, which is deleted
    afterwards, so the caller's modules and path are restored when the build is done.
    """
    names = {"seavis_core", "seavis_design", "seavis_resources", "seavis_slavekit", Path(script).stem, *modules}

    def ours(module_name):
        return module_name.split(".")[0] in names

    saved_path = list(sys.path)
    saved_modules = {module_name: module for module_name, module in sys.modules.items() if ours(module_name)}
    for module_name in saved_modules:
        del sys.modules[module_name]
    sys.path.insert(0, str(HERE))
    try:
        yield
    finally:
        sys.path[:] = saved_path
        for module_name in [m for m in sys.modules if ours(m)]:
            del sys.modules[module_name]
        sys.modules.update(saved_modules)


def build(name, dest, compiled=True, fmi="2"):
    """Build FMU ``name`` into the folder ``dest``; return the ``.fmu`` path.

    ``compiled=False`` ships the core modules as sources only (``--pure-python``). ``fmi="3"``
    builds it for FMI 3.0 with pythonfmu3 (see the module docstring).
    """
    if fmi == "3":
        return _build_fmi3(name, dest, compiled)
    script = FMUS[name].script
    with _imports_from_the_source_tree(script), tempfile.TemporaryDirectory(prefix=f"seavis_{name}_") as workdir:
        fmu = FmuBuilder.build_FMU(
            SLAVES / script,
            dest=Path(dest) / f"{name}.fmu",
            project_files=stage_resources(name, workdir, compiled=compiled),
            needsExecutionTool="true",
        )
    add_bytecode(fmu)
    return fmu


def _build_fmi3(name, dest, compiled):
    """:func:`build` for FMI 3.0: the same resources, the slave script beside its entry, the version file."""
    from pythonfmu3.builder import FmuBuilder as Fmi3Builder

    script = FMUS[name].script
    with _imports_from_the_source_tree(script, *fmi3_modules(name)), \
            tempfile.TemporaryDirectory(prefix=f"seavis_{name}_fmi3_") as workdir:
        staged = Path(workdir) / "fmi3"
        staged.mkdir()
        version_file = staged / FMI_VERSION_FILE
        version_file.write_text("3.0\n", encoding="utf-8")
        fmu = Fmi3Builder.build_FMU(
            fmi3_entry(name, staged),
            dest=Path(dest),
            project_files=[*stage_resources(name, workdir, compiled=compiled), SLAVES / script, version_file],
            needsExecutionTool=True,
            canHandleVariableCommunicationStepSize=True,  # as the FMI 2.0 build (pythonfmu3's default is lost)
        )
    add_bytecode(fmu)
    return fmu


def add_bytecode(fmu):
    """Add checked-hash bytecode of every ``resources/**.py`` of the archive ``fmu`` (see the module docstring)."""
    fmu = Path(fmu)
    tag = sys.implementation.cache_tag
    with tempfile.TemporaryDirectory(prefix="seavis_pyc_") as workdir:
        rebuilt = Path(workdir) / fmu.name
        with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as target:
            names = set(source.namelist())
            for info in source.infolist():
                data = source.read(info)
                target.writestr(info, data)
                member = Path(info.filename)
                if member.parts[0] != "resources" or member.suffix != ".py":
                    continue
                cached = (member.parent / "__pycache__" / f"{member.stem}.{tag}.pyc").as_posix()
                if cached in names:
                    continue
                staged = Path(workdir) / "src" / member
                staged.parent.mkdir(parents=True, exist_ok=True)
                staged.write_bytes(data)
                compiled = Path(workdir) / "pyc" / cached
                py_compile.compile(str(staged), cfile=str(compiled), dfile=info.filename, doraise=True,
                                   invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
                target.write(compiled, cached)
        shutil.move(str(rebuilt), str(fmu))


def main(argv: Optional[list] = None):
    """Build the FMUs named in ``argv`` (default: all of :data:`FMUS`)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", choices=[*FMUS, []], help="FMUs to build (default: all)")
    parser.add_argument("--fmi", choices=FMI_VERSIONS, default="2",
                        help="FMI version: 2 (FMI 2.0, pythonfmu) or 3 (FMI 3.0, pythonfmu3) (default: 2)")
    parser.add_argument("--dest", help="output folder (default: fmus for --fmi 2, fmus3 for --fmi 3)")
    parser.add_argument("--pure-python", action="store_true",
                        help=f"ship the core modules as Python sources only, without the mypyc-compiled "
                             f"{', '.join(COMPILED_CORES)} (same results, slower)")
    args = parser.parse_args(argv)
    args.dest = args.dest or ("fmus3" if args.fmi == "3" else "fmus")
    Path(args.dest).mkdir(parents=True, exist_ok=True)
    names = args.names or list(FMUS)
    if len(names) == 1:
        try:
            print(f"built {build(names[0], args.dest, compiled=not args.pure_python, fmi=args.fmi)}")
        except CompileError as error:
            sys.exit(f"build_fmus.py: {names[0]}: {error}")
        return
    # One process per FMU: building imports the slave script, whose import header re-points the
    # shared modules at the FMU's temporary build folder.
    for name in names:
        subprocess.run([sys.executable, __file__, "--fmi", args.fmi, "--dest", args.dest,
                        *(["--pure-python"] * args.pure_python), name], check=True)


if __name__ == "__main__":
    main()
