"""Issue 23, classes 4 to 8: what the operating system refuses, numbers at their extremes, text XML cannot hold,
a summary that cannot be printed, and the smaller ones.

Every refusal is one line naming the option (or the parameter), exit 2, nothing written; a finished command's exit
status is what it did, whatever became of its standard output. Real processes, files, mounts and FMUs.
"""

import json
import os
import subprocess

import pytest

from hardening_support import cli, cli_command, cli_env, lag_ssp, refused, remake_zip
from orchestrator.ssp.builder import SystemBuilder
from orchestrator.cli.export import export_system

NAME_300 = "n" * 300
PATH_5000 = "/tmp/" + "/".join(["p" * 200] * 25)


@pytest.fixture(scope="module")
def lags(test_fmus, tmp_path_factory):
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("lags") / "lags.ssp")


@pytest.fixture(scope="module")
def results(lags, tmp_path_factory):
    """A results folder of a finished run (for compare)."""
    out = tmp_path_factory.mktemp("results") / "run"
    done = cli("run", lags, "--out", out, "--quiet", cwd=out.parent)
    assert done.returncode == 0, done.stderr
    return out


def nothing_new(folder, before):
    assert sorted(os.listdir(folder)) == before


# -- 4. the operating system's limits for paths -------------------------------------------------------------------

COMMANDS_WITH_A_PATH = [
    (lambda s, r, bad: ["run", s, "--out", bad], "--out"),
    (lambda s, r, bad: ["run", bad], "SYSTEM"),
    (lambda s, r, bad: ["run", s, "--fmu-dir", bad, "--out", "o"], "--fmu-dir"),
    (lambda s, r, bad: ["compare", bad, "--out", "o"], "FOLDER"),
    (lambda s, r, bad: ["compare", r, "--out", bad], "--out"),
    (lambda s, r, bad: ["sweep", s, "--workers", "0", "--out", bad], "--out"),
    (lambda s, r, bad: ["sweep", bad, "--workers", "0", "--out", "o"], "SYSTEM"),
    (lambda s, r, bad: ["check", bad], "SYSTEM"),
    (lambda s, r, bad: ["describe", bad], "FMU"),
    (lambda s, r, bad: ["export", "ledges", "--out", bad], "--out"),
    (lambda s, r, bad: ["export", "ledges", "--out", "x.ssp", "--sources", bad], "--sources"),
    (lambda s, r, bad: ["paper", "--out", bad], "--out"),
    (lambda s, r, bad: ["paper", "--ssp-dir", bad, "--out", "o"], "--ssp-dir"),
    (lambda s, r, bad: ["build-ssp", "--ssp-dir", bad], "--ssp-dir"),
]


@pytest.mark.parametrize("bad, words", [(NAME_300, "has a name of 300 bytes; a file or folder name may have at "
                                                   "most 255; give a shorter name"),
                                        (PATH_5000, "is 5029 bytes long; a path may have at most 4095")])
@pytest.mark.parametrize("command, option", COMMANDS_WITH_A_PATH)
def test_a_path_the_os_cannot_take_is_one_line_naming_the_option(lags, results, tmp_path, command, option, bad,
                                                                 words):
    # Before: OSError: [Errno 36] File name too long, as a traceback.
    before = sorted(os.listdir(tmp_path))
    line = refused(cli(*command(lags, results, bad), cwd=tmp_path), words)
    assert line.startswith(f"{option}: ")
    nothing_new(tmp_path, before)


def test_a_loop_of_links_is_one_line_naming_the_option(lags, tmp_path):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    for command, option in (["run", lags, "--out", tmp_path / "a" / "x"], "--out"), (["run", tmp_path / "a"], "SYSTEM"):
        line = refused(cli(*command, cwd=tmp_path), option, "cannot be used: it runs through a loop of symbolic links")
        assert line.startswith(f"{option}: ")


