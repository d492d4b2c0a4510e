"""Can this FMU be instantiated here? Answered without risking the master's process.

An FMU's binary runs in the process that loads it: a corrupt shared library,
or a pythonfmu FMU whose slave script is missing, kills that process with
SIGSEGV. So before the master loads an FMU, :func:`probe_fmus`

1. checks statically that the archive has a binary for this platform, named
   after its ``modelIdentifier`` (:func:`binary_problems`);
2. loads and instantiates it in a child process (``python -m
   orchestrator.fmi.probe FMU FOLDER``, the folder made and removed by the parent, so
   that a crash leaves nothing behind), which reports back one line of JSON; a child
   that dies by a signal, exits without an answer or takes longer than
   :data:`PROBE_TIMEOUT_S` is a problem naming the FMU; one ended by SIGTERM
   or SIGINT is the command being stopped (the child ignores SIGINT: a
   terminal's Ctrl-C is the parent's to handle).

A successful probe is remembered by the FMU's content (sha256), the
interpreter and the platform in ``$XDG_CACHE_HOME/orchestrator/probed/``
(``~/.cache`` by default), so each FMU costs one child process per machine,
not one per run. When that folder cannot be written, every run probes again.
Within one process an FMU file that passed (same path, size and modification
time) is not checked again, so a process that builds many executions (a
campaign worker after a failed case) does not hash the FMUs each time.
"""

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ..errors import InputError, Problem

#: Seconds a child may take to load and instantiate one FMU.
PROBE_TIMEOUT_S = 120
#: Bump to forget every remembered probe (what a probe checks changed).
PROBE_VERSION = 1

#: FMU files that passed in this process: (real path, size, modification time in ns).
_PASSED = set()


def _platform(fmi3=False):
    """This platform's binaries folder (FMI 2.0's ``linux64``, FMI 3.0's ``x86_64-linux``) and library extension."""
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    return platform_tuple if fmi3 else platform, sharedLibraryExtension


def binary_problems(fmu, display, model_identifier):
    """The archive's binary for this platform, by its ``modelIdentifier``: a list of problems (empty: found).

    Parameters
    ----------
    fmu : path-like
        The ``.fmu`` (already through :func:`~orchestrator.archive.check_fmu_archive`).
    display : str
        How problems name the FMU (e.g. ``ssp/x.ssp (resources/Lag.fmu)``).
    model_identifier : str
        From ``CoSimulation/@modelIdentifier``.
    """
    from .model_description import is_fmi3, load_model_description

    platform, extension = _platform(is_fmi3(load_model_description(fmu, display)))
    expected = f"binaries/{platform}/{model_identifier}{extension}"
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
    if expected in names:
        return []
    here = sorted(n for n in names if n.startswith(f"binaries/{platform}/") and n.endswith(extension))
    if here:
        return [Problem(display, "CoSimulation modelIdentifier",
                        f"'{model_identifier}' names {expected}, which the FMU lacks (it has "
                        f"{', '.join(here)})", "rebuild the FMU; modelIdentifier must match its binary's name")]
    platforms = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
    return [Problem(display, f"binaries/{platform}", f"the FMU has no binary for this platform ({platform}); it has "
                    f"{', '.join(platforms) if platforms else 'none'}", f"build the FMU for {platform}")]


def _cache_folder():
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "orchestrator" / "probed"


