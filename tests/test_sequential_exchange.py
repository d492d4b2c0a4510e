"""A sequential (Gauss-Seidel) order of exchange, declared by the system: exact values, rates, SSP, run.json.

The system is a chain of three ``Stamp`` test FMUs (tests/fmu_sources/seavis_test_stamp.py: ``y`` is the end
time of its last step, ``u_seen`` the input it stepped with), ``a.y -> b.u``, ``b.u_seen -> c.u`` and back
``c.u_seen -> a.u``. So every value that crosses a connection is a time point, and the tick at which it arrives
says which exchange ran: with Jacobi each link delays by one base step, with the order ``a, b, c`` the forward
links delay by none and the backward one by one. The values are asserted exactly, and against a plain fmpy loop
that steps the FMUs in sequence bit for bit. Our master runs through the command line, as a user would, so that
the SSP alone decides the exchange; libcosim and Ecos run the same archive unchanged, ignore the annotation and
give our Jacobi results.
"""

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from lxml import etree
# Imported at collection, before any FMU runs in this process (an FMU's pythonfmu copy has no builder binaries).
from pythonfmu.builder import FmuBuilder

from conftest import ROOT, TEST_FMU_SOURCES
from orchestrator.ssp.builder import SystemBuilder
from orchestrator.errors import InputError
from orchestrator.run.execution import Execution
from orchestrator.cli.export import export_system
from orchestrator.results.read import load_series
from orchestrator.ssp import read_system, ssd_bytes
from orchestrator.ssp.validate import schema

H = 0.005
STOP = 0.1
ROWS = round(STOP / H) + 1
ORDER = ("a", "b", "c")
SLOW = 0.02  #: b's step in the multi-rate variant: every 4th base step


def t(j):
    """The master's time point ``t_j`` (exact decimals: ``j·5/1000``)."""
    return j * 5 / 1000


def chain(stamp, order=(), slow=None, name="chain"):
    builder = SystemBuilder(name, stop_time=STOP, base_step=H, step_order=order)
    builder.add("a", stamp).add("b", stamp, step_size=slow).add("c", stamp)
    return builder.connect("a.y", "b.u").connect("b.u_seen", "c.u").connect("c.u_seen", "a.u")


