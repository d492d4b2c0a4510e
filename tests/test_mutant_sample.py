"""CI's fixed sample of mutants (issue 25): each one-line mistake below must turn the tests named with it red.

`make mutants` (tests/mutation_run.py, mutmut) is too slow for CI. This sample covers every module the issue
lists: the model cores, the step arithmetic, the results folder and formats, the archive checks, the SeaVis
metrics, the campaign's seeds and resume, and the overflow checks of the SSD reader. It holds the four survivors
of the issue and its anti-windup mutant, and others found killed in a mutation run.

Each mutant is applied to a *copy* of its package in a temporary folder (never to the work tree); pytest runs the
named tests in a subprocess with ``pythonpath`` pointing at the copy first, and must report failures (exit
status 1). A mutant that survives, a line that is no longer in the source, a named test that is gone or a
crash of pytest itself fails this test, each saying which.
"""

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str        # relative to the project root
    line: str        # exact text, once in the file
    mutated: str
    tests: tuple     # pytest node ids that must fail


MUTANTS = [
    # -- the four survivors and its anti-windup mutant -------------------------------------------------
    Mutant("servo dead band closed on one side", "components/seavis_core/servo.py",
           "if -self._deadband < error < self._deadband:", "if -self._deadband <= error < self._deadband:",
           ("tests/test_boundaries_servo.py::test_an_error_on_the_dead_band_moves_the_flap_one_just_inside_does_not",)),
    Mutant("flap ADC with a code 1024", "components/seavis_core/sensors.py",
           "elif code >= self._codes:", "elif code > self._codes:",
           ("tests/test_boundaries_sensors.py::test_the_default_adc_reads_30_degrees_as_its_top_code",)),
    Mutant("archive path check on the name's start only", "orchestrator/archive.py",
           'if ".." in PurePosixPath(name).parts:', 'if name.startswith(".."):',
           ("tests/test_archive_refusals.py::"
            "test_a_dot_dot_inside_an_fmu_path_is_refused_by_the_header_check_with_its_reason",)),
    Mutant("a segment's start row given to the segment before", "orchestrator/seavis/metrics.py",
           'return np.searchsorted(later_starts, x, side="right")',
           'return np.searchsorted(later_starts, x, side="left")',
           ("tests/test_segments.py::test_every_row_is_in_exactly_one_segment",)),
    Mutant("LQR anti-windup ignores the slewing reference", "components/seavis_core/lqr.py",
           "halt_outer = ((raw > z_dot_max or slewing > 0) and action > 0.0) or \\",
           "halt_outer = ((raw > z_dot_max) and action > 0.0) or \\",
           ("tests/test_boundaries_controllers.py::test_xi_halts_while_the_reference_slews_the_way_the_error_pushes",)),
    # -- the other cores ---------------------------------------------------------------------------------------
    Mutant("PID integrator reset on a zero error too", "components/seavis_core/pid.py",
           "if e * last[i] < 0.0:", "if e * last[i] <= 0.0:",
           ("tests/test_boundaries_controllers.py::test_the_pid_integrator_resets_on_a_sign_change_and_only_then",)),
    Mutant("vehicle RK4 with a wrong weight", "components/seavis_core/vehicle.py",
           "w = w + sixth * (a[2] + 2.0 * b[2] + 2.0 * c[2] + d[2])",
           "w = w + sixth * (a[2] + 2.0 * b[2] + c[2] + d[2])",
           ("tests/test_vehicle.py::test_rk4_is_fourth_order",)),
    Mutant("reference plant's last RK4 stage at half the step", "components/seavis_core/reference_plant.py",
           "k4 = _rates(A, B, [s + dt * k for s, k in zip(x, k3)], u, n)",
           "k4 = _rates(A, B, [s + 0.5 * dt * k for s, k in zip(x, k3)], u, n)",
           ("tests/test_mutation_survivors.py::test_one_reference_plant_step_is_the_exact_solution_to_rk4_accuracy",)),
    Mutant("disturbance window open at its start", "components/seavis_core/environment.py",
           "if self._sigma == 0.0 or not (self._x_start <= x <= self._x_end):",
           "if self._sigma == 0.0 or not (self._x_start < x <= self._x_end):",
           ("tests/test_environment.py::test_disturbances_only_inside_the_x_window",)),
    Mutant("seabed lookup one cell off on a grid point", "components/seavis_core/environment.py",
           "elif i < self._last_cell and x >= xs[i + 1]:", "elif i < self._last_cell and x > xs[i + 1]:",
           ("tests/test_boundaries_environment.py::"
            "test_the_uniform_lookup_gives_the_bisections_depth_to_the_bit_on_and_beside_every_grid_point",)),
    Mutant("PID altitude gain divided by the scale ratio", "components/seavis_core/pid.py",
           "[ratio * P[i], ratio * I[i], ratio * D[i]]", "[ratio / P[i], ratio * I[i], ratio * D[i]]",
           ("tests/test_pid_exact.py::test_an_altitude_scale_scales_the_altitude_row_by_its_ratio_to_the_tables",)),
    Mutant("gains interpolated with a wrong weight", "components/seavis_core/gain_schedule.py",
           "w = (U - speeds[i]) / (speeds[i + 1] - speeds[i])",
           "w = (U - speeds[i]) / (speeds[i + 1] + speeds[i])",
           ("tests/test_gain_schedule.py::test_gains_on_between_and_beyond_the_grid_points",)),
    Mutant("an operating range of one speed refused", "components/seavis_core/controller_parameters.py",
           "if self.max_speed < self.enable_speed:", "if self.max_speed <= self.enable_speed:",
           ("tests/test_controller_parameters.py::test_an_operating_range_of_one_speed_is_accepted",)),
    # -- the master: step arithmetic, input checks ------------------------------------------------------------
    Mutant("a step shorter than the base step taken as one", "orchestrator/algorithm/fixed_step.py",
           "if factor < 1 or not is_whole_number_of_steps(ratio):",
           "if factor < 0 or not is_whole_number_of_steps(ratio):",
           ("tests/test_boundaries_master.py::test_a_step_far_below_the_base_step_is_refused_not_taken_as_zero_steps",)),
    Mutant("tick times one tick late", "orchestrator/algorithm/reference.py",
           "return (n0 + tick * d) / p", "return (n0 + (tick + 1) * d) / p",
           ("tests/test_boundaries_master.py::test_tick_times_are_exact_decimals",)),
    Mutant("the reference loop steps the slaves due at the tick after", "orchestrator/algorithm/reference.py",
           "due = [i for i, n in enumerate(self.decimations) if k % n == 0]",
           "due = [i for i, n in enumerate(self.decimations) if k % n == 1 % n]",
           ("tests/test_reference_algorithm.py::test_compiled_and_reference_loops_agree_bit_for_bit",)),
    Mutant("the sequential exchange steps in the reversed order", "orchestrator/algorithm/sequential.py",
           "for i in self.order:", "for i in reversed(self.order):",
           ("tests/test_sequential_loop.py::test_the_declared_order_hands_each_output_on_within_the_tick",)),
    Mutant("a StepSizeHint overflowing to inf reaches round()", "orchestrator/ssp/validate.py",
           "if not math.isfinite(ratio):  # e.g. a 1e308 s hint", "if math.isnan(ratio):  # e.g. a 1e308 s hint",
           ("tests/test_ssp_overflow.py::test_a_step_size_hint_of_1e308_is_refused_with_its_reason",)),
    Mutant("a base step longer than the run gives zero steps", "orchestrator/model/experiment.py",
           "if whole < 1:", "if whole < 0:",
           ("tests/test_ssp_overflow.py::test_a_base_step_longer_than_the_run_is_refused",)),
    # -- results folder and formats ---------------------------------------------------------------------------
    Mutant("archive counts only the last chunk of an entry", "orchestrator/archive.py",
           "produced += len(chunk)", "produced = len(chunk)",
           ("tests/test_archive_exact.py::test_an_entry_larger_than_one_read_is_extracted_and_read_whole",)),
    Mutant("a folder name one character too long", "orchestrator/results/folder.py",
           'return _UNSAFE.sub("_", str(name)).strip("._")[:100].strip("._") or fallback',
           'return _UNSAFE.sub("_", str(name)).strip("._")[:101].strip("._") or fallback',
           ("tests/test_hardening_results.py::test_safe_name_keeps_one_path_component",)),
    Mutant("the .mat header counts one row less", "orchestrator/observer/result_formats.py",
           'os.pwrite(self.file.fd, np.array([self.rows_written + len(rows)], dtype="<i4").tobytes(), self._count_at)',
           'os.pwrite(self.file.fd, np.array([self.rows_written + len(rows) - 1], dtype="<i4").tobytes(), '
           'self._count_at)',
           ("tests/test_result_formats.py::test_a_long_table_of_any_format_is_read_column_by_column_bit_for_bit[mat]",)),
    # -- the campaign: seeds and resume -----------------------------------------------------------------------
    Mutant("replicate seeds read little-endian", "orchestrator/campaign/seeds.py",
           '(seed,) = struct.unpack(">I", hashlib.sha256(text).digest()[:4])',
           '(seed,) = struct.unpack("<I", hashlib.sha256(text).digest()[:4])',
           ("tests/test_campaign.py::test_seeds_derive_from_base_replicate_and_parameter_only",)),
    Mutant("resume cuts the last complete line's newline", "orchestrator/campaign/line_table.py",
           "keep = start + newline + 1", "keep = start + newline",
           ("tests/test_hardening_campaign.py::test_cut_torn_tail",)),
    # -- the C extensions (mutmut mutates Python only): compiled in the copy -----------------------------------
    Mutant("the C loop's row stamped with its start time", "orchestrator/algorithm/tickloop.c",
           "row[0] = time[done + 1];", "row[0] = time[done];",
           ("tests/test_fixed_step_exact.py::test_the_python_and_c_loops_give_the_same_rows_tick_and_outputs",)),
    Mutant("a refused C run counts the previous block's ticks", "orchestrator/algorithm/tickloop.c",
           "self->ticks_done = 0; /* also what a call refused below has done */", "/* not reset */",
           ("tests/test_fixed_step_exact.py::"
            "test_a_block_the_c_loop_refuses_is_returned_with_no_tick_done_and_the_tick_kept",)),
    Mutant("the CSV text's last column ends in a comma", "orchestrator/observer/csv_text.c",
           "out[at++] = c + 1 < width ? ',' : '\\n';", "out[at++] = c + 1 <= width ? ',' : '\\n';",
           ("tests/test_float_text.py::test_c_csv_text_is_the_python_csv_text_of_every_block",)),
]

