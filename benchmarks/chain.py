"""The standard chain of three trivial FMUs: ``lag1 -> lag2 -> lag3``.

Three instances of the test FMU ``Lag`` (``tests/fmu_sources/seavis_test_lag.py``,
a first-order lag ``y' = (u - y)/tau`` discretised exactly per step), each
stepping at 200 Hz. ``lag1`` is driven by its input's start value ``u = 1``
(bound as a parameter, not connected); ``lag1.y -> lag2.u`` and
``lag2.y -> lag3.u``. Per macro step every master therefore makes the same
eight FMI calls: three ``fmi2DoStep``, three ``fmi2GetReal`` (one output each)
and two ``fmi2SetReal`` (the connected inputs).

``lag1.u`` is deliberately *not* declared as an SSD connector: fmpy's
``simulate_ssp`` sets every declared input connector at every step (0.0 when
it is not connected), which would both add a ninth FMI call and change the
results. With the binding only, all three masters compute the same values
(checked by the benchmark).
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

LAG_SOURCE = ROOT / "tests" / "fmu_sources" / "seavis_test_lag.py"

#: Macro step of the chain [s] (200 Hz) and its length [s]: 4000 macro steps.
BASE_STEP = 0.005
STOP_TIME = 20.0
TAUS = {"lag1": 0.05, "lag2": 0.1, "lag3": 0.2}


def build_lag_fmu(dest_dir):
    """Build ``Lag.fmu`` into ``dest_dir`` with pythonfmu's FmuBuilder; return its path."""
    from pythonfmu.builder import FmuBuilder

    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    return Path(FmuBuilder.build_FMU(LAG_SOURCE, dest=dest_dir / "Lag.fmu"))


def chain_system(lag_fmu, stop_time=STOP_TIME):
    """The chain as an :class:`orchestrator.model.system.System`."""
    from orchestrator.model.system import Component, Connection, Connector, System

    components = []
    for name, tau in TAUS.items():
        parameters = {"tau": tau}
        connectors = [Connector("tau", "parameter", "Real")]
        if name == "lag1":
            parameters["u"] = 1.0  # start value of the unconnected input (see the module docstring)
        else:
            connectors.append(Connector("u", "input", "Real"))
        connectors.append(Connector("y", "output", "Real"))
        components.append(Component(name, Path(lag_fmu), source="resources/Lag.fmu", parameters=parameters,
                                    connectors=connectors))
    connections = [Connection("lag1", "y", "lag2", "u"), Connection("lag2", "y", "lag3", "u")]
    return System("lag_chain", components, connections, base_step=BASE_STEP, start_time=0.0, stop_time=stop_time,
                  description="three first-order lags in a chain (benchmark)")


def write_chain_ssp(lag_fmu, path, stop_time=STOP_TIME):
    """Write the chain as an ``.ssp`` with the project's SSP writer; return its path."""
    from orchestrator.ssp.writer import write_ssp

    return Path(write_ssp(chain_system(lag_fmu, stop_time), path))


def expected_final_values(steps, h=BASE_STEP):
    """``(lag1.y, lag2.y, lag3.y)`` after ``steps`` Jacobi macro steps (the exact recurrence)."""
    import math

    a = [math.exp(-h / TAUS[n]) for n in ("lag1", "lag2", "lag3")]
    y1 = y2 = y3 = 0.0
    for _ in range(steps):
        y1, y2, y3 = 1.0 + (y1 - 1.0) * a[0], y1 + (y2 - y1) * a[1], y2 + (y3 - y2) * a[2]
    return y1, y2, y3
