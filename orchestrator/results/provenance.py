"""What a run was made with: the master's version and source commit, and when it started."""

import datetime
import functools
import subprocess
from pathlib import Path

from .. import __version__


@functools.lru_cache(maxsize=1)
def source_commit():
    """``git describe --always --dirty`` of the master's source tree, or None outside a git checkout."""
    folder = Path(__file__).resolve().parent
    try:
        done = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"], cwd=folder,
                              capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() or None if done.returncode == 0 else None


def master_info(step_loop, instances_by_process=None):
    """``run.json``'s ``master``: the package version, its source commit, which tick loop ran and, when
    given, the instances each stepping process stepped (``processes`` is their number)."""
    info = {"version": __version__, "commit": source_commit(), "step_loop": step_loop}
    if instances_by_process is not None:
        info["processes"] = len(instances_by_process)
        info["instances_by_process"] = instances_by_process
    return info


def exchange_info(step_order):
    """``run.json``'s ``exchange``: ``{"scheme": "jacobi"}``, or ``{"scheme": "sequential", "order": [...]}`` for a
    system that declares its step order (docs/MASTER.md, "Order of exchange")."""
    if not step_order:
        return {"scheme": "jacobi"}
    return {"scheme": "sequential", "order": list(step_order)}


def now_utc():
    """The current time, ISO 8601 in UTC to the second (``2026-12-17T10:31:48+00:00``)."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
