"""The step loops call FMUs through FmuSlave's public surface, and take the C loop's numbers from the C module.

* No module but ``orchestrator/fmi/slave.py`` touches a private attribute of an
  :class:`~orchestrator.fmi.slave.FmuSlave` (``slave._component`` and the like):
  the loops use :attr:`FmuSlave.calls`, ``fail`` and ``raise_non_finite``.
* No Python module writes down the C loop's call codes or its process limit:
  they come from ``orchestrator.algorithm.tickloop`` (``CALL_*``, ``CALL_NAMES``, ``MAX_PROCESSES``).
* ``FmuSlave.calls`` of an FMU with Real, Integer and Boolean inputs and outputs.
"""

import ast
from pathlib import Path

from pythonfmu.builder import FmuBuilder

from orchestrator.algorithm import native_loop
from orchestrator.algorithm import process_split
from orchestrator.algorithm import tickloop
from orchestrator.fmi.slave import FmuSlave

ROOT = Path(__file__).resolve().parents[1]
TEST_FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"


def private_slave_attributes():
    """The ``self._name`` attributes FmuSlave's methods set (its private state)."""
    tree = ast.parse((ROOT / "orchestrator" / "fmi" / "slave.py").read_text(encoding="utf-8"))
    slave = next(node for node in tree.body if isinstance(node, ast.ClassDef) and node.name == "FmuSlave")
    return {node.attr for node in ast.walk(slave) if isinstance(node, ast.Attribute) and node.attr.startswith("_")
            and isinstance(node.value, ast.Name) and node.value.id == "self" and not node.attr.startswith("__")}


def test_no_module_uses_the_slaves_private_attributes():
    private = private_slave_attributes()
    assert {"_callbacks", "_last_messages"} <= private  # the check sees FmuSlave's private names
    found = []
    for path in sorted((ROOT / "orchestrator").rglob("*.py")) + sorted((ROOT / "benchmarks").glob("*.py")):
        if path == ROOT / "orchestrator" / "fmi" / "slave.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in private and not (
                    isinstance(node.value, ast.Name) and node.value.id == "self"):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} .{node.attr}")
    assert found == []


def test_the_c_loops_numbers_are_written_down_only_in_c():
    assert process_split.MAX_PROCESSES == tickloop.MAX_PROCESSES == 16
    assert tickloop.CALL_NAMES == {
        tickloop.CALL_SET_REAL: "fmi2SetReal", tickloop.CALL_DO_STEP: "fmi2DoStep",
        tickloop.CALL_GET_REAL: "fmi2GetReal", tickloop.CALL_SET_INTEGER: "fmi2SetInteger",
        tickloop.CALL_SET_BOOLEAN: "fmi2SetBoolean", tickloop.CALL_GET_INTEGER: "fmi2GetInteger",
        tickloop.CALL_GET_BOOLEAN: "fmi2GetBoolean"}
    assert len({tickloop.CALL_NONFINITE, tickloop.CALL_PARTNER, *tickloop.CALL_NAMES}) == 9
    for module in (native_loop, process_split):
        tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
        numbers = [target.id for node in ast.walk(tree) if isinstance(node, ast.Assign)
                   and isinstance(node.value, ast.Constant) and isinstance(node.value.value, int)
                   for target in node.targets if isinstance(target, ast.Name)
                   and (target.id.startswith(("CALL", "KIND")) or target.id == "MAX_PROCESSES")]
        assert numbers == [], module.__name__


def test_calls_group_an_fmus_values_by_type(tmp_path):
    counter = FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_counter.py", dest=tmp_path / "Counter.fmu")
    slave = FmuSlave("counter", counter, ["reset"], ["odd", "count", "level"])
    try:
        assert slave.output_names == ["level", "count", "odd"]  # Real, Integer, Boolean
        assert [(g.kind, g.name, g.start, g.count) for g in slave.calls.outputs] == [
            ("Real", "fmi2GetReal", 0, 1), ("Integer", "fmi2GetInteger", 1, 1), ("Boolean", "fmi2GetBoolean", 2, 1)]
        assert [(g.kind, g.name, g.start, g.count) for g in slave.calls.inputs] == [("Boolean", "fmi2SetBoolean", 0, 1)]
        slave.set_parameters({"increment": 3})
        slave.input_values[0] = 1.0  # reset: the count stays 0
        slave.set_inputs()
        slave.initialize(0.0, 1.0)
        slave.do_step(0.0, 0.1)
        slave.get_outputs()
        assert list(slave.output_values) == [0.0, 0.0, 0.0]
        slave.input_values[0] = 0.0
        slave.set_inputs()
        slave.do_step(0.1, 0.1)
        slave.get_outputs()
        assert list(slave.output_values) == [1.5, 3.0, 1.0]
    finally:
        slave.close()
