"""Helpers of the hardening tests (tests/test_hardening_*.py): small systems, the CLI as a child process."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

from orchestrator.ssp.builder import SystemBuilder
from orchestrator.cli.export import export_system
from orchestrator.ssp import write_sources
from orchestrator.ssp.writer import unit_definitions_from_fmus

ROOT = Path(__file__).resolve().parents[1]


def cli_command(*args):
    return [sys.executable, "-m", "orchestrator", *map(str, args)]


def cli_env():
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def cli(*args, cwd, timeout=600):
    """Run ``python -m orchestrator ARGS`` in ``cwd``; the completed process (text output)."""
    return subprocess.run(cli_command(*args), cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=cli_env(), stdin=subprocess.DEVNULL)


def refused(done, *words):
    """``done`` ended with exit 2, one line on stderr, no traceback, naming every one of ``words``; the line."""
    assert "Traceback" not in done.stderr, done.stderr
    assert done.returncode == 2, (done.returncode, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    for word in words:
        assert str(word) in lines[0], (word, lines[0])
    return lines[0]


def lag_system(lag_fmu, name="lags", stop=0.2, base_step=0.01):
    """first -> second, two Lag FMUs; ``first`` has the constant input 1 (a start value, as SSP allows)."""
    system = (SystemBuilder(name, description="two lags", stop_time=stop, base_step=base_step)
              .add("first", lag_fmu, parameters={"tau": 0.1})
              .add("second", lag_fmu, parameters={"tau": 0.2})
              .connect("first.y", "second.u").build())
    system.component("first").parameters["u"] = 1.0
    return system


def lag_ssp(lag_fmu, path, **kwargs):
    """A two-lag system as an ``.ssp`` at ``path``."""
    return export_system(lag_system(lag_fmu, **kwargs), path)


def lag_folder(lag_fmu, folder, **kwargs):
    """The two-lag system as an unpacked SSP folder (SSD and .ssv files, FMUs copied in); the SSD path."""
    system = lag_system(lag_fmu, **kwargs)
    folder = Path(folder)
    write_sources(system, folder, unit_definitions_from_fmus(system))
    resources = folder / "resources"
    resources.mkdir(exist_ok=True)
    (resources / Path(lag_fmu).name).write_bytes(Path(lag_fmu).read_bytes())
    return folder / "SystemStructure.ssd"


def edit_text(path, old, new):
    text = Path(path).read_text(encoding="utf-8")
    assert old in text, (old, path)
    Path(path).write_text(text.replace(old, new), encoding="utf-8")


def remake_zip(source, target, edit):
    """Copy the zip ``source`` to ``target`` with ``edit(name, data)`` applied to each member (None: drop it)."""
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as new:
        for info in old.infolist():
            data = edit(info.filename, old.read(info))
            if data is not None:
                new.writestr(info.filename, data)
    return Path(target)


def data_lines(csv_path):
    """The data rows of a results.csv (header excluded), as text lines; every line must be complete."""
    text = Path(csv_path).read_text(encoding="utf-8")
    assert text.endswith("\n"), "the file ends in a torn line"
    lines = text.splitlines()
    width = lines[0].count(",") + 1
    assert all(line.count(",") + 1 == width for line in lines[1:]), "a row of another width"
    return lines[1:]