#: What a C mutant's copy is built with: the extensions of setup.py, compiled in place in the copy.
C_SUFFIXES = (".c", ".h")


def _copy_with(tmp_path, mutant):
    """A copy of the package holding ``mutant.file`` below ``tmp_path``, the mutation applied; the copy's root."""
    top = Path(mutant.file).parts[0]  # "components" or "orchestrator"
    shutil.copytree(ROOT / top, tmp_path / top, ignore=shutil.ignore_patterns("__pycache__"))
    target = tmp_path / mutant.file
    source = target.read_text()
    found = source.count(mutant.line)
    assert found == 1, (f"{mutant.file}: the line of mutant '{mutant.name}' is there {found} times, not once: "
                        f"update MUTANTS in tests/test_mutant_sample.py to the code ({mutant.line!r})")
    target.write_text(source.replace(mutant.line, mutant.mutated))
    if target.suffix in C_SUFFIXES:
        _compile(tmp_path)
    return tmp_path


def _compile(copy):
    """Build setup.py's extensions in place in ``copy`` (over the work tree's .so files copied with it)."""
    for name in ("setup.py", "pyproject.toml"):
        shutil.copy2(ROOT / name, copy / name)
    done = subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace", "--force",
                           "--build-temp", str(copy / "build-temp")], cwd=copy, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, f"the mutated C sources of {copy} do not compile:\n{done.stdout}{done.stderr}"


