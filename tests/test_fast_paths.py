"""The speed-ups of docs/PERFORMANCE.md change nothing but speed.

* the vehicle's RK4 step on scalars is bit-identical to classical RK4 in
  vector form on the same derivatives, and a model variant's force terms are
  what its step and outputs use;
* the slave kit's ``get_real``/``set_real`` give what pythonfmu's give, with
  the same errors, and fall back to pythonfmu's for anything unusual;
* the master's compiled tick function follows the multi-rate Jacobi
  recurrence exactly for every way of dispatching the phases of the rate
  pattern, and its times are those of ``round(t0 + k·h, 12)``;
* the CSV text of a block is ``repr`` of every value, whatever repeats.
"""

import ctypes
import io
import math
import random
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orchestrator.algorithm.fixed_step import FixedStepAlgorithm
from orchestrator.algorithm.reference import decimal_ticks
from orchestrator.run.execution import Execution
from orchestrator.observer.observers import CsvObserver, MemoryObserver, format_rows
from orchestrator.model.system import Component, Connection, System
from seavis_core.vehicle import VehicleModel, VehicleParameters

ROOT = Path(__file__).resolve().parents[1]


def bits(values):
    return [struct.pack("<d", v) for v in values]


# -- vehicle ------------------------------------------------------------------------------

def reference_step(model, state, inputs, dt):
    """Classical RK4 in vector form (lists per stage) on :meth:`VehicleModel.derivatives`."""
    h = dt / model.substeps
    s = list(state)
    for _ in range(model.substeps):
        k1 = model.derivatives(s, inputs)
        k2 = model.derivatives([s[i] + 0.5 * h * k1[i] for i in range(7)], inputs)
        k3 = model.derivatives([s[i] + 0.5 * h * k2[i] for i in range(7)], inputs)
        k4 = model.derivatives([s[i] + h * k3[i] for i in range(7)], inputs)
        s = [s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(7)]
    return s


# Values where the last bit and the sign of zero matter, and ordinary magnitudes.
edge_or_ordinary = st.one_of(st.sampled_from([0.0, -0.0, 1e-300, -1e-300]),
                             st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False))
vehicle_states = st.lists(edge_or_ordinary, min_size=7, max_size=7)
vehicle_inputs = st.tuples(st.one_of(st.sampled_from([0.0, 5.0]), st.floats(0.0, 6.0)),
                           *[edge_or_ordinary] * 6).map(list)


@settings(max_examples=500, deadline=None)
@given(state=vehicle_states, inputs=vehicle_inputs, substeps=st.sampled_from([1, 3]),
       dt=st.sampled_from([0.005, 0.02]), mass=st.floats(20.0, 40.0), inertia_xy=st.floats(-0.5, 0.5))
def test_vehicle_scalar_rk4_is_bit_identical_to_vector_rk4(state, inputs, substeps, dt, mass, inertia_xy):
    model = VehicleModel(VehicleParameters(mass=mass, inertia_xy=inertia_xy), substeps=substeps)
    model.state, model.inputs = list(state), list(inputs)
    expected = reference_step(model, state, inputs, dt)
    assert bits(model.step(dt)) == bits(expected)
    assert bits(model.state) == bits(expected)
    rates = model.derivatives(expected, inputs)
    assert bits(model.outputs()) == bits((rates[1], rates[7]))


class StiffCableModel(VehicleModel):
    """A variant: twice the cable moment, nothing else changed."""

    def force_terms(self, *args):
        lift, damping, coriolis_rigid_body, M_munk, M_cable = super().force_terms(*args)
        return lift, damping, coriolis_rigid_body, M_munk, 2.0 * M_cable


def test_vehicle_variant_overriding_force_terms_is_what_steps_and_outputs_use():
    state, inputs = [0.0, 3.0, 0.1, 0.02, -0.1, 0.2, 0.05], [5.0, 0.01, -0.02, 0.03, 1.0, -2.0, 3.0]
    base, stiff = VehicleModel(), StiffCableModel()
    for model in (base, stiff):
        model.state, model.inputs = list(state), list(inputs)
    terms = stiff.generalised_forces(*state[2:], *inputs)
    assert terms["cable"][2] == 2.0 * base.generalised_forces(*state[2:], *inputs)["cable"][2] != 0.0
    assert stiff.derivatives(state, inputs)[6] != base.derivatives(state, inputs)[6]
    expected = reference_step(stiff, state, inputs, 0.005)
    assert bits(stiff.step(0.005)) == bits(expected) != bits(base.step(0.005))
    rates = stiff.derivatives(expected, inputs)
    assert bits(stiff.outputs()) == bits((rates[1], rates[7])) != bits(base.outputs())


