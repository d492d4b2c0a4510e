"""The package structure holds: a generic master that names nothing of SeaVis, no import cycles,
no private names imported across modules, matplotlib only through orchestrator.report.mplsvg, every module named in
docs/ARCHITECTURE.md's tables, and modules of a readable size (docs/ARCHITECTURE.md)."""

import ast
import re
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
DOCUMENTED_FOLDERS = {"orchestrator": "## The generic master", "orchestrator/ssp": "## The generic master",
                      "orchestrator/campaign": "### Campaigns", "orchestrator/seavis": "## The SeaVis application"}


def documented_modules(heading):
    """The ``name.py`` files named in backticks in the section of docs/ARCHITECTURE.md under ``heading``."""
    text = ARCHITECTURE.read_text(encoding="utf-8")
    section = text[text.index(heading + " "):]
    section = section[:re.search(r"\n##+ ", section[len(heading):]).start() + len(heading)]
    return set(re.findall(r"`(\w+\.py)`", section))


@pytest.mark.parametrize("folder", sorted(DOCUMENTED_FOLDERS))
def test_every_module_is_in_the_architecture_tables(folder):
    # A module missing from the tables is one a newcomer cannot find from docs/ARCHITECTURE.md.
    named = documented_modules(DOCUMENTED_FOLDERS[folder])
    missing = [p.name for p in sorted((ROOT / folder).glob("*.py")) if p.name not in ("__init__.py", "__main__.py")
               and p.name not in named]
    assert not missing, f"{folder}: not in docs/ARCHITECTURE.md under {DOCUMENTED_FOLDERS[folder]!r}: {missing}"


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