def _pytest(copy, *arguments):
    """pytest in a subprocess, importing ``copy/components`` and ``copy/orchestrator`` before the work tree's."""
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    env.update(CI="true", HYPOTHESIS_PROFILE="ci", PYTHONDONTWRITEBYTECODE="1")
    command = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-p", "no:randomly",
               "-o", f"pythonpath={copy}/components {copy} components .", *arguments]
    return subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("mutant", MUTANTS, ids=[m.name.replace(" ", "_") for m in MUTANTS])
def test_the_mutant_is_killed(tmp_path, mutant):
    copy = _copy_with(tmp_path, mutant)
    done = _pytest(copy, *mutant.tests)
    tail = (done.stdout + done.stderr)[-3000:]
    assert done.returncode != 0, f"mutant '{mutant.name}' survived {', '.join(mutant.tests)}:\n{tail}"
    assert done.returncode == 1 and " failed" in done.stdout, (
        f"mutant '{mutant.name}': pytest ended with status {done.returncode}, not with failed tests "
        f"(a test renamed, or a crash):\n{tail}")


def test_the_sample_covers_every_module_of_the_mutation_run():
    """Each module ``make mutants`` runs (tests/mutation_run.py) has a mutant here."""
    from mutation_run import MODULES

    files = {m.file for m in MUTANTS}
    missing = [name for name, (path, _) in MODULES.items()
               if path.replace("src/", "components/", 1) not in files]
    assert not missing, f"no mutant of {', '.join(missing)} in tests/test_mutant_sample.py's MUTANTS"


def test_the_copy_is_what_the_tests_import(tmp_path):
    """Without this, every mutant could 'survive' or be 'killed' for reasons that have nothing to do with it."""
    copy = tmp_path / "copy"
    for top in ("components", "orchestrator"):
        shutil.copytree(ROOT / top, copy / top, ignore=shutil.ignore_patterns("__pycache__"))
    probe = tmp_path / "test_probe.py"  # outside tests/: nothing is written into the work tree
    probe.write_text("import orchestrator.seavis.metrics, seavis_core.servo\n\n\ndef test_probe():\n"
                     f"    assert seavis_core.servo.__file__.startswith({str(copy)!r}), seavis_core.servo.__file__\n"
                     f"    assert orchestrator.seavis.metrics.__file__.startswith({str(copy)!r})\n")
    done = _pytest(copy, "-c", str(ROOT / "pyproject.toml"), "--rootdir", str(ROOT), str(probe))
    assert done.returncode == 0, done.stdout + done.stderr