def _key(fmu):
    digest = hashlib.sha256()
    with open(fmu, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    digest.update(f"{PROBE_VERSION}|{sys.executable}|{sys.version}|{_platform()[0]}".encode())
    return digest.hexdigest()


def _file_key(fmu):
    stat = os.stat(fmu)
    return os.path.realpath(fmu), stat.st_size, stat.st_mtime_ns


def _remembered(key):
    return (_cache_folder() / key).is_file()


def _remember(key):
    try:
        folder = _cache_folder()
        folder.mkdir(parents=True, exist_ok=True)
        (folder / key).write_text("ok\n")
    except OSError:  # a read-only home: probe again next time
        pass


def temporary_folder(prefix):
    """A new temporary folder (``tempfile.mkdtemp``); :class:`InputError` naming TMPDIR when none can be made."""
    try:
        return tempfile.mkdtemp(prefix=prefix)
    except OSError as error:
        where = os.environ.get("TMPDIR") or tempfile.gettempdir()
        raise InputError([Problem("TMPDIR", where, f"cannot hold a temporary folder: {error.strerror or error}",
                                  "set TMPDIR to a folder you can write to")]) from None


def _child_problem(fmu, display, instance):
    """Run the child for one FMU; a problem, or None when it was instantiated.

    The child extracts the FMU into a folder made and removed here: a
    binary that kills the child leaves nothing behind in TMPDIR.
    """
    import shutil

    package_root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([package_root] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    folder = temporary_folder("orchestrator_probe_")
    try:
        done = subprocess.run([sys.executable, "-m", "orchestrator.fmi.probe", str(fmu), folder], capture_output=True,
                              text=True, timeout=PROBE_TIMEOUT_S, env=env, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return Problem(display, instance, f"loading and instantiating the FMU took longer than {PROBE_TIMEOUT_S} s",
                       "check the FMU's binary and resources")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    stopped = _stopped_by(done.returncode)
    if stopped is not None:  # SIGTERM sent to the child (by a signal to the group): the command is being stopped
        raise stopped
    answer = None
    for line in done.stdout.splitlines():
        if line.startswith("{"):
            try:
                answer = json.loads(line)
            except ValueError:
                pass
    if done.returncode < 0:
        import signal

        try:
            name = signal.Signals(-done.returncode).name
        except ValueError:
            name = f"signal {-done.returncode}"
        return Problem(display, instance, f"the FMU's binary crashed ({name}) while being loaded and instantiated "
                       "(a corrupt shared library, or a pythonfmu FMU whose slave script is missing)",
                       "rebuild the FMU")
    if answer is None or done.returncode not in (0, 3):
        return Problem(display, instance, f"the check that loads the FMU ended with status {done.returncode} and "
                       "no answer", "rebuild the FMU")
    if not answer.get("ok"):
        return Problem(display, instance, f"cannot be instantiated: {answer.get('error', 'unknown error')}",
                       "fix or rebuild the FMU")
    return None


def _stopped_by(returncode):
    """The interruption for a child ended by SIGTERM or SIGINT (not the FMU's fault), else None."""
    import signal

    from ..termination import interruption

    if returncode in (-signal.SIGTERM, -signal.SIGINT):
        return interruption(-returncode)
    return None


def probe_fmus(fmus):
    """Check that every FMU loads and instantiates, in child processes (see the module docstring).

    Parameters
    ----------
    fmus : iterable of (path, display, instance, model_identifier)
        Each FMU file with how to name it, the first instance using it and
        its ``modelIdentifier``; a file given twice is probed once.

    Raises
    ------
    InputError
        With one problem per FMU that cannot be instantiated.
    """
    pending, problems, seen = [], [], set()
    for fmu, display, instance, model_identifier in fmus:
        real = os.path.realpath(fmu)
        if real in seen:
            continue
        seen.add(real)
        if _file_key(fmu) in _PASSED:
            continue
        static = binary_problems(fmu, display, model_identifier)
        if static:
            problems.extend(static)
            continue
        key = _key(fmu)
        if _remembered(key):
            _PASSED.add(_file_key(fmu))
        else:
            pending.append((fmu, display, instance, key))
    if pending:
        with ThreadPoolExecutor(max_workers=min(len(pending), os.cpu_count() or 1)) as pool:
            answers = list(pool.map(lambda item: _child_problem(*item[:3]), pending))
        for (fmu, display, instance, key), problem in zip(pending, answers):
            if problem is None:
                _remember(key)
                _PASSED.add(_file_key(fmu))
            else:
                problems.append(problem)
    if problems:
        raise InputError(problems)


def _probe_here(fmu, folder):
    """In the child: extract ``fmu`` into ``folder`` (the parent's, removed by it), load, instantiate and free it.

    The answer as a dict.
    """
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    from .slave import fmi_callbacks
    from ..archive import extract_archive
    from .model_description import is_fmi3, load_model_description

    description = load_model_description(fmu)
    extract_archive(fmu, folder)  # into the parent's folder: a crash here must not leave it behind
    messages = []
    callbacks = fmi_callbacks(messages)
    fmi3 = is_fmi3(description)
    try:
        slave = (FMU3Slave if fmi3 else FMU2Slave)(guid=description.guid, unzipDirectory=folder,
                                                   modelIdentifier=description.coSimulation.modelIdentifier,
                                                   instanceName="probe")
        if fmi3:
            slave.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: messages.append(
                message.decode("utf-8", "replace") if message else ""))
        else:
            slave.instantiate(loggingOn=True, callbacks=callbacks)
    except Exception as error:  # noqa: BLE001 - fmpy raises bare Exception; the FMU's words explain it
        said = [m for m in messages if m and "PyObject_CallMethod" not in m]
        detail = " | ".join(" ".join(m.split()) for m in said[-3:]).replace(folder + os.sep, "")
        return {"ok": False, "error": f"{' '.join(str(error).split())}" + (f": {detail}" if detail else "")}
    # not freeInstance(): see FmuSlave.close
    (slave.fmi3FreeInstance if fmi3 else slave.fmi2FreeInstance)(slave.component)
    return {"ok": True}


def main(argv):
    """``python -m orchestrator.fmi.probe FMU FOLDER``: print one JSON line; exit 0 (instantiated) or 3 (not).

    Ctrl-C at a terminal reaches the child too; the parent, which decides what an interruption means, handles
    it, so the child ignores SIGINT (a probe takes a moment).
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        answer = _probe_here(argv[0], argv[1])
    except InputError as error:
        answer = {"ok": False, "error": " ".join(error.lines())}
    except Exception as error:  # noqa: BLE001 - whatever the FMU did, the parent gets one line
        answer = {"ok": False, "error": " ".join(f"{type(error).__name__}: {error}".split())}
    print(json.dumps(answer), flush=True)
    os._exit(0 if answer["ok"] else 3)  # no interpreter finalisation after an FMU ran (see cli.end_process)


if __name__ == "__main__":
    main(sys.argv[1:])