@pytest.fixture(scope="module")
def stamp(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stamp")
    return Path(FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_stamp.py", dest=folder / "Stamp.fmu"))


@pytest.fixture(scope="module")
def archives(stamp, tmp_path_factory):
    """``{variant: .ssp}``: Jacobi and sequential, at one rate and with b slow."""
    folder = tmp_path_factory.mktemp("chains")
    variants = {"jacobi": ((), None), "sequential": (ORDER, None), "reversed": (ORDER[::-1], None),
                "jacobi_slow": ((), SLOW), "sequential_slow": (ORDER, SLOW), "slow_first": (("b", "a", "c"), SLOW)}
    return {variant: export_system(chain(stamp, order, slow).build(), folder / f"{variant}.ssp")
            for variant, (order, slow) in variants.items()}


def cli(*args):
    return subprocess.run([sys.executable, "-m", "orchestrator", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def runs(archives, tmp_path_factory):
    """``{variant: results folder}`` of ``run ARCHIVE`` with no option but the folder."""
    folders = {}
    for variant, archive in archives.items():
        folder = tmp_path_factory.mktemp(variant) / "run"
        done = cli("run", archive, "--out", folder, "--quiet")
        assert done.returncode == 0, done.stderr
        folders[variant] = folder
    return folders


def series(runs, variant):
    return load_series(runs[variant] / "results.csv")


def column(values):
    return np.array(values, dtype=float)


def test_jacobi_delays_every_link_by_one_base_step(runs):
    ours = series(runs, "jacobi")
    rows = range(ROWS)
    assert ours["time"].tolist() == [t(j) for j in rows]
    assert ours["a.y"].tolist() == [t(j) for j in rows]
    assert ours["b.u_seen"].tolist() == [0.0] + [t(j - 1) for j in rows[1:]]
    assert ours["c.u_seen"].tolist() == [0.0] + [t(max(j - 2, 0)) for j in rows[1:]]
    assert ours["a.u_seen"].tolist() == [0.0] + [t(max(j - 3, 0)) for j in rows[1:]]


def test_the_declared_order_hands_each_output_on_within_the_tick(runs):
    ours = series(runs, "sequential")
    rows = range(1, ROWS)
    assert ours["b.u_seen"].tolist() == [0.0] + [t(j) for j in rows]       # a stepped just before b
    assert ours["c.u_seen"].tolist() == [0.0] + [t(j) for j in rows]       # and b just before c
    assert ours["a.u_seen"].tolist() == [0.0] + [t(j - 1) for j in rows]   # c's from the tick before: a goes first
    assert ours["a.t"].tolist() == [0.0] + [t(j - 1) for j in rows]         # each steps from t_k over its step
    assert ours["a.dt"].tolist() == [0.0] + [t(j) - t(j - 1) for j in rows]


def test_the_reversed_order_delays_the_forward_links_and_not_the_backward_one(runs):
    ours = series(runs, "reversed")  # c, b, a
    rows = range(1, ROWS)
    assert ours["b.u_seen"].tolist() == [0.0] + [t(j - 1) for j in rows]
    assert ours["c.u_seen"].tolist() == [0.0] + [t(max(j - 2, 0)) for j in rows]
    assert ours["a.u_seen"].tolist() == [0.0] + [t(max(j - 2, 0)) for j in rows]  # c stepped just before a


def test_a_slow_component_in_the_order_steps_at_its_own_rate_and_holds(runs):
    ours = series(runs, "sequential_slow")
    rows = range(1, ROWS)
    start = [4 * ((j - 1) // 4) for j in rows]                                  # b's last step began at t_4m
    assert ours["b.t"].tolist() == [0.0] + [t(k) for k in start]
    assert ours["b.dt"].tolist() == [0.0] + [t(k + 4) - t(k) for k in start]
    assert ours["b.y"].tolist() == [0.0] + [t(k + 4) for k in start]
    assert ours["b.u_seen"].tolist() == [0.0] + [t(k + 1) for k in start]      # a's output of that very tick
    assert ours["c.u_seen"].tolist() == [0.0] + [t(k + 1) for k in start]      # b's held output, every tick
    assert ours["a.u_seen"].tolist() == [0.0, 0.0] + [t(k + 1) for k in start[:-1]]
    first = series(runs, "slow_first")  # b, a, c: b reads a's output of the tick before
    assert first["b.u_seen"].tolist() == [0.0] + [t(k) for k in start]
    assert first["c.u_seen"].tolist() == [0.0] + [t(k) for k in start]
    jacobi = series(runs, "jacobi_slow")  # Jacobi, for comparison: b's outputs reach c one base step later
    assert jacobi["b.u_seen"].tolist() == [0.0] + [t(k) for k in start]
    assert jacobi["c.u_seen"].tolist() == [0.0, 0.0] + [t(k) for k in start[:-1]]


def fmpy_sequential(stamp, order, decimations, rows, work):
    """A plain fmpy loop: each base tick, in ``order``, every due instance gets its inputs from the outputs as they
    are, steps and is read at once. ``[time, then every output of a, b, c]`` per row."""
    description = read_model_description(str(stamp))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    feeds = {"b": ("a", "y"), "c": ("b", "u_seen"), "a": ("c", "u_seen")}
    unzipped = extract(str(stamp), unzipdir=str(work))
    instances = {}
    for name in ORDER:
        instances[name] = FMU2Slave(guid=description.guid, unzipDirectory=unzipped, instanceName=name,
                                    modelIdentifier=description.coSimulation.modelIdentifier)
        instances[name].instantiate()
    values = {name: [0.0] * len(outputs) for name in ORDER}

    def read(name):
        values[name] = instances[name].getReal([refs[o] for o in outputs])

    def feed(name):
        source, output = feeds[name]
        instances[name].setReal([refs["u"]], [values[source][outputs.index(output)]])

    table = []
    try:
        for name in ORDER:  # initialised in the SSD's order, as our master does
            feed(name)
            instances[name].setupExperiment(startTime=0.0, stopTime=t(rows - 1))
            instances[name].enterInitializationMode()
            instances[name].exitInitializationMode()
            read(name)
        table.append([0.0] + [v for name in ORDER for v in values[name]])
        for k in range(rows - 1):
            for name in order:
                n = decimations[name]
                if k % n == 0:
                    feed(name)
                    instances[name].doStep(currentCommunicationPoint=t(k), communicationStepSize=t(k + n) - t(k))
                    read(name)
            table.append([t(k + 1)] + [v for name in ORDER for v in values[name]])
    finally:
        for instance in instances.values():
            instance.terminate()
            instance.fmi2FreeInstance(instance.component)  # the library stays loaded (see test_integer_boolean)
    return [f"{name}.{o}" for name in ORDER for o in outputs], np.array(table)


@pytest.mark.parametrize("variant, order, slow", [("sequential", ORDER, 1), ("reversed", ORDER[::-1], 1),
                                                  ("sequential_slow", ORDER, 4), ("slow_first", ("b", "a", "c"), 4)])
def test_a_plain_fmpy_loop_in_sequence_gives_the_same_bits(stamp, runs, tmp_path, variant, order, slow):
    names, table = fmpy_sequential(stamp, order, {"a": 1, "b": slow, "c": 1}, ROWS, tmp_path)
    ours = series(runs, variant)
    assert list(ours) == ["time"] + names
    for index, name in enumerate(["time"] + names):
        assert table[:, index].tobytes() == ours[name].tobytes(), name


def test_without_an_order_the_results_stay_those_of_every_jacobi_loop(archives, runs, tmp_path):
    from orchestrator.observer.observers import CsvObserver
    from orchestrator.algorithm.reference import ReferenceAlgorithm

    expected = (runs["jacobi_slow"] / "results.csv").read_bytes()
    system = read_system(archives["jacobi_slow"], work_dir=tmp_path / "unpacked")
    assert system.step_order == ()
    execution = Execution(system, algorithm=ReferenceAlgorithm)
    execution.add_observer(CsvObserver(tmp_path / "reference.csv"))
    assert execution.run().ok
    assert (tmp_path / "reference.csv").read_bytes() == expected


def test_the_annotation_round_trips_and_is_valid_ssp(archives, tmp_path):
    import fmpy.ssp.ssd

    system = read_system(archives["slow_first"], work_dir=tmp_path / "unpacked")
    assert system.step_order == ("b", "a", "c")
    written = zipfile.ZipFile(archives["slow_first"]).read("SystemStructure.ssd")
    assert ssd_bytes(system) == written  # read and written back: the same bytes
    text = written.decode()
    assert ('<ssc:Annotation type="org.fmi-ssp-orchestrator.exchange">\n'
            '        <orx:SequentialExchange>\n'
            '          <orx:Step component="b"/>\n'
            '          <orx:Step component="a"/>\n'
            '          <orx:Step component="c"/>\n'
            '        </orx:SequentialExchange>\n'
            '      </ssc:Annotation>\n'
            '    </ssd:Annotations>\n'
            '  </ssd:DefaultExperiment>') in text
    assert 'xmlns:orx="urn:fmi-ssp-orchestrator:exchange"' in text
    assert schema().validate(etree.fromstring(written).getroottree())  # fmpy's SSP 1.0 schema
    assert [e.name for e in fmpy.ssp.ssd.read_ssd(str(archives["slow_first"])).system.elements] == list(ORDER)
    jacobi = zipfile.ZipFile(archives["jacobi_slow"]).read("SystemStructure.ssd").decode()
    assert "orx" not in jacobi and "exchange" not in jacobi  # a Jacobi system's SSD as it was before
    assert read_system(archives["jacobi_slow"], work_dir=tmp_path / "j").step_order == ()


def test_run_json_and_the_report_say_which_exchange_ran(runs):
    sequential = json.loads((runs["sequential_slow"] / "run.json").read_text())
    assert sequential["exchange"] == {"scheme": "sequential", "order": ["a", "b", "c"]}
    assert sequential["master"]["step_loop"] == "python"
    assert sequential["step_sizes"] == {"a": H, "b": SLOW, "c": H}
    assert json.loads((runs["jacobi"] / "run.json").read_text())["exchange"] == {"scheme": "jacobi"}
    page = (runs["sequential_slow"] / "report.html").read_text()
    assert ("<th>order of exchange</th><td class=\"text\">sequential (Gauss-Seidel), each input from the outputs "
            "as they are when its component steps: a → b → c</td>") in page
    page = (runs["jacobi"] / "report.html").read_text()
    assert ("<th>order of exchange</th><td class=\"text\">Jacobi: every input from the outputs as they were at the "
            "start of the base step</td>") in page


def test_several_processes_are_refused_in_one_line(archives, tmp_path):
    done = cli("run", archives["sequential"], "--processes", 2, "--out", tmp_path / "run")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"{archives['sequential']}: processes = 2: the system declares a sequential order of exchange, in which each "
        "component waits for the outputs of the one before it, so one process steps them all; run it without "
        "--processes"]
    assert not (tmp_path / "run").exists()


# -- bad annotations ------------------------------------------------------------------------------------------------

GOOD = ('<orx:SequentialExchange>\n          <orx:Step component="a"/>\n          <orx:Step component="b"/>\n'
        '          <orx:Step component="c"/>\n        </orx:SequentialExchange>')
LISTING = "list each of a, b, c once, in the order to step them"


def with_annotation(archive, path, old, new, count=-1):
    """A copy of ``archive`` with ``old`` replaced by ``new`` (the first ``count`` times) in its SSD (our writer
    writes only good ones)."""
    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(path, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "SystemStructure.ssd":
                assert old.encode() in data
                data = data.replace(old.encode(), new.encode(), count)
            target.writestr(item, data)
    return path


def steps(*names):
    return "<orx:SequentialExchange>" + "".join(f'<orx:Step component="{n}"/>' for n in names) + \
        "</orx:SequentialExchange>"


ANNOTATION = '<ssc:Annotation type="org.fmi-ssp-orchestrator.exchange">'
BAD = {
    "unknown": (GOOD, steps("a", "bb", "c", "d"), "orx:SequentialExchange",
                "lists 'bb', 'd', which are not components of system 'chain'; " + LISTING),
    "one unknown": (GOOD, steps("a", "B", "c"), "orx:SequentialExchange",
                    "lists 'B', which is not a component of system 'chain'; " + LISTING),
    "twice": (GOOD, steps("a", "b", "a", "c"), "orx:SequentialExchange", "lists 'a' more than once; " + LISTING),
    "missing": (GOOD, steps("c", "a"), "orx:SequentialExchange", "leaves out 'b'; " + LISTING),
    "empty": (GOOD, "<orx:SequentialExchange/>", "orx:SequentialExchange",
              'lists no component; list every component once, in the order to step them: <orx:Step '
              'component="NAME"/>'),
    "no name": (GOOD, '<orx:SequentialExchange><orx:Step/><orx:Step component="b"/></orx:SequentialExchange>',
                "orx:Step", 'has no component attribute; name the component: <orx:Step component="NAME"/>'),
    "other element": (GOOD, '<orx:SequentialExchange><orx:Stage component="a"/></orx:SequentialExchange>',
                      "orx:Stage", 'is not an element of orx:SequentialExchange; list the components as '
                      '<orx:Step component="NAME"/>'),
    "not sequential": (GOOD, '<orx:Parallel/>', "orx:Parallel",
                       "is not an element of the org.fmi-ssp-orchestrator.exchange annotation; use "
                       '<orx:SequentialExchange><orx:Step component="NAME"/>...</orx:SequentialExchange>'),
    "nothing": (GOOD, "", ANNOTATION[1:-1],
                'declares no order of exchange; put <orx:SequentialExchange><orx:Step component="NAME"/>...'
                "</orx:SequentialExchange> in it"),
    "twice given": (ANNOTATION + "\n        " + GOOD + "\n      </ssc:Annotation>",
                    ANNOTATION + GOOD + "</ssc:Annotation>" + ANNOTATION + GOOD + "</ssc:Annotation>",
                    ANNOTATION[1:-1], "is given twice in ssd:DefaultExperiment; give one"),
}


def line_of(text, needle, occurrence=1):
    """The 1-based line of the ``occurrence``-th ``needle`` in ``text``."""
    at = -1
    for _ in range(occurrence):
        at = text.index(needle, at + 1)
    return text.count("\n", 0, at) + 1


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_annotation_is_one_line_naming_the_file_and_element(archives, tmp_path, case):
    old, new, element, message = BAD[case]
    archive = with_annotation(archives["sequential"], tmp_path / "bad.ssp", old, new)
    ssd = zipfile.ZipFile(archive).read("SystemStructure.ssd").decode()
    tag = "<" + element.split(" ")[0] if not element.startswith("ssc:") else "<ssc:Annotation type=\"org.fmi"
    line = line_of(ssd, tag, 2 if case == "twice given" else 1)
    expected = f"{archive} (SystemStructure.ssd): {element} (line {line}): {message}"
    with pytest.raises(InputError) as raised:
        read_system(archive, work_dir=tmp_path / "unpacked")
    assert str(raised.value) == expected
    if case in ("unknown", "no name"):  # the command line: that line, exit 2, nothing run
        for command in ("check", "run"):
            done = cli(command, archive, *(("--out", tmp_path / "out") if command == "run" else ()))
            assert done.returncode == 2 and done.stderr.strip().splitlines() == [expected], done.stderr
        assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("order, message", [
    (("a", "x", "c"), "lists 'x', which is not a component of system 'chain'"),
    (("a", "b", "c", "b"), "lists 'b' more than once"),
    (("a", "b"), "leaves out 'c'")])
def test_a_bad_order_in_python_is_refused_by_the_builder_and_the_master(stamp, order, message):
    expected = f"system 'chain': step_order: {message}; {LISTING}"
    with pytest.raises(InputError) as raised:
        chain(stamp, order).build()
    assert str(raised.value) == expected
    unchecked = chain(stamp, order).build(check=False)
    with pytest.raises(InputError) as raised:
        Execution(unchecked)  # a System built in code and not checked: refused before any instance exists
    assert str(raised.value) == expected


# -- other masters ----------------------------------------------------------------------------------------------------

def test_libcosim_ignores_the_annotation_and_runs_it_jacobi(archives, runs, tmp_path):
    pytest.importorskip("libcosimpy")
    from interop import run_libcosim_isolated

    theirs = run_libcosim_isolated(archives["sequential"], tmp_path / "libcosim", stop_time=STOP).series
    jacobi, sequential = series(runs, "jacobi"), series(runs, "sequential")
    assert list(theirs) == list(jacobi)
    for name in jacobi:
        assert theirs[name].tolist() == jacobi[name].tolist(), name
    assert theirs["c.u_seen"].tolist() != sequential["c.u_seen"].tolist()


#: Ecos in a child process (pythonfmu runs one copy of a slave script per process): ``path steps out names``
#: -> ``out.npz`` with ``time`` and ``values`` (row 0 after ``init()``, then one row per base step).
ECOS = r"""
import json, os, sys
import numpy as np
from ecospy import EcosSimulation, SimulationListener
path, steps, out, names = sys.argv[1], int(sys.argv[2]), sys.argv[3], json.loads(sys.argv[4])
simulation = EcosSimulation(ssp_path=path, step_size=0.005)
times, rows = [], []
def sample():
    times.append(simulation.get_time())
    rows.append([simulation.get_real(name.replace(".", "::", 1)) for name in names])
class Recorder(SimulationListener):
    def post(self, info):
        sample()
simulation.add_listener("recorder", Recorder())
simulation.init()
sample()
simulation.step(steps)
simulation.terminate()
np.savez(out, time=np.array(times), values=np.array(rows))
sys.stdout.flush(); os._exit(0)   # no interpreter finalisation: pythonfmu 0.7 may abort there (docs/INTEROP.md, 0)
"""


def test_ecos_ignores_the_annotation_and_runs_it_jacobi(archives, runs, tmp_path):
    try:
        import ecospy  # noqa: F401 - loads libecosc.so, which needs Debian's libtbb12
    except (ImportError, OSError) as error:
        pytest.skip(f"Ecos not available ({type(error).__name__}: {error})")
    jacobi = series(runs, "jacobi")
    names = ["a.u_seen", "b.u_seen", "c.u_seen"]
    done = subprocess.run([sys.executable, "-c", ECOS, str(archives["sequential"]), str(ROWS - 1),
                           str(tmp_path / "ecos.npz"), json.dumps(names)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    theirs = np.load(tmp_path / "ecos.npz")
    assert np.abs(theirs["time"] - jacobi["time"]).max() < 1e-12  # Ecos accumulates its time (t += h)
    for index, name in enumerate(names):  # Jacobi's delays: one base step per link, to Ecos's round-off
        assert np.abs(theirs["values"][:, index] - jacobi[name]).max() < 1e-12, name
    assert np.abs(theirs["values"][:, 2] - series(runs, "sequential")["c.u_seen"]).max() > H / 2


# -- campaigns --------------------------------------------------------------------------------------------------------

def test_a_campaign_runs_the_declared_order_on_reused_instances(stamp, test_fmus, monkeypatch, tmp_path):
    """The order reaches the workers in the bundle, and a reused execution (fmi2Reset) keeps stepping in it."""
    import gzip

    from orchestrator.campaign import Campaign, label_systems, make_bundle, parse_grid, run_case, worker
    from orchestrator.run.runner import run_system

    process = worker.WorkerProcess()
    monkeypatch.setattr(worker, "PROCESS", process)

    def ramp_into_lags(order):
        return (SystemBuilder("lags", stop_time=0.2, base_step=H, step_order=order)
                .add("ramp", stamp).add("fast", test_fmus["Lag"], parameters={"tau": 0.05})
                .add("slow", test_fmus["Lag"], step_size=SLOW, parameters={"tau": 0.05})
                .connect("ramp.y", "fast.u").connect("fast.y", "slow.u").build())

    system = ramp_into_lags(("ramp", "fast", "slow"))
    campaign = Campaign(label_systems([system]), grid=parse_grid(["fast.tau=0.05,0.1,0.2"]))
    campaign.check()
    bundle = make_bundle(campaign)
    assert bundle.systems[0].step_order == ("ramp", "fast", "slow")
    results = [(case, run_case(bundle, case.payload(campaign.stop_time_of(case.system)), keep_results=True))
               for case in campaign.cases()]
    assert process.executions.built == 1 and process.executions.reused == 2
    tables = set()
    for case, result in results:
        assert result["status"] == "completed", result["error"]
        assert json.loads(result["run_info"])["exchange"] == {"scheme": "sequential",
                                                               "order": ["ramp", "fast", "slow"]}
        alone, _ = run_system(system, tmp_path / case.case_id, case.overrides, progress=False, report=False)
        assert alone.ok
        csv = (tmp_path / case.case_id / "results.csv").read_bytes()
        assert gzip.decompress(result["csv_gz"]) == csv, case.case_id
        jacobi, _ = run_system(ramp_into_lags(()), tmp_path / f"{case.case_id}_jacobi", case.overrides,
                               progress=False, report=False)
        assert (tmp_path / f"{case.case_id}_jacobi" / "results.csv").read_bytes() != csv
        tables.add(csv)
    assert len(tables) == 3
    assert campaign.digest() != Campaign(label_systems([ramp_into_lags(())]),
                                         grid=parse_grid(["fast.tau=0.05,0.1,0.2"])).digest()


def test_the_annotation_elsewhere_than_the_experiment_is_refused_not_ignored(archives, tmp_path):
    moved = ANNOTATION + GOOD + "</ssc:Annotation>"
    ssd = zipfile.ZipFile(archives["sequential"]).read("SystemStructure.ssd").decode()
    first_end = ssd.index("</ssd:Component>")
    archive = with_annotation(archives["sequential"], tmp_path / "moved.ssp", ssd[first_end - 200:first_end + 16],
                              ssd[first_end - 200:first_end] + "<ssd:Annotations>" + moved + "</ssd:Annotations>"
                              "</ssd:Component>", count=1)
    text = zipfile.ZipFile(archive).read("SystemStructure.ssd").decode()
    line = line_of(text, ANNOTATION)
    with pytest.raises(InputError) as raised:
        read_system(archive, work_dir=tmp_path / "unpacked")
    assert str(raised.value) == (f"{archive} (SystemStructure.ssd): ssc:Annotation "
                                 f"type=\"org.fmi-ssp-orchestrator.exchange\" of ssd:Component 'a' (line {line}): "
                                 "has no effect here; put the order of exchange in ssd:DefaultExperiment")