@pytest.fixture
def read_only(tmpfs):
    """The tmpfs, mounted read-only (root is refused too: EROFS, not a permission)."""
    subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)], check=True)
    yield tmpfs
    subprocess.run(["mount", "-o", "remount,rw", str(tmpfs)], check=True)


@pytest.mark.parametrize("command", [["run", "{lags}", "--out", "{ro}/out"],
                                     ["compare", "{results}", "--out", "{ro}/c"],
                                     ["sweep", "{lags}", "--workers", "0", "--out", "{ro}/s"],
                                     ["export", "ledges", "--out", "{ro}/x.ssp", "--fmus", "{fmus}"]])
def test_a_read_only_file_system_is_one_line_naming_the_option(lags, results, read_only, fmu_dir, tmp_path, command):
    argv = [part.format(lags=lags, results=results, ro=read_only, fmus=fmu_dir) for part in command]
    line = refused(cli(*argv, cwd=tmp_path), "--out", "read-only")
    assert line.startswith("--out: ")
    assert os.listdir(read_only) == []


# -- 5. every numeric option checked up front -----------------------------------------------------------------------

def test_a_campaign_of_more_cases_than_one_may_hold_is_one_line(lags, tmp_path):
    grid = "first.tau=" + ",".join(f"{0.1 + k * 1e-4:.4f}" for k in range(1001))
    done = cli("sweep", lags, "--grid", grid, "--seeds", "1000", "--seed-param", "second.tau", "--workers", "0",
               "--out", tmp_path / "out", cwd=tmp_path)
    assert "--grid, --seeds: 1001000 cases: more than the 1000000 one campaign may hold; split it into several " \
           "campaigns" in refused(done)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, line", [
    (["run", "{lags}", "--output-interval", "1e308"],
     "--output-interval: 1e+308: is more than the 1e+08 base steps of 0.01 s one run may take; give at most the "
     "length of the run"),
    (["run", "{lags}", "--output-interval", "nan"], "--output-interval: nan: is not a positive number of seconds"),
    (["run", "{lags}", "--output-interval", "-1"], "--output-interval: -1.0: is not a positive number of seconds"),
    (["run", "{lags}", "--stop-time", "inf"], "--stop-time: 'inf': is not a finite number of seconds"),
    (["run", "{lags}", "--start-time", "-1e308"], "--start-time: baseStepSize of"),  # a value, not an option
    (["run", "{lags}", "--processes", str(2 ** 63)], f"--processes: {2 ** 63}: must be 1 to 16"),
    (["run", "{lags}", "--processes", "-1"], "--processes: -1: must be 1 to 16"),
    (["sweep", "{lags}", "--seeds", "0"], "--seeds: 0: must be 1 to 1000000"),
    (["sweep", "{lags}", "--seeds", str(2 ** 63)], f"--seeds: {2 ** 63}: must be 1 to 1000000"),
    (["sweep", "{lags}", "--seeds", "1e3"], "--seeds: '1e3': is not a whole number"),
    (["sweep", "{lags}", "--seeds", "9" * 400], f"--seeds: {'9' * 40}…: must be 1 to 1000000"),  # beyond any float
    (["sweep", "{lags}", "--seeds", "9" * 5000], f"--seeds: '{'9' * 40}'…: is not a whole number"),
    (["sweep", "{lags}", "--workers", "-1"], "--workers: -1: must be 0 to 256"),
    (["sweep", "{lags}", "--workers", str(2 ** 63)], f"--workers: {2 ** 63}: must be 0 to 256"),
    (["sweep", "{lags}", "--base-seed", str(2 ** 64)], f"--base-seed: {2 ** 64}: must be {-2 ** 63} to {2 ** 63 - 1}"),
    (["sweep", "{lags}", "--stop-time", "nan"], "--stop-time: 'nan': is not a finite number of seconds"),
    (["sweep", "{lags}", "--stop-time", "-1"], "--stop-time: -1: must be greater than 0"),
    (["paper", "--jobs", "-1"], "--jobs: -1: must be 1 to 64"),
    (["paper", "--jobs", str(2 ** 63)], f"--jobs: {2 ** 63}: must be 1 to 64"),
    (["paper", "--jobs", "two"], "--jobs: 'two': is not a whole number"),
    (["paper", "--stop-time-scale", "inf"], "--stop-time-scale: 'inf': is not a finite number"),
    (["paper", "--stop-time-scale", "0"], "--stop-time-scale: 0: must be greater than 0 and at most 1000"),
    (["paper", "--stop-time-scale", "1e308"], "--stop-time-scale: 1e308: must be greater than 0 and at most 1000"),
])
def test_every_numeric_option_is_checked_up_front_in_one_line(lags, tmp_path, argv, line):
    # Before: OverflowError (cannot convert float infinity to integer) for --output-interval 1e308, a traceback for
    # paper --jobs -1, argparse's whole usage for paper --jobs two.
    argv = [part.format(lags=lags) for part in argv] + ["--out", str(tmp_path / "out")]
    assert refused(cli(*argv, cwd=tmp_path)).startswith(line)
    assert not (tmp_path / "out").exists()