# -- slave kit ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def kit_slave():
    if str(ROOT / "components" / "slaves") not in sys.path:
        sys.path.insert(0, str(ROOT / "components" / "slaves"))
    from pythonfmu import Fmi2Causality, Fmi2Slave, Integer, Real
    from seavis_slavekit import SeaVisSlave

    class Probe(SeaVisSlave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.add_parameter("gain", "1", "a parameter", 2.0)
            for name in ("a", "b", "c"):
                self.add_input(name, "m", f"input {name}")
            for name in ("x", "y"):
                self.add_output(name, "m", f"output {name}", start=1.5)
            self.count = 3
            self.register_variable(Integer("count", causality=Fmi2Causality.parameter))
            self.hidden = 7.0
            self.register_variable(Real("custom", causality=Fmi2Causality.output,
                                        getter=lambda: self.hidden * 2.0, setter=lambda v: setattr(self, "hidden", v)))

        def build_core(self):
            pass

        def do_step(self, current_time, step_size):
            return True

    return Probe(instance_name="probe"), Fmi2Slave


def _refs(slave, *names):
    by_name = {v.name: vr for vr, v in slave.vars.items()}
    return [by_name[n] for n in names]


def test_kit_get_set_real_match_pythonfmu(kit_slave):
    slave, Fmi2Slave = kit_slave
    every = [vr for vr, v in slave.vars.items() if type(v).__name__ == "Real"]
    for vrs in (every, every[::-1], every[:1], every[2:4], [every[0], every[0]], []):
        assert slave.get_real(vrs) == Fmi2Slave.get_real(slave, vrs)
        assert type(slave.get_real(vrs)) is list
    inputs = _refs(slave, "a", "b", "c")
    slave.set_real(inputs, [0.25, -0.0, 3.0])
    assert Fmi2Slave.get_real(slave, inputs) == [0.25, -0.0, 3.0] and math.copysign(1, slave.b) < 0
    slave.set_real(inputs[:1], [9.0])
    assert slave.a == 9.0
    custom = _refs(slave, "custom")
    assert slave.get_real(custom) == [14.0]  # a getter of its own goes through pythonfmu's path
    slave.set_real(custom, [2.0])
    assert slave.hidden == 2.0 and slave.get_real(custom + inputs) == [4.0, 9.0, -0.0, 3.0]


def test_kit_plans_follow_a_reused_list_of_references(kit_slave):
    # The last list and its plan are kept: a caller that changes the same list in place, repeats it
    # or alternates lists still gets the values of the references it passes now.
    slave, Fmi2Slave = kit_slave
    refs = _refs(slave, "a", "b")
    slave.set_real(refs, [1.0, 2.0])
    assert slave.get_real(refs) == [1.0, 2.0]
    refs[1] = _refs(slave, "c")[0]
    slave.set_real(refs, [5.0, 6.0])
    assert (slave.a, slave.b, slave.c) == (5.0, 2.0, 6.0)
    assert slave.get_real(refs) == [5.0, 6.0] == Fmi2Slave.get_real(slave, refs)
    for vrs in (refs, _refs(slave, "x"), refs, _refs(slave, "custom"), refs):
        assert slave.get_real(vrs) == Fmi2Slave.get_real(slave, vrs)
    assert slave.get_real(tuple(refs)) == [5.0, 6.0]  # not a list: no last-list plan, the same values


def test_kit_errors_match_pythonfmu(kit_slave):
    slave, Fmi2Slave = kit_slave
    for vrs in (_refs(slave, "count"), [10 ** 6], _refs(slave, "x") + _refs(slave, "count")):
        for ours, theirs in ((lambda: slave.get_real(vrs), lambda: Fmi2Slave.get_real(slave, vrs)),
                             (lambda: slave.set_real(vrs, [1.0] * len(vrs)),
                              lambda: Fmi2Slave.set_real(slave, vrs, [1.0] * len(vrs)))):
            with pytest.raises(Exception) as expected:
                theirs()
            with pytest.raises(type(expected.value), match=str(expected.value).replace("!", ".")):
                ours()


# -- algorithm ----------------------------------------------------------------------------

def multirate_chain(test_fmus, hints, stop):
    names = [f"lag{i}" for i in range(len(hints))]
    taus = [0.05 * (i + 1) for i in range(len(hints))]
    components = [Component(name, test_fmus["Lag"], step_size=hint, parameters={"tau": tau})
                  for name, hint, tau in zip(names, hints, taus)]
    components[0].parameters["u"] = 1.0
    connections = [Connection(a, "y", b, "u") for a, b in zip(names, names[1:])]
    return System("multirate", components, connections, base_step=0.005, stop_time=stop), taus


def jacobi_reference(hints, taus, steps, h=0.005):
    """The exact recurrence: slave i steps at ticks k % n_i == 0 over t_{k+n_i} - t_k (t_k = k*h rounded)."""
    n = [1 if hint is None else round(hint / h) for hint in hints]
    y = [0.0] * len(n)
    rows = [list(y)]
    for k in range(steps):
        old = list(y)
        for i, ni in enumerate(n):
            if k % ni == 0:
                u = 1.0 if i == 0 else old[i - 1]
                dt = round((k + ni) * h, 12) - round(k * h, 12)
                y[i] = u + (old[i] - u) * math.exp(-dt / taus[i])
        rows.append(list(y))
    return np.array(rows)


@pytest.mark.parametrize("step_loop", ["native", "python"])
@pytest.mark.parametrize("hints", [(None, None, None), (None, 0.02, None), (None, 0.01, 0.015),
                                   (None, 0.01, 0.015, 0.025)])
def test_both_loops_follow_the_multirate_jacobi_recurrence(test_fmus, hints, step_loop):
    system, taus = multirate_chain(test_fmus, hints, stop=0.6)
    execution = Execution(system, step_loop=step_loop)
    memory = MemoryObserver()
    execution.add_observer(memory)
    outcome = execution.run()
    assert outcome.ok and outcome.steps == 120
    series = memory.series()
    expected = jacobi_reference(hints, taus, 120)
    for i in range(len(hints)):
        assert np.array_equal(series[f"lag{i}.y"], expected[:, i]), i
    assert np.array_equal(series["time"], [execution.algorithm.time_at(k) for k in range(121)])
    assert execution.algorithm.step_loop == step_loop


@pytest.mark.parametrize("t0, h", [(0.0, 0.005), (0.0, 0.02), (1.5, 0.005), (0.0, 0.001), (-2.0, 0.01),
                                   (0.0, 0.1), (0.0, 1 / 3)])
def test_times_are_those_of_rounding_t0_plus_k_h(t0, h):
    algorithm = FixedStepAlgorithm([], [], [], h, t0)
    if h != 1 / 3:
        assert decimal_ticks(t0, h) is not None
    rng = random.Random(1)
    ticks = list(range(2000)) + [rng.randrange(int(4000 / h)) for _ in range(2000)]  # up to 4000 s
    for k in ticks:
        assert algorithm.time_at(k) == round(t0 + k * h, 12), k
    assert algorithm.step() == algorithm.time_at(1) and algorithm.tick == 1


# -- observers ----------------------------------------------------------------------------

def reference_text(rows):
    return "".join(",".join(map(repr, row)) + "\n" for row in rows.tolist())


def test_format_rows_is_repr_of_every_value():
    rng = np.random.default_rng(7)
    special = np.array([[0.0, -0.0, 1e-310, 5e-324, -5e-324, 1e16, 1e-5, 123456789.125, 0.1, -np.inf, np.inf,
                         np.nan, 1.0, 2.0 ** 60]])
    held = np.repeat(rng.standard_normal((50, 7)), 4, axis=0)
    held[:, 3] = -0.0
    for block in (special, held, rng.standard_normal((333, 5)) * 10.0 ** rng.integers(-20, 20, (333, 5)),
                  np.zeros((1, 1)), np.array([[-0.0], [0.0], [-0.0]])):
        assert format_rows(block) == reference_text(block)
    assert format_rows(np.empty((0, 3))) == ""


def test_csv_observer_writes_packed_and_separate_buffers_alike(tmp_path):
    rng = np.random.default_rng(3)
    whole = (ctypes.c_double * 6)()
    packed = [(ctypes.c_double * 2).from_buffer(whole, 0), (ctypes.c_double * 4).from_buffer(whole, 16)]
    separate = [(ctypes.c_double * 2)(), (ctypes.c_double * 4)()]
    columns = ["time"] + [f"c{i}" for i in range(6)]
    observers = [CsvObserver(tmp_path / "packed.csv", block_rows=7), CsvObserver(tmp_path / "separate.csv", block_rows=7)]
    observers[0].start(columns, packed)
    observers[1].start(columns, separate)
    assert len(observers[0]._views) == 1 and len(observers[1]._views) == 2
    rows = []
    for k in range(30):
        values = rng.standard_normal(6).tolist()
        values[k % 6] = -0.0
        for buffers in (packed, separate):
            buffers[0][:] = values[:2]
            buffers[1][:] = values[2:]
        for observer in observers:
            observer.observe(k * 0.005)
        rows.append([k * 0.005] + values)
    for observer in observers:
        observer.finish()
    expected = ",".join(columns) + "\n" + reference_text(np.array(rows))
    assert (tmp_path / "packed.csv").read_text() == expected
    assert (tmp_path / "separate.csv").read_text() == expected
    buffer = io.StringIO()
    buffer.write(format_rows(np.array(rows)))
    assert buffer.getvalue() == reference_text(np.array(rows))
