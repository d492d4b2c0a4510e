"""`make mutants`: mutation testing with mutmut 3 on a copy of the last commit, never on the work tree (issue 25).

For each module asked for (default: all of :data:`MODULES`), the files of ``git archive HEAD`` are unpacked into
``build/mutation/<module>/`` (``build/`` is not tracked), with the built FMUs, SSP archives and the compiled
``orchestrator`` extensions copied beside them, and ``mutmut run`` is started there, one mutant at a time
(``--max-children``, default 1: the machine is shared). mutmut copies that tree once more into its own
``mutants/`` folder and runs only the tests listed for the module. The results go to
``build/mutation/report.md`` and ``build/mutation/results.json``: per module the mutants killed, survived,
timed out and without tests, the kill rate, and each survivor with its diff. docs/TESTING.md records a run and
explains every survivor; this script does not edit it.

mutmut names a mutant after its module path relative to the project, stripping only ``src.``; the model cores
are imported as ``seavis_core.…`` (pyproject's ``pythonpath = ["components", "."]``), so the copy moves
``components/*`` to ``src/`` and sets ``pythonpath = ["src", "."]``.

Usage::

    python tests/mutation_run.py [--max-children N] [MODULE ...]     # MODULE: a key of MODULES
    python tests/mutation_run.py --list
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "mutation"
MUTMUT_VERSION = "3.10.0"

#: module -> (file in the copy, tests run against its mutants). Paths of the copy: components/X -> src/X.
MODULES = {
    "servo": ("src/seavis_core/servo.py", ["tests/test_servo.py", "tests/test_boundaries_servo.py",
                                          "tests/test_mutation_survivors.py"]),
    "sensors": ("src/seavis_core/sensors.py", ["tests/test_sensors.py", "tests/test_boundaries_sensors.py",
                                                "tests/test_mutation_survivors.py"]),
    # test_lqr.py and test_pid.py design their gain tables in a module fixture (13 s a mutant): only the tests of
    # test_lqr.py on hand-made tables run here
    "lqr": ("src/seavis_core/lqr.py", ["tests/test_lqr_law.py", "tests/test_boundaries_controllers.py"] + [
        f"tests/test_lqr.py::test_{name}" for name in (
            "interpolation_is_exact_at_grid_points_and_linear_between",
            "outputs_zero_before_start_time_and_below_enable_speed", "saturation_at_20_degrees",
            "outer_anti_windup_halts_while_the_depth_rate_command_saturates_and_resumes",
            "inner_anti_windup_halts_under_flap_saturation_with_same_sign_error_and_resumes",
            "any_step_size_integrates_with_that_step")]),
    "gain_schedule": ("src/seavis_core/gain_schedule.py", ["tests/test_gain_schedule.py",
                                                            "tests/test_boundaries_controllers.py"]),
    "controller_parameters": ("src/seavis_core/controller_parameters.py", ["tests/test_controller_parameters.py",
                                                                            "tests/test_boundaries_controllers.py"]),
    "pid": ("src/seavis_core/pid.py", ["tests/test_boundaries_controllers.py", "tests/test_pid_exact.py"]),
    # with the speed profiles' tests; its runs of FMUs (6 s of set-up each) are left out
    "environment": ("src/seavis_core/environment.py", ["tests/test_environment.py",
                                                        "tests/test_boundaries_environment.py",
                                                        "tests/test_reference_gain_schedule.py",
                                                        "-k", "not the_run_holds and not refused_binding "
                                                              "and not bind_the"]),
    # test_fast_paths.py: its two vehicle tests (the others need components/slaves, src/slaves in the copy)
    "vehicle": ("src/seavis_core/vehicle.py", ["tests/test_vehicle.py", "tests/test_vehicle_exact.py",
                                                "tests/test_linearise.py",
                                                "tests/test_fast_paths.py::test_vehicle_scalar_rk4_is_bit_identical_"
                                                "to_vector_rk4", "tests/test_fast_paths.py::test_vehicle_variant_"
                                                "overriding_force_terms_is_what_steps_and_outputs_use"]),
    # its FMU tests build an FMU in a module fixture: left out ("-k", applied to the module's tests); the
    # stationary plant's two tests live with the gain-scheduling study
    "reference_plant": ("src/seavis_core/reference_plant.py", ["tests/test_reference_plant.py",
                                                                "tests/test_reference_plant_exact.py",
                                                                "tests/test_mutation_survivors.py",
                                                                "tests/test_reference_gain_schedule.py::test_a_"
                                                                "stationary_plant_keeps_its_x_and_integrates_the_"
                                                                "rest_as_the_moving_one",
                                                                "tests/test_reference_gain_schedule.py::test_"
                                                                "stationary_must_be_a_boolean", "-k", "not fmu"]),
    "metrics": ("orchestrator/seavis/metrics.py", ["tests/test_segments.py", "tests/test_metrics_exact.py"]),
    "archive": ("orchestrator/archive.py", ["tests/test_archive_refusals.py", "tests/test_archive_exact.py"]),
    # test_hardening_inputs.py builds FMUs from scripts that import components/slaves (src/slaves in the copy)
    "experiment": ("orchestrator/model/experiment.py", ["tests/test_experiment_exact.py",
                                                         "tests/test_ssp_overflow.py"]),
    "reference_loop": ("orchestrator/algorithm/reference.py", ["tests/test_reference_algorithm.py",
                                                               "tests/test_tick_times.py",
                                                               "tests/test_boundaries_master.py"]),
    # test_sequential_exchange.py runs the loop through the command line, in a process mutmut does not see
    "sequential_loop": ("orchestrator/algorithm/sequential.py", ["tests/test_sequential_loop.py"]),
    # test_master_algorithm.py builds FMUs from scripts that import components/slaves (src/slaves in the copy)
    "algorithm": ("orchestrator/algorithm/fixed_step.py", ["tests/test_boundaries_master.py",
                                                            "tests/test_reference_algorithm.py",
                                                            "tests/test_fixed_step_exact.py"]),
    # test_hardening_results.py runs the command line (a child process): only its unit test runs here
    "results_folder": ("orchestrator/results/folder.py", ["tests/test_results_folder_exact.py",
                                                          "tests/test_hardening_results.py::"
                                                          "test_safe_name_keeps_one_path_component"]),
    # the other tests of test_result_formats.py write their files through the command line (a child process)
    "result_formats": ("orchestrator/observer/result_formats.py", [
        "tests/test_result_formats_exact.py",
        "tests/test_result_formats.py::test_a_long_table_of_any_format_is_read_column_by_column_bit_for_bit"]),
    # the campaigns of test_campaign*.py run cases for seconds: their unit tests only
    "campaign_seeds": ("orchestrator/campaign/seeds.py", ["tests/test_campaign_exact.py",
                                                          "tests/test_campaign.py::test_seeds_derive_from_base_"
                                                          "replicate_and_parameter_only"]),
    "campaign_resume": ("orchestrator/campaign/line_table.py", ["tests/test_campaign_exact.py",
                                                                 "tests/test_hardening_campaign.py::"
                                                                 "test_cut_torn_tail"]),
}

STATUS = {"killed", "survived", "timeout", "no tests", "suspicious", "skipped", "segfault"}


def unpack_head(dest):
    """The files of HEAD in ``dest``, ``components/*`` moved to ``src/``, with the built artefacts; the commit."""
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, check=True, capture_output=True,
                            text=True).stdout.strip()
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    archive = subprocess.run(["git", "archive", "--format=tar", commit], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    (dest / "src").mkdir()
    for package in (dest / "components").iterdir():
        package.rename(dest / "src" / package.name)
    for built in sorted(ROOT.glob("orchestrator/**/*.so")):  # the compiled extensions (not tracked)
        target = dest / built.relative_to(ROOT)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built, target)
    for built in ("fmus", "fmus3", "ssp/fmi3"):  # the FMI 2.0 and 3.0 builds (make fmus, make fmus3)
        if (ROOT / built).is_dir():
            shutil.copytree(ROOT / built, dest / built)
    for ssp in (ROOT / "ssp").glob("*.ssp"):
        shutil.copy2(ssp, dest / "ssp" / ssp.name)
    return commit


