"""The package structure holds (docs/ARCHITECTURE.md): the generic master's layers and the third-party packages
each may import, as ARCHITECTURE.md's table states them; no cycle between packages or modules; nothing of SeaVis
or components/ in a generic package; reading an SSP without the stepping engine; a generic master that names
nothing of SeaVis; no private names imported across modules; matplotlib only through orchestrator.report.mplsvg;
every module named in docs/ARCHITECTURE.md's tables; modules of a readable size."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ICD = ROOT.parent / "shared" / "ICD.md"
PACKAGES = ("orchestrator", "components/seavis_core", "components/seavis_design", "components/slaves")
#: The generic master: every module of orchestrator/ outside the application package.
APPLICATION_PACKAGE = ROOT / "orchestrator" / "seavis"
MAX_LINES = 600


def python_files(folder):
    return sorted(p for p in (ROOT / folder).rglob("*.py") if "__pycache__" not in p.parts)


def generic_modules():
    return [p for p in python_files("orchestrator") if APPLICATION_PACKAGE not in p.parents]


def icd_names():
    """Instance names and ``instance.connector`` columns of the ICD's table, read from ICD.md itself."""
    if not ICD.is_file():
        pytest.skip(f"the interface contract {ICD} is not beside this checkout (CI and the work tree have it)")
    instances, columns = set(), set()
    for line in ICD.read_text(encoding="utf-8").splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) != 5 or not cells[0].startswith("`"):
            continue
        instance = cells[0].strip("`")
        instances.add(instance)
        for cell in cells[3:5]:
            for connector in re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", cell):
                columns.add(f"{instance}.{connector}")
    return instances, columns


def test_the_icd_table_is_read():
    instances, columns = icd_names()
    assert instances == {"environment", "vehicle", "sensors", "controller", "servos"}
    assert {"environment.altitude_ref", "vehicle.z", "servos.pwm_tail", "controller.u_port"} <= columns