# -- 6. text XML cannot hold ----------------------------------------------------------------------------------------

SYSTEM_FILE = '''
from orchestrator.ssp.builder import SystemBuilder

def system(fmu_dir):
    return (SystemBuilder("odd", stop_time=1, base_step=0.01)
            .add("environment", fmu_dir / "Environment.fmu", parameters={{"profile": {value!r}}}).build())
'''


@pytest.mark.parametrize("value, character", [("led\x00ges", "U+0000"), ("led\x1bges", "U+001B"),
                                              ("led\ufffeges", "U+FFFE")])
def test_export_of_a_string_parameter_xml_cannot_hold_is_one_line_naming_it(fmu_dir, tmp_path, value, character):
    # Before: a traceback from lxml for the NUL byte.
    (tmp_path / "odd.py").write_text(SYSTEM_FILE.format(value=value))
    done = cli("export", "odd.py", "--out", tmp_path / "odd.ssp", "--fmus", fmu_dir, "--sources", tmp_path / "src",
               cwd=tmp_path)
    assert refused(done) == (f"system 'odd': parameter environment.profile: holds {character}, which XML cannot "
                             "hold (no SSP file can carry it); remove the character")
    assert not (tmp_path / "odd.ssp").exists() and not (tmp_path / "src").exists()


# -- 7. a completed run whose summary cannot be printed --------------------------------------------------------------

def run_with_stdout(lags, out, stdout, env=None):
    return subprocess.run(cli_command("run", lags, "--out", out, "--no-report", "--no-progress"), cwd=out.parent,
                          stdout=stdout,
                          stderr=subprocess.PIPE, text=True, env={**cli_env(), **(env or {})}, timeout=300,
                          stdin=subprocess.DEVNULL)


def test_a_run_whose_summary_meets_a_full_device_exits_with_the_runs_status(lags, tmp_path):
    # Before: exit 1 and a traceback, although run.json said completed.
    with open("/dev/full", "w") as full:
        done = run_with_stdout(lags, tmp_path / "out", full)
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip() == ("python -m orchestrator: cannot write to standard output: No space left on device; "
                                   "the command's outcome is its exit status")
    assert json.loads((tmp_path / "out" / "run.json").read_text())["status"] == "completed"


def test_a_run_whose_summary_has_a_path_an_ascii_stdout_cannot_encode_exits_0(lags, tmp_path):
    out = tmp_path / "résultats"
    done = run_with_stdout(lags, out, subprocess.PIPE, env={"PYTHONIOENCODING": "ascii"})
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert done.stdout.endswith(f"results.csv in {tmp_path}/r\\xe9sultats/\n"), done.stdout
    assert json.loads((out / "run.json").read_text())["status"] == "completed"


def test_a_run_with_stdout_closed_exits_0(lags, tmp_path):
    command = " ".join(f"'{part}'" for part in cli_command("run", lags, "--out", tmp_path / "out"))
    done = subprocess.run(command + " >&-", shell=True, cwd=tmp_path, stderr=subprocess.PIPE, text=True,
                          env=cli_env(), timeout=300)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr


# -- 8. the smaller ones ---------------------------------------------------------------------------------------------

def test_a_crashing_fmu_binary_leaves_no_probe_folder_in_tmpdir(test_fmus, tmp_path):
    corrupt = remake_zip(test_fmus["Lag"], tmp_path / "Corrupt.fmu",
                         lambda name, data: data[:4096] + b"\0" * (len(data) - 4096) if name.endswith(".so") else data)
    ssp = export_system(SystemBuilder("crash", stop_time=0.1, base_step=0.01).add("first", corrupt).build(),
                        tmp_path / "crash.ssp")
    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    for command in (["check", ssp], ["run", ssp, "--out", tmp_path / "out"]):
        done = subprocess.run(cli_command(*command), cwd=tmp_path, capture_output=True, text=True, timeout=300,
                              env={**cli_env(), "TMPDIR": str(tmpdir)}, stdin=subprocess.DEVNULL)
        refused(done, "crashed (SIGSEGV)")
        assert os.listdir(tmpdir) == []  # before: orchestrator_probe_* folders, one per crash


@pytest.mark.parametrize("tmpdir", ["missing", "a_file", "read_only"])
def test_a_tmpdir_that_cannot_hold_a_folder_is_passed_over(lags, tmp_path, read_only, tmpdir):
    # Python's tempfile then uses the first of /tmp, /var/tmp, ... that can (a run needs its temporary folders).
    (tmp_path / "a_file").write_text("")
    where = read_only if tmpdir == "read_only" else tmp_path / tmpdir
    done = subprocess.run(cli_command("run", lags, "--out", tmp_path / "out", "--quiet"), cwd=tmp_path,
                          capture_output=True, text=True, timeout=300, env={**cli_env(), "TMPDIR": str(where)})
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert json.loads((tmp_path / "out" / "run.json").read_text())["status"] == "completed"


@pytest.mark.parametrize("argv, line", [
    (["export", "ledges"], "python -m orchestrator export: the following arguments are required: --out; see "
                           "python -m orchestrator export --help"),
    (["export", "ledges", "--out", "x.ssp", "--dialect", "fmpy"],
     "python -m orchestrator export: argument --dialect: invalid choice: 'fmpy' (choose from 'omsimulator'); see "
     "python -m orchestrator export --help"),
    (["run"], "python -m orchestrator run: the following arguments are required: system; see "
              "python -m orchestrator run --help"),
    (["run", "x.ssp", "--no-such-option"], "python -m orchestrator: unrecognized arguments: --no-such-option; see "
                                           "python -m orchestrator --help"),
    (["sweep", "x.ssp", "--grid=--"], "python -m orchestrator: argument --grid: '--' is not a value; see "
                                      "python -m orchestrator --help"),  # argparse made it the value []
    (["run", "x.ssp", "--out=--"], "python -m orchestrator: argument --out: '--' is not a value; see "
                                   "python -m orchestrator --help"),
])
def test_argparses_own_refusals_are_one_line(tmp_path, argv, line):
    assert refused(cli(*argv, cwd=tmp_path)) == line


@pytest.mark.parametrize("source, line", [
    ("import sys\nsys.exit(7)\n", "exiting.py: -: importing it called sys.exit(7); a system file must define its "
                                  "function, not end the program"),
    ("import sys\ndef system():\n    sys.exit(7)\n", "exiting.py: system: called sys.exit(7); return the system "
                                                    "instead of ending the program"),
])
def test_export_of_a_file_that_calls_sys_exit_is_one_line(tmp_path, source, line):
    # Before: exit 7 and no message.
    (tmp_path / "exiting.py").write_text(source)
    assert refused(cli("export", "exiting.py", "--out", tmp_path / "x.ssp", cwd=tmp_path)) == line
    assert not (tmp_path / "x.ssp").exists()