def configure(dest, module_file, tests):
    """Point pytest at ``src/`` and append mutmut's settings to the copy's pyproject.toml."""
    pyproject = dest / "pyproject.toml"
    text = pyproject.read_text()
    text, count = re.subn(r'^pythonpath = \["components", "\."\]$', 'pythonpath = ["src", "."]', text, flags=re.M)
    if count != 1:
        raise SystemExit("tests/mutation_run.py: pyproject.toml: no line 'pythonpath = [\"components\", \".\"]'; "
                         "update configure() to the new pytest settings")
    source = module_file.split("/")[0]
    # benchmarks/: tests import its systems (chain.py); fmus3/: the FMI 3.0 builds, when made
    also = [path for path in ("fmus", "fmus3", "ssp", "src", "orchestrator", "benchmarks", "setup.py")
            if path != source and (dest / path).exists()]
    text += ("\n[tool.mutmut]\n"
             f"source_paths = [{json.dumps(source)}]\n"
             f"only_mutate = [{json.dumps(module_file)}]\n"
             f"also_copy = {json.dumps(also)}\n"
             f"pytest_add_cli_args_test_selection = {json.dumps(tests)}\n"
             'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q", "-x"]\n'
             "use_git_change_detection = false\n")
    pyproject.write_text(text)


