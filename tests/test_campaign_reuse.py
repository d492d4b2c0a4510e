"""A worker reuses each system's execution between cases (fmi2Reset): every result identical to a fresh single run.

The cases go through :func:`orchestrator.campaign.run_case` (what a Dask task runs) in one process, in a
shuffled order, so each case runs on instances that ran other cases (other systems, parameters, seeds, failures)
before; each is compared with the same case run alone by :func:`orchestrator.run.runner.run_system` (the ``run``
command's code path) on new instances: every recorded column bit for bit (the CSV files byte for byte: values are
written with ``repr``) and the campaign metrics exactly.
"""

import gzip
import random

import pytest

from orchestrator.campaign import Campaign, label_systems, make_bundle, parse_grid, run_case, worker
from orchestrator.campaign.reuse import ExecutionPool, ReusableExecution
from orchestrator.errors import InputError, RunError
from orchestrator.results.read import load_series
from orchestrator.run.runner import RunTimes, run_system
from orchestrator.ssp import read_system
from orchestrator.model.system import Component, Connection, System


@pytest.fixture
def process(monkeypatch):
    """A worker process of its own: no execution or application kept from other tests."""
    fresh = worker.WorkerProcess()
    monkeypatch.setattr(worker, "PROCESS", fresh)
    yield fresh
    fresh.executions.clear()


def shuffled_results(campaign, seed):
    """Every case of ``campaign`` through ``run_case`` in one process, in a shuffled order: ``[(case, result)]``."""
    campaign.check()
    bundle = make_bundle(campaign)
    cases = campaign.cases()
    random.Random(seed).shuffle(cases)
    return bundle, [(case, run_case(bundle, case.payload(campaign.stop_time_of(case.system)), keep_results=True))
                    for case in cases]


def assert_same_as_a_single_run(bundle, case, result, stop_time, folder):
    """``result`` of the reusing worker path against ``case`` run alone on new instances."""
    system = worker.PROCESS.systems(bundle)[case.system]
    outcome, _ = run_system(system, folder, case.overrides, times=RunTimes(stop_time=stop_time), progress=False,
                            report=False)
    assert result["status"] == outcome.status, case.case_id
    assert result["end_time_s"] == outcome.end_time, case.case_id
    alone = (folder / "results.csv").read_bytes()
    assert gzip.decompress(result["csv_gz"]) == alone, f"case {case.case_id}: a recorded value differs"
    if outcome.ok:
        expected = worker.PROCESS.application(bundle, case.system).campaign_metrics(load_series(folder))
        assert result["metrics"] == expected, case.case_id
    return alone


def test_ledges_cases_on_reused_instances_equal_single_runs(ssp_dir, process, tmp_path):
    paths = [ssp_dir / "ledges_disturbed.ssp", ssp_dir / "ledges_pid.ssp"]
    systems = label_systems([read_system(p) for p in paths], [str(p) for p in paths])
    # Disturbances from x = 2 m (t ≈ 0.4 s) or 10 m, seeded disturbances and sensor noise, LQR and PID.
    campaign = Campaign(systems, grid=parse_grid(["environment.disturbance_x_start=2,10"]), seeds=2,
                        fixed={("environment", "disturbance_sigma"): 0.4}, stop_time=4.0)
    bundle, results = shuffled_results(campaign, seed=7)
    assert process.executions.built == 2 and process.executions.reused == 6  # one build per system
    tables = set()
    for case, result in results:
        assert result["status"] == "completed", result["error"]
        tables.add(assert_same_as_a_single_run(bundle, case, result, 4.0, tmp_path / case.case_id))
    assert len(tables) == 8  # every case differs from every other: the parameters and seeds reached the FMUs


def lag_faulty_campaign(test_fmus):
    components = [Component("source", test_fmus["Lag"], parameters={"tau": 0.05, "u": 1.0}),
                  Component("faulty", test_fmus["Faulty"], parameters={"mode": 0, "fail_at": 0.5})]
    system = System("faulty", components, [Connection("source", "y", "faulty", "u")], stop_time=1.0)
    # mode 0 passes through; 1 raises in do_step (fmi2Fatal); 2 returns False (fmi2Discard); 3 outputs NaN.
    return Campaign(label_systems([system]), grid=parse_grid(["faulty.mode=0,1,2,3", "source.tau=0.05,0.1"]))