@pytest.mark.parametrize("path", generic_modules(), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_generic_master_names_nothing_of_seavis(path):
    """No ICD instance or column, and no 'SeaVis', anywhere in a generic module (code, strings, comments)."""
    instances, columns = icd_names()
    text = path.read_text(encoding="utf-8")
    found = sorted({name for name in columns if re.search(rf"(?<![\w.]){re.escape(name)}(?!\w)", text)})
    found += sorted({name for name in instances if re.search(rf"\b{name}\b", text)})
    found += sorted(set(re.findall(r"(?i)seavis\w*", text)))
    assert not found, f"{path.relative_to(ROOT)} names {found}: move SeaVis knowledge to orchestrator/seavis/"


def module_name(path):
    relative = path.relative_to(ROOT / "components" if path.is_relative_to(ROOT / "components") else ROOT)
    parts = list(relative.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path):
    """``[(imported module, [names], line)]`` of one file, relative imports resolved."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, [], node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.append((target, [alias.name for alias in node.names], node.lineno))
    return found


def all_modules():
    return {module_name(p): p for folder in PACKAGES if (ROOT / folder).exists() for p in python_files(folder)}


def import_graph():
    modules = all_modules()
    graph = {name: set() for name in modules}
    for name, path in modules.items():
        for target, names, _ in imports_of(path):
            candidates = [target] + [f"{target}.{n}" for n in names]
            graph[name] |= {c for c in candidates if c in modules and c != name}
    return graph


def find_cycles(graph):
    """Every cycle a depth-first walk of ``graph`` ({module: {imported modules}}) closes."""
    cycles, state = [], {}

    def visit(node, stack):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    return cycles


def test_the_cycle_finder_finds_cycles():
    assert find_cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b", "a"]]
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_no_import_cycles():
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_no_private_names_imported_across_modules():
    modules = all_modules()
    offenders = []
    for name, path in modules.items():
        for target, names, line in imports_of(path):
            if target not in modules:
                continue
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private:
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports {private} from {target}")
    assert not offenders, "\n".join(offenders)


ARCHITECTURE = ROOT / "docs" / "ARCHITECTURE.md"
#: Which section of docs/ARCHITECTURE.md names the modules of which folder (the paper's modules, one job each, are
#: described in docs/PAPER.md).
DOCUMENTED_FOLDERS = {
    "orchestrator": "### The top-level modules", "orchestrator/model": "### `model/`",
    "orchestrator/fmi": "### `fmi/`", "orchestrator/ssp": "### `ssp/`", "orchestrator/algorithm": "### `algorithm/`",
    "orchestrator/observer": "### `observer/` and `manipulator/`",
    "orchestrator/manipulator": "### `observer/` and `manipulator/`", "orchestrator/results": "### `results/`",
    "orchestrator/report": "### `report/`", "orchestrator/run": "### `run/`", "orchestrator/cli": "### `cli/`",
    "orchestrator/campaign": "### Campaigns", "orchestrator/seavis": "## The SeaVis application",
}


def architecture_section(heading):
    """The text of docs/ARCHITECTURE.md from the line that starts with ``heading`` to the next heading."""
    text = ARCHITECTURE.read_text(encoding="utf-8")
    start = re.search(rf"^{re.escape(heading)}(?: .*)?$", text, re.MULTILINE)
    assert start, f"docs/ARCHITECTURE.md has no section {heading!r}"
    end = re.search(r"^#", text[start.end():], re.MULTILINE)
    return text[start.end():start.end() + end.start() if end else len(text)]


def documented_modules(heading):
    """The ``name.py`` files named in backticks in the section of docs/ARCHITECTURE.md under ``heading``."""
    return set(re.findall(r"`(\w+\.py)`", architecture_section(heading)))


def test_every_package_has_its_section():
    packages = {str(p.parent.relative_to(ROOT)) for p in (ROOT / "orchestrator").glob("*/__init__.py")}
    assert packages | {"orchestrator"} == set(DOCUMENTED_FOLDERS)


@pytest.mark.parametrize("folder", sorted(DOCUMENTED_FOLDERS))
def test_every_module_is_in_the_architecture_tables(folder):
    # A module missing from the tables is one a newcomer cannot find from docs/ARCHITECTURE.md.
    named = documented_modules(DOCUMENTED_FOLDERS[folder])
    missing = [p.name for p in sorted((ROOT / folder).glob("*.py")) if p.name not in ("__init__.py", "__main__.py")
               and p.name not in named]
    assert not missing, f"{folder}: not in docs/ARCHITECTURE.md under {DOCUMENTED_FOLDERS[folder]!r}: {missing}"


# -- the layers ----------------------------------------------------------------------------------------------

LAYERS_HEADING = "## The layers of the generic master"


def layer_table():
    """``{package: (layer, {third-party names})}`` from docs/ARCHITECTURE.md's table; a package is a top-level
    module (``errors``) or a folder of orchestrator/ (``fmi``)."""
    table = {}
    for line in architecture_section(LAYERS_HEADING).splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) != 4 or not cells[0].isdigit():
            continue
        package = re.fullmatch(r"`(\w+)(?:\.py|/)`", cells[1])
        assert package, f"docs/ARCHITECTURE.md: {cells[1]!r} is not `name.py` or `name/`"
        table[package.group(1)] = (int(cells[0]), set(re.findall(r"`([\w.]+)`", cells[3])))
    return table


def package_of(module):
    """The package of the layer table that an ``orchestrator`` module belongs to; None for ``orchestrator`` itself."""
    parts = module.split(".")
    return parts[1] if parts[0] == "orchestrator" and len(parts) > 1 else None


def generic_imports():
    """``[(importing module, its package, imported module, line)]`` of every module of orchestrator/, relative
    imports resolved and ``from orchestrator import x`` counted as importing ``orchestrator.x``."""
    modules = all_modules()
    found = []
    for name, path in modules.items():
        if not name.startswith("orchestrator.") or name == "orchestrator.__main__":
            continue
        for target, names, line in imports_of(path):
            if target == "orchestrator":
                found += [(name, package_of(name), f"orchestrator.{n}", line) for n in names
                          if f"orchestrator.{n}" in modules]
            else:
                found.append((name, package_of(name), target, line))
    return found


def layer_violations(imports, table):
    """Each import of an orchestrator package that is not of a lower layer than the importing one."""
    found = []
    for name, package, target, line in imports:
        imported = package_of(target)
        if imported is None or imported == package:
            continue
        if imported not in table:
            found.append(f"{name}:{line} imports {target}, of a package not in the layer table")
        elif table[imported][0] >= table[package][0]:
            found.append(f"{name}:{line} (layer {table[package][0]}, {package}) imports {target} "
                         f"(layer {table[imported][0]}, {imported})")
    return found


def third_party_violations(imports, table):
    """Each import of a third-party package that the importing package's row does not list."""
    found = []
    for name, package, target, line in imports:
        top = target.split(".")[0]
        if top in sys.stdlib_module_names or top in ("orchestrator", ""):
            continue
        if top not in table[package][1]:
            found.append(f"{name}:{line} imports {target}; {package} may import only {sorted(table[package][1])}")
    return found


def package_graph(imports):
    graph = {}
    for _, package, target, _ in imports:
        graph.setdefault(package, set())
        imported = package_of(target)
        if imported is not None and imported != package:
            graph[package].add(imported)
            graph.setdefault(imported, set())
    return graph


def test_the_layer_table_names_every_package_once():
    table = layer_table()
    packages = {p.stem for p in (ROOT / "orchestrator").glob("*.py") if p.stem not in ("__init__", "__main__")}
    packages |= {p.parent.name for p in (ROOT / "orchestrator").glob("*/__init__.py")}
    assert set(table) == packages
    assert table["errors"] == (0, set()) and table["seavis"][0] == max(layer for layer, _ in table.values())
    assert not any("libcosimpy" in allowed or "ecospy" in allowed for _, allowed in table.values())


def test_the_layer_checks_find_what_breaks_the_rules():
    table = {"errors": (0, set()), "fmi": (3, {"fmpy"}), "ssp": (4, {"lxml"}), "observer": (6, set()),
             "manipulator": (6, set())}
    imports = [("orchestrator.ssp.reader", "ssp", "orchestrator.fmi.values", 1),
               ("orchestrator.ssp.reader", "ssp", "orchestrator.ssp.names", 2),
               ("orchestrator.fmi.slave", "fmi", "orchestrator.ssp.reader", 3),
               ("orchestrator.observer.a", "observer", "orchestrator.manipulator.b", 4),
               ("orchestrator.fmi.slave", "fmi", "orchestrator", 5)]
    assert layer_violations(imports, table) == [
        "orchestrator.fmi.slave:3 (layer 3, fmi) imports orchestrator.ssp.reader (layer 4, ssp)",
        "orchestrator.observer.a:4 (layer 6, observer) imports orchestrator.manipulator.b (layer 6, manipulator)"]
    third = [("orchestrator.fmi.slave", "fmi", "fmpy.fmi2", 1), ("orchestrator.fmi.slave", "fmi", "ctypes", 2),
             ("orchestrator.ssp.reader", "ssp", "fmpy", 3), ("orchestrator.ssp.reader", "ssp", "lxml.etree", 4)]
    assert third_party_violations(third, table) == [
        "orchestrator.ssp.reader:3 imports fmpy; ssp may import only ['lxml']"]
    assert find_cycles(package_graph(imports)) == [["fmi", "ssp", "fmi"]]


def test_no_package_imports_its_own_layer_or_above():
    violations = layer_violations(generic_imports(), layer_table())
    assert not violations, "imports against the layers of docs/ARCHITECTURE.md:\n" + "\n".join(violations)


def test_each_package_imports_only_its_third_party_packages():
    violations = third_party_violations(generic_imports(), layer_table())
    assert not violations, "imports not in docs/ARCHITECTURE.md's table:\n" + "\n".join(violations)


def test_no_import_cycle_between_packages():
    cycles = find_cycles(package_graph(generic_imports()))
    assert not cycles, "package cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_no_generic_package_imports_the_application_or_the_components():
    components = {p.name for p in (ROOT / "components").iterdir() if p.is_dir()} | {"components"}
    found = [f"{name}:{line} imports {target}" for name, package, target, line in generic_imports()
             if package != "seavis" and (target.startswith("orchestrator.seavis")
                                         or target.split(".")[0] in components)]
    assert not found, "\n".join(found)


READ_AN_SSP = """
import sys
from orchestrator.ssp import check_system, read_system
check_system(read_system(sys.argv[1]))
print(" ".join(sorted(name for name in sys.modules if name.startswith("orchestrator"))))
"""


def test_reading_and_checking_an_ssp_does_not_load_the_stepping_engine(ssp_dir):
    done = subprocess.run([sys.executable, "-c", READ_AN_SSP, str(ssp_dir / "ledges.ssp")], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    loaded = set(done.stdout.split())
    assert "orchestrator.ssp.validate" in loaded and "orchestrator.fmi.model_description" in loaded
    table = layer_table()
    above = sorted(name for name in loaded if package_of(name) and table[package_of(name)][0] > table["ssp"][0])
    assert above == [], f"reading an SSP loaded {above}"


#: What :mod:`orchestrator.report.mplsvg` provides for drawing with matplotlib.
MPLSVG_NAMES = {"plt", "svg_of", "SVG_METADATA"}


def test_matplotlib_is_reached_only_through_mplsvg():
    # mplsvg sets the backend and the SVG options that make reports byte-identical; a module that imported
    # matplotlib itself, or took plt from another module than mplsvg, would depend on who imported it first.
    offenders = []
    for name, path in all_modules().items():
        for target, names, line in imports_of(path):
            where = f"{path.relative_to(ROOT)}:{line}"
            if target.split(".")[0] == "matplotlib" and name != "orchestrator.report.mplsvg":
                offenders.append(f"{where} imports {target}; use orchestrator.report.mplsvg")
            elif MPLSVG_NAMES & set(names) and target != "orchestrator.report.mplsvg":
                offenders.append(f"{where} imports {sorted(MPLSVG_NAMES & set(names))} from {target}, "
                                 f"not from orchestrator.report.mplsvg")
    assert not offenders, "\n".join(offenders)


@pytest.mark.parametrize("path", [p for folder in PACKAGES if (ROOT / folder).exists() for p in python_files(folder)],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_modules_stay_readable(path):
    lines = len(path.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"{path.relative_to(ROOT)} has {lines} lines; split it along its jobs"
