"""What a C host (OMSimulator, any FMI importer not written in Python) needs to load our FMUs.

pythonfmu's FMU binary does not link libpython: its ``Py*`` symbols must
already be in the host process. A minimal FMI 2.0 host written in C (below)
shows it: without ``LD_PRELOAD`` of libpython, ``dlopen`` fails with an
undefined ``_Py...`` symbol; with ``LD_PRELOAD=<LIBDIR>/<LDLIBRARY>`` (and numpy
on the embedded interpreter's path) the Environment FMU runs and returns the
right value. docs/INTEROP.md, "What every host needs", describes the recipe.

Observed and accepted here: after ``fmi2FreeInstance`` the process may abort
at exit, in pythonfmu's ``finalizePythonInterpreter`` and numpy's bundled
libgfortran finalisers (valgrind shows an invalid read in the former); every
result was already produced.
"""

import os
import shutil
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

HOST_C = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2Component;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...) {
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, status, category);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

typedef fmi2Component (*instantiate_t)(const char *, int, const char *, const char *,
                                       const fmi2CallbackFunctions *, int, int);
typedef int (*setup_t)(fmi2Component, int, double, double, int, double);
typedef int (*mode_t_)(fmi2Component);
typedef int (*step_t)(fmi2Component, double, double, int);
typedef int (*get_t)(fmi2Component, const unsigned int *, size_t, double *);
typedef void (*free_t)(fmi2Component);

int main(int argc, char **argv) {
    /* host BINARY GUID RESOURCE_URI VALUE_REFERENCE STEP STEPS: print the output after STEPS steps */
    if (argc != 7) return 2;
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 1; }
    instantiate_t instantiate = (instantiate_t)dlsym(lib, "fmi2Instantiate");
    setup_t setup = (setup_t)dlsym(lib, "fmi2SetupExperiment");
    mode_t_ enter = (mode_t_)dlsym(lib, "fmi2EnterInitializationMode");
    mode_t_ leave = (mode_t_)dlsym(lib, "fmi2ExitInitializationMode");
    step_t step = (step_t)dlsym(lib, "fmi2DoStep");
    get_t get = (get_t)dlsym(lib, "fmi2GetReal");
    mode_t_ terminate = (mode_t_)dlsym(lib, "fmi2Terminate");
    free_t release = (free_t)dlsym(lib, "fmi2FreeInstance");
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("instance", 1 /* fmi2CoSimulation */, argv[2], argv[3], &callbacks, 0, 0);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 1; }
    unsigned int vr = (unsigned int)atoi(argv[4]);
    double h = atof(argv[5]), value = 0.0;
    int n = atoi(argv[6]);
    if (setup(c, 0, 0.0, 0.0, 0, 0.0) > 1 || enter(c) > 1 || leave(c) > 1) {
        fprintf(stderr, "init failed\n");
        return 1;
    }
    for (int k = 0; k < n; k++)
        if (step(c, k * h, h, 1) > 1) { fprintf(stderr, "fmi2DoStep failed at step %d\n", k); return 1; }
    if (get(c, &vr, 1, &value) > 1) { fprintf(stderr, "fmi2GetReal failed\n"); return 1; }
    printf("%.17g\n", value);
    fflush(stdout);
    terminate(c);
    release(c);
    return 0;
}
"""

COMPILER = shutil.which("cc") or shutil.which("gcc")
LIBPYTHON = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")

pytestmark = [
    pytest.mark.skipif(COMPILER is None, reason="no C compiler"),
    pytest.mark.skipif(not sysconfig.get_config_var("Py_ENABLE_SHARED") or not LIBPYTHON.is_file(),
                       reason="this Python has no shared libpython to preload"),
]


@pytest.fixture(scope="module")
def host(tmp_path_factory, fmu_dir):
    folder = tmp_path_factory.mktemp("c_host")
    (folder / "host.c").write_text(HOST_C)
    subprocess.run([COMPILER, "-O1", "-o", str(folder / "host"), str(folder / "host.c"), "-ldl"], check=True,
                   capture_output=True)
    fmu = folder / "Environment"
    with zipfile.ZipFile(fmu_dir / "Environment.fmu") as archive:
        archive.extractall(fmu)
    md = read_model_description(str(fmu))
    reference = next(v.valueReference for v in md.modelVariables if v.name == "U")
    command = [str(folder / "host"), str(fmu / "binaries" / "linux64" / "Environment.so"), md.guid,
               (fmu / "resources").as_uri(), str(reference), "0.005", "20"]
    return command, folder


def _environment(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    env.update(extra)
    return env


def test_without_libpython_preloaded_the_fmu_does_not_load(host):
    command, folder = host
    done = subprocess.run(command, cwd=folder, env=_environment(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert "dlopen failed" in done.stderr and "undefined symbol: _Py" in done.stderr, done.stderr


def test_with_libpython_preloaded_the_fmu_runs(host):
    command, folder = host
    site_packages = sysconfig.get_paths()["purelib"]  # where numpy is for this interpreter (the venv)
    done = subprocess.run(command, cwd=folder, env=_environment(LD_PRELOAD=str(LIBPYTHON), PYTHONPATH=site_packages),
                          capture_output=True, text=True, timeout=60)
    # U after 20 steps of 5 ms on the 0 -> 5 m/s ramp over 1 s
    assert float(done.stdout.split()[0]) == pytest.approx(0.5, abs=1e-12), done.stderr
    assert done.returncode in (0, -6, 134), done.stderr  # -6/134: the abort at exit (see the module docstring)
