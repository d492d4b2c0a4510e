"""Issue 23: a property-based fuzzer of the command line, over every option of every command.

Hypothesis draws a command, any of its options (found in the parser itself, so an option added later is fuzzed
too), values for them -- extreme numbers (+-inf, NaN, 1e308, -1, 0, 2**63), odd strings (control characters,
bytes that are not UTF-8, 300-byte names, 5000-byte paths, /proc and /dev), sound values now and then -- and an
odd environment (TMPDIR missing or a file, an ASCII-only stdout, stdout closed or on a full device). Each example
is the real CLI in a child process, in a folder of its own. It asserts:

* no traceback, and exit status 0, 1 (a run that failed) or 2 (refused);
* with 1 or 2, standard error says why in whole lines that each name a file or option (``WHERE: ...``); one line
  for a failed run;
* nothing is written outside the command's output (``--out``, or its default under ``reports/``; ``--sources``
  and ``--ssp-dir`` for ``export`` and ``build-ssp``), and TMPDIR is left empty.

Examples: ``CLI_FUZZ_EXAMPLES`` if set; else 60 in CI (``CI=true``: under a minute, the same examples every
time) and 200 locally (about five minutes, new ones every time).
"""

import argparse
import os
import re
import subprocess

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from hardening_support import ROOT, cli_command, cli_env, lag_ssp
from orchestrator.cli.main import build_parser

EXAMPLES = int(os.environ.get("CLI_FUZZ_EXAMPLES") or (60 if os.environ.get("CI") == "true" else 200))
#: A child that is still running after this long is a failure (a drawn value that makes a command hang).
CHILD_TIMEOUT = 120

NUMBERS = ["inf", "-inf", "nan", "NaN", "1e308", "-1e308", "1e-320", "-1", "0", "-0", str(2 ** 63), str(-2 ** 63 - 1),
           str(2 ** 64), "9" * 400, "9" * 5000, "1e3", "0x10", "1_0", "", " ", "\u0663", "0.05", "1", "2", "0.01"]
ODD_TEXT = ["", " ", "-", "--", "\x01\x02", "\x1b[31mred", "tab\there", "line\nbreak", "\x7f", "é", "\u202e",
            "\udcff\udcfe",  # bytes that are not UTF-8, as Python hands them over (surrogateescape)
            "x" * 300, "a.b", "a.b=", "=1", "first.tau=1e308", "first.tau=nan", "first.tau=0.1,0.2",
            "first.u=1", "first.y", "second.tau=-1", "x.y=1,,2", "a" * 5000]
ODD_PATHS = ["n" * 300, "/tmp/" + "/".join(["p" * 200] * 25), "/proc/self", "/dev/null", "/dev/full", "/", ".", "..",
             "", " ", "out\x01dir", "\udcff\udcfe", "a_file", "a_file/below", "missing/deeper/still", "loop/x",
             "reports"]


@pytest.fixture(scope="module")
def world(test_fmus, tmp_path_factory):
    """What the drawn values may point at: a tiny system, its FMU, a results folder, a system file."""
    folder = tmp_path_factory.mktemp("world")
    tiny = lag_ssp(test_fmus["Lag"], folder / "tiny.ssp", name="tiny", stop=0.05)
    results = folder / "results"
    done = subprocess.run(cli_command("run", tiny, "--out", results, "--quiet"), cwd=folder, env=cli_env(),
                          capture_output=True, text=True, timeout=CHILD_TIMEOUT)
    assert done.returncode == 0, done.stderr
    system_file = folder / "tiny_system.py"
    system_file.write_text("from orchestrator.ssp.builder import SystemBuilder\n\ndef system():\n"
                           f"    return SystemBuilder('tiny', stop_time=0.05, base_step=0.01).add('first', "
                           f"{str(test_fmus['Lag'])!r}).build()\n")
    return {"system": str(tiny), "fmu": str(test_fmus["Lag"]), "results": str(results), "file": str(system_file),
            "fmus": str(ROOT / "fmus")}


