"""benchmarks/direct_loop.py: the model cores stepped without FMI reproduce our master bit for bit.

The performance benchmark (benchmarks/run_benchmarks.py, docs/PERFORMANCE.md)
compares the master with this loop; the comparison only means something if
both compute the same thing. 2 s simulated each (the controller is on from
1 s), both controller kinds and both flap-angle sources.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
if str(BENCHMARKS) not in sys.path:
    sys.path.insert(0, str(BENCHMARKS))

direct_loop = pytest.importorskip("direct_loop")

STOP = 2.0


def _system(name, tmp_path):
    path = ROOT / "ssp" / f"{name}.ssp"
    if not path.exists():
        pytest.skip(f"{path.relative_to(ROOT)} missing: run `make fmus`")
    from orchestrator.ssp import read_system

    return read_system(path, work_dir=tmp_path)


@pytest.mark.parametrize("name", ["ledges", "ledges_pid"])
def test_direct_loop_is_bit_identical_to_the_master(name, tmp_path):
    system = _system(name, tmp_path)
    assert direct_loop.check_against_master(system, STOP) == []


def test_direct_loop_with_the_flap_angles_from_the_sensors(tmp_path):
    from orchestrator.model.system import Connection

    system = _system("ledges", tmp_path)
    controller = system.component("controller")
    controller.parameters["flap_angle_source"] = "sensors"
    for flap in ("port", "stbd", "tail"):
        system.connections.append(Connection("sensors", f"delta_{flap}_meas", "controller", f"delta_{flap}_meas"))
    assert direct_loop.check_against_master(system, STOP) == []
    # The loop really feeds the sensors' flap angles: with the model's instead the commands differ.
    _, _, sensors = direct_loop.DirectLedges(system).run(STOP, record=True)
    controller.parameters["flap_angle_source"] = "model"
    _, _, model = direct_loop.DirectLedges(system).run(STOP, record=True)
    commands = [direct_loop.COLUMNS.index(f"controller.u_{flap}") for flap in ("port", "stbd", "tail")]
    assert not np.array_equal(np.array(sensors)[:, commands], np.array(model)[:, commands])


def test_direct_loop_rows_follow_the_master_columns(tmp_path):
    system = _system("ledges", tmp_path)
    steps, seconds, rows = direct_loop.DirectLedges(system).run(0.1, record=True)
    assert steps == round(0.1 / system.base_step)
    assert seconds >= 0.0
    assert len(rows) == steps + 1 and all(len(row) == len(direct_loop.COLUMNS) for row in rows)
    assert rows[0][0] == system.start_time and rows[-1][0] == pytest.approx(system.start_time + 0.1)