def parse_results(text):
    """``{mutant name: status}`` from ``mutmut results --all true``."""
    found = {}
    for line in text.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if status in STATUS and name:
            found[name] = status
    return found


def run_module(name, max_children, env):
    module_file, tests = MODULES[name]
    dest = OUT / name
    commit = unpack_head(dest)
    configure(dest, module_file, tests)
    started = time.time()
    done = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(max_children)], cwd=dest,
                          env=env, capture_output=True, text=True)
    (dest / "mutmut-run.log").write_text(done.stdout + done.stderr)
    listed = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=dest, env=env,
                            capture_output=True, text=True)
    statuses = parse_results(listed.stdout)
    if not statuses:  # e.g. a test of the selection fails on the unmutated copy ("failed to collect stats")
        raise SystemExit(f"tests/mutation_run.py: {name}: mutmut tested no mutant (exit status {done.returncode}); "
                         f"see {dest / 'mutmut-run.log'}")
    survivors = {}
    for mutant, status in statuses.items():
        if status != "killed":
            shown = subprocess.run([sys.executable, "-m", "mutmut", "show", mutant], cwd=dest, env=env,
                                   capture_output=True, text=True)
            survivors[mutant] = {"status": status, "diff": shown.stdout}
    counts = {status: sum(1 for s in statuses.values() if s == status) for status in sorted(STATUS)}
    tested = len(statuses) - counts["skipped"]
    killed = counts["killed"] + counts["timeout"]
    return {"module": name, "file": module_file.replace("src/", "components/", 1), "tests": tests,
            "commit": commit, "exit_status": done.returncode, "seconds": round(time.time() - started, 1),
            "mutants": len(statuses), "counts": counts,
            "kill_rate": round(100.0 * killed / tested, 1) if tested else None, "survivors": survivors}


def report(results):
    lines = ["# Mutation run", "", "| module | mutants | killed | timeout | survived | no tests | kill rate | s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        c = r["counts"]
        lines.append(f"| {r['module']} | {r['mutants']} | {c['killed']} | {c['timeout']} | {c['survived']} | "
                     f"{c['no tests']} | {r['kill_rate']} % | {r['seconds']} |")
    for r in results:
        for mutant, found in r["survivors"].items():
            lines += ["", f"## {mutant} ({found['status']})", "", "```diff", found["diff"].rstrip(), "```"]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", metavar="MODULE", help=f"of: {', '.join(MODULES)} (default: all)")
    parser.add_argument("--max-children", type=int, default=1, help="mutants tested at once (default 1)")
    parser.add_argument("--list", action="store_true", help="list the modules and their tests")
    args = parser.parse_args(argv)
    if args.list:
        for name, (path, tests) in MODULES.items():
            print(f"{name}: {path} <- {' '.join(tests)}")
        return 0
    unknown = [m for m in args.modules if m not in MODULES]
    if unknown:
        parser.error(f"unknown module {unknown[0]!r}; use one of {', '.join(MODULES)}")
    try:
        import mutmut  # noqa: F401
    except ImportError:
        print(f"tests/mutation_run.py: mutmut is not installed; pip install mutmut=={MUTMUT_VERSION} "
              f"(make mutants does)", file=sys.stderr)
        return 2
    env = {**os.environ, "CI": "true", "HYPOTHESIS_PROFILE": "ci"}  # the same examples for every mutant
    env.pop("PYTHONPATH", None)
    OUT.mkdir(parents=True, exist_ok=True)
    for name in args.modules or list(MODULES):
        print(f"mutants: {name} ...", flush=True)
        result = run_module(name, args.max_children, env)
        (OUT / name / "result.json").write_text(json.dumps(result, indent=1))
        (OUT / name / "report.md").write_text(report([result]))
        print(f"mutants: {name}: {result['mutants']} mutants, kill rate {result['kill_rate']} % "
              f"({result['seconds']} s); {OUT / name / 'report.md'}", flush=True)
        record_in_summary(result)
    print(f"mutants: {OUT / 'report.md'}")
    return 0


def record_in_summary(result):
    """Add one module's result to ``build/mutation/results.json`` and ``report.md``, read again just before:
    runs of other modules may have finished meanwhile (each module's own files are beside its copy)."""
    summary = OUT / "results.json"
    kept = {r["module"]: r for r in json.loads(summary.read_text())} if summary.exists() else {}
    kept[result["module"]] = result
    summary.write_text(json.dumps(list(kept.values()), indent=1))
    (OUT / "report.md").write_text(report(list(kept.values())))


if __name__ == "__main__":
    sys.exit(main())