def commands():
    """``{command: [(option strings, action)]}`` of every command, read from the parser."""
    parser, _ = build_parser()
    sub = next(action for action in parser._actions if isinstance(action, argparse._SubParsersAction))
    found = {}
    for name, command in sub.choices.items():
        found[name] = [action for action in command._actions if not isinstance(action, argparse._HelpAction)]
    return found


COMMANDS = commands()
#: Options that start what can take long with a sound value (Dask, a campaign on a cluster): drawn unsound only.
NEVER_SOUND = {"--workers": ["-1", "nan", str(2 ** 63), "1e3", "", "x"], "--scheduler": ["tcp://127.0.0.1:1", "", "x",
                                                                                        "tcp://[::1", "ws://h:1"]}
#: Number options whose sound values would make a long run: drawn from NUMBERS (most refused, the rest small).
TIME_LIKE = {"--stop-time", "--start-time", "--output-interval", "--stop-time-scale", "--seeds", "--base-seed",
             "--processes", "--jobs"}


def value_strategy(action, world):
    option = action.option_strings[0] if action.option_strings else action.dest
    if option in NEVER_SOUND:
        return st.sampled_from(NEVER_SOUND[option])
    if action.choices:
        return st.sampled_from(list(action.choices) + ODD_TEXT[:12])
    if option in TIME_LIKE:
        return st.sampled_from(NUMBERS)
    if action.dest in ("system", "systems"):
        return st.sampled_from([world["system"]] * 4 + [world["fmu"], world["results"]] + ODD_PATHS)
    if action.dest == "fmu":
        return st.sampled_from([world["fmu"]] * 3 + [world["system"]] + ODD_PATHS)
    if action.dest == "folders":
        return st.sampled_from([world["results"]] * 4 + [world["system"]] + ODD_PATHS)
    if action.dest == "name":  # export NAME
        return st.sampled_from(["ledges", world["file"], world["file"] + ":nothing", world["system"]] + ODD_TEXT)
    if action.dest in ("fmus", "fmu_dir"):
        return st.sampled_from([world["fmus"]] * 2 + ODD_PATHS)
    if action.dest in ("out", "sources", "ssp_dir", "reference_logs"):
        return st.sampled_from(["out/x", "out/x.ssp", "out"] * 3 + ODD_PATHS)
    return st.sampled_from(ODD_TEXT + ["first.tau=0.2", "first.tau", "first.y"])


@st.composite
def command_lines(draw, world):
    name = draw(st.sampled_from(sorted(COMMANDS)))
    argv = [name]
    for action in (a for a in COMMANDS[name] if not a.option_strings):  # first: a many-valued option would take them
        count = draw(st.integers(1, 2)) if action.nargs in ("+", "*") else 1
        argv += [draw(value_strategy(action, world)) for _ in range(count)]
    optional = [a for a in COMMANDS[name] if a.option_strings and not isinstance(a, argparse._VersionAction)]
    chosen = draw(st.lists(st.sampled_from(optional), max_size=4, unique_by=lambda a: a.dest)) if optional else []
    chosen += [a for a in optional if a.required and a not in chosen]
    if name == "paper":  # the reproduction takes minutes: its systems are never found (checked after the options)
        chosen = [a for a in chosen if a.dest != "ssp_dir"]
        argv += ["--ssp-dir", "no_systems_here"]
    if name == "sweep" and not any(a.dest == "workers" for a in chosen):
        argv += ["--workers", "0"]  # in this process: Dask's start-up is seconds per example
    if name == "build-ssp" and not any(a.dest == "fmus" for a in chosen):
        argv += ["--fmus", "no_fmus_here"]  # writing the SSPs of every scenario takes long
    for action in chosen:
        option = action.option_strings[-1]
        if action.nargs == 0:
            argv.append(option)
        elif action.nargs in ("+", "*"):
            argv += [option] + [draw(value_strategy(action, world)) for _ in range(draw(st.integers(1, 2)))]
        else:  # `--opt=value`: a value that starts with '-' is still a value
            argv.append(f"{option}={draw(value_strategy(action, world))}")
    return argv