def test_cases_after_failed_cases_equal_single_runs(test_fmus, process, tmp_path):
    bundle, results = shuffled_results(lag_faulty_campaign(test_fmus), seed=3)
    statuses = {}
    for case, result in results:
        statuses[case.overrides[("faulty", "mode")]] = result["status"]
        assert_same_as_a_single_run(bundle, case, result, 1.0, tmp_path / case.case_id)
    assert statuses == {0.0: "completed", 1.0: "failed", 2.0: "failed", 3.0: "failed"}
    # A discarded step or a NaN output leaves the instances resettable; fmi2Fatal does not (FMI 2.0): rebuilt.
    assert process.executions.reused >= 2 and process.executions.built >= 2
    assert process.executions.built + process.executions.reused == 8


@pytest.fixture(scope="module")
def set_count_fmu(tmp_path_factory):
    from pathlib import Path

    from pythonfmu.builder import FmuBuilder

    sources = Path(__file__).resolve().parent / "fmu_sources"
    return Path(FmuBuilder.build_FMU(sources / "seavis_test_setcount.py",
                                     dest=tmp_path_factory.mktemp("setcount") / "SetCount.fmu"))


@pytest.mark.parametrize("step_loop", ["native", "python"])
def test_a_restarted_run_makes_the_fmi_calls_of_a_new_one(test_fmus, set_count_fmu, step_loop):
    """Counted by an FMU: the C loop leaves out an fmi2SetReal whose values it gave last (native_loop); on
    restarted instances "last" must be this run's, or a constant input would never be set again."""
    from orchestrator.run.execution import Execution
    from orchestrator.observer.observers import MemoryObserver

    components = [Component("source", test_fmus["Lag"], parameters={"tau": 0.05, "u": 0.0}),  # y stays 0.0
                  Component("counter", set_count_fmu)]
    system = System("constant", components, [Connection("source", "y", "counter", "u")], stop_time=0.5)

    def recorded(execution):
        memory = MemoryObserver()
        execution.add_observer(memory)
        assert execution.run(0.5).ok
        return {name: values.tobytes() for name, values in memory.series().items()}

    alone = recorded(Execution(system, step_loop=step_loop))
    reused = ReusableExecution(system, step_loop=step_loop)
    try:
        assert recorded(reused) == alone
        for _ in range(2):
            reused.restart({}, 0.5)
            assert recorded(reused) == alone
    finally:
        reused.dispose()


def test_an_execution_that_cannot_be_reset_is_rebuilt_and_bad_overrides_are_refused(test_fmus, tmp_path):
    campaign = lag_faulty_campaign(test_fmus)
    system = campaign.systems[0].system
    pool = ExecutionPool()
    fatal = pool.acquire("k", system, {("faulty", "mode"): 1}, 1.0)
    assert isinstance(fatal, ReusableExecution)
    assert "returned fatal" in fatal.run(1.0).error and not fatal.reusable
    pool.release("k", fatal)
    assert all(not slave.alive for slave in fatal.slaves)  # closed, not kept
    with pytest.raises(RunError, match="cannot be reused"):
        fatal.restart({}, 1.0)
    kept = pool.acquire("k", system, {}, 1.0)
    assert kept is not fatal and pool.built == 2
    assert kept.run(1.0).ok
    pool.release("k", kept)
    with pytest.raises(InputError, match="no variable 'tua'"):
        pool.acquire("k", system, {("source", "tua"): 0.1}, 1.0)
    assert all(not slave.alive for slave in kept.slaves)  # a refused restart frees the execution
    pool.clear()


def test_an_fmu_that_passed_its_probe_is_not_checked_again_in_the_process(test_fmus, monkeypatch):
    from orchestrator.fmi import probe

    lag = str(test_fmus["Lag"])
    probe.probe_fmus([(lag, lag, "lag", "Lag")])  # probed (or remembered from the disk cache)
    monkeypatch.setattr(probe, "_key", lambda fmu: pytest.fail("hashed again"))
    probe.probe_fmus([(lag, lag, "lag", "Lag")])
    monkeypatch.setattr(probe, "_PASSED", set())  # forgotten: checked (hashed) again
    with pytest.raises(pytest.fail.Exception, match="hashed again"):
        probe.probe_fmus([(lag, lag, "lag", "Lag")])


def _profiler_enabled():
    import dask

    return dask.config.get("distributed.worker.profile.enabled")


def test_local_workers_run_without_dasks_statistical_profiler():
    from orchestrator.campaign import engine

    client, description, close = engine.connect(1)
    try:
        assert set(client.run(_profiler_enabled).values()) == {False}
        assert description["worker_config"] == {"distributed.worker.profile.enabled": False}
    finally:
        close()