ENVIRONMENTS = ["plain", "tmpdir_missing", "tmpdir_a_file", "ascii_stdout", "stdout_closed", "stdout_full"]
#: Lines a command writes to stderr that are progress, not problems (the last line of a finished run or campaign).
PROGRESS = re.compile(r"x real time, done in |cases/min|^paper: \d+ runs|^running \d+ case|^Dask|^starting \d+ local")
PROBLEM_LINE = re.compile(r"^\S.*?: ")


def tree(folder):
    listing = set()
    for base, folders, files in os.walk(folder):
        for name in folders + files:
            listing.add(os.path.relpath(os.path.join(base, name), folder))
    return listing


def outputs_of(argv):
    """The paths a command line may write (relative to its folder): its output options, else its default."""
    allowed = ["reports"]
    for i, word in enumerate(argv):
        for option in ("--out", "--sources", "--ssp-dir"):
            if word == option and i + 1 < len(argv):
                allowed.append(argv[i + 1])
            elif word.startswith(option + "="):
                allowed.append(word.split("=", 1)[1])
    if argv[0] == "build-ssp" and not any(w.startswith("--ssp-dir") for w in argv):
        allowed.append("ssp")
    return [os.path.normpath(path) for path in allowed if path and not os.path.isabs(path)]


def run_child(argv, environment, folder):
    env = {**cli_env(), "TMPDIR": str(folder / "tmp")}
    (folder / "tmp").mkdir()
    if environment == "tmpdir_missing":
        env["TMPDIR"] = str(folder / "no_such_tmp")
    elif environment == "tmpdir_a_file":
        env["TMPDIR"] = str(folder / "a_file")
    elif environment == "ascii_stdout":
        env["PYTHONIOENCODING"] = "ascii"
    stdout = subprocess.PIPE
    if environment == "stdout_full":
        stdout = open("/dev/full", "w")
    command = cli_command(*argv)
    if environment == "stdout_closed":  # the child starts with file descriptor 1 closed
        return subprocess.run(command, cwd=folder, env=env, stderr=subprocess.PIPE, timeout=CHILD_TIMEOUT,
                              stdin=subprocess.DEVNULL, preexec_fn=lambda: os.close(1)), env
    try:
        return subprocess.run(command, cwd=folder, env=env, stdout=stdout, stderr=subprocess.PIPE,
                              timeout=CHILD_TIMEOUT, stdin=subprocess.DEVNULL), env
    finally:
        if stdout is not subprocess.PIPE:
            stdout.close()


@pytest.fixture(scope="module")
def counter():
    return [0]


def test_no_command_line_gets_a_traceback_or_writes_outside_its_output(world, tmp_path_factory, counter):
    @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=os.environ.get("CI") == "true",
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(argv=command_lines(world), environment=st.sampled_from(ENVIRONMENTS))
    # Found by a local run: a label of bytes that are not UTF-8 reached the report's writer (a traceback).
    @example(argv=["compare", world["results"], "--label=\udcff\udcfe"], environment="plain")
    def check(argv, environment):
        counter[0] += 1
        folder = tmp_path_factory.mktemp(f"example{counter[0]}")
        (folder / "a_file").write_text("a file, where a folder may be expected\n")
        os.symlink(folder / "loop", folder / "loop")
        before = tree(folder)
        done, env = run_child(argv, environment, folder)
        stderr = done.stderr.decode("utf-8", "replace")
        where = f"argv={argv!r} environment={environment}: exit {done.returncode}\n{stderr[-3000:]}"
        assert "Traceback" not in stderr, where
        assert done.returncode in (0, 1, 2), where
        lines = [line for line in stderr.splitlines() if line and not PROGRESS.search(line)]
        if done.returncode in (1, 2):
            assert lines, where
            assert all(PROBLEM_LINE.match(line) for line in lines), where
        if done.returncode == 1 and argv[0] == "run":
            assert len(lines) == 1, where
        allowed = outputs_of(argv)
        written = {path for path in tree(folder) - before if not path.startswith("tmp") and not any(
            path == out or path.startswith(out + "/") or out.startswith(path + "/") for out in allowed)}
        assert not written, f"written outside the output: {sorted(written)[:5]}; {where}"
        assert os.listdir(folder / "tmp") == [], f"left in TMPDIR: {os.listdir(folder / 'tmp')}; {where}"

    check()
