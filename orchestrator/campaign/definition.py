"""What a campaign computes: systems × grid × seeds with fixed overrides, checked against the FMUs.

Case ``i`` is the ``i``-th element of ``systems × grid × seeds`` in that
nesting order (seeds innermost); its id is ``i`` zero-padded (``0000``,
``0001`` …). :meth:`Campaign.definition` is the JSON-able description that
``campaign.json`` holds and :meth:`Campaign.digest` hashes (a resume must
match it).
"""

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from ..run.application import application_for
from ..errors import InputError, Problem
from ..fmi.values import EXPECTED, did_you_mean
from ..fmi.values import value_problem as fmi_value_problem
from ..model.system import System
from .seeds import SEED_PARAMETER, derive_seed, seed_derivation


@dataclass
class GridAxis:
    """One swept parameter: ``instance.name`` and its values, in the order given.

    ``texts`` are the values as typed: a String or Boolean parameter keeps
    them verbatim (:meth:`Campaign.check` puts them in ``values``).
    """

    instance: str
    name: str
    values: list
    texts: Optional[list] = None

    @property
    def label(self):
        """``instance.name``: the column of the campaign table."""
        return f"{self.instance}.{self.name}"


#: The most cases one campaign may hold (its table, cases.jsonl and the list of cases stay in memory).
MAX_CASES = 1_000_000


@dataclass
class CampaignSystem:
    """One system of the campaign: a label (the ``system`` column), where it came from, the system."""

    label: str
    system: System
    path: Optional[str] = None


@dataclass
class Case:
    """One co-simulation of the campaign.

    ``system`` indexes :attr:`Campaign.systems`; ``grid_values`` has one value
    per :class:`GridAxis`; ``seeds`` maps ``"instance.param"`` to its seed.
    """

    index: int
    case_id: str
    system: int
    grid_values: tuple
    seed_index: Optional[int]
    seeds: Dict[str, int]
    overrides: Dict[Tuple[str, str], object]

    def payload(self, stop_time):
        """What a worker needs to run this case (a few hundred bytes); ``stop_time`` in s."""
        return {"case_id": self.case_id, "system": self.system, "stop_time": stop_time,
                "overrides": [[instance, name, value] for (instance, name), value in self.overrides.items()]}


@dataclass
class Campaign:
    """Systems × grid × seeds, with fixed overrides; validate with :meth:`check`.

    Parameters
    ----------
    systems : list of CampaignSystem
    grid : list of GridAxis
    fixed : dict
        ``{(instance, name): value}`` applied to every case (``--param``).
    seeds : int or None
        Replicates per grid point; ``None``: the systems' own seeds, one run per grid point.
    base_seed : int
    seed_params : list of (instance, name), optional
        Parameters set from the derived seed; default: every parameter named
        ``seed`` of each system's components (per system).
    stop_time : float, optional
        Overrides each system's DefaultExperiment stop time [s].
    seed_namespace : str, optional
        Namespace of the derived seeds (:mod:`.seeds`); default: that of the
        first system's application, so all systems share one.
    """

    systems: List[CampaignSystem]
    grid: List[GridAxis] = field(default_factory=list)
    fixed: Dict[Tuple[str, str], object] = field(default_factory=dict)
    seeds: Optional[int] = None
    base_seed: int = 0
    seed_params: Optional[List[Tuple[str, str]]] = None
    stop_time: Optional[float] = None
    seed_namespace: Optional[str] = None

    def __post_init__(self):
        # Model descriptions and FMU hashes are read once per campaign object.
        self._variables = {}
        self._digests = FileDigests()

    # -- what each system offers ------------------------------------------------
    def variables(self, system_index):
        """``{instance: {name: fmpy variable}}`` of one system (model descriptions, read once)."""
        if system_index not in self._variables:
            from fmpy import read_model_description

            from ..fmi.model_description import as_exchanged_types

            system = self.systems[system_index].system
            found = {}
            for component in system.components:
                description = as_exchanged_types(read_model_description(str(component.fmu)))
                found[component.name] = {v.name: v for v in description.modelVariables}
            self._variables[system_index] = found
        return self._variables[system_index]

    def application_name(self, system_index):
        """Name of the application of one system (``run.json``'s ``application``)."""
        return application_for(self.systems[system_index].system).name

    def namespace(self):
        """The seed namespace in use (see ``seed_namespace``)."""
        if self.seed_namespace is not None:
            return self.seed_namespace
        return application_for(self.systems[0].system).campaign_seed_namespace()

    def seed_targets(self, system_index):
        """The ``(instance, name)`` pairs replicate seeds are written to, for one system."""
        if self.seeds is None:
            return []
        if self.seed_params is not None:
            return list(self.seed_params)
        return [(instance, SEED_PARAMETER) for instance, names in self.variables(system_index).items()
                if SEED_PARAMETER in names and names[SEED_PARAMETER].causality == "parameter"]

    def stop_time_of(self, system_index):
        """Stop time [s] of one system's cases."""
        system = self.systems[system_index].system
        return float(system.stop_time if self.stop_time is None else self.stop_time)

    # -- checks -----------------------------------------------------------------
    def check(self):
        """Raise :class:`InputError` listing every problem (unknown targets, bad values, conflicts)."""
        if not self.systems:
            raise InputError([Problem("SYSTEM", "-", "give at least one system")])
        problems = self._option_problems()
        for axis in self.grid:  # a String parameter's values stay as typed; the others must be numbers
            variable = self.variables(0).get(axis.instance, {}).get(axis.name)
            if variable is not None and variable.type in ("String", "Boolean") and axis.texts is not None:
                axis.values = list(axis.texts)
        for index in range(len(self.systems)):
            problems += self._system_problems(index)
        if problems:
            raise InputError(unique_problems(problems))
        return self

    def _option_problems(self):
        """Problems of the options themselves, before any system is looked at."""
        problems = []
        if self.seeds is not None and self.seeds < 1:
            problems.append(Problem("--seeds", str(self.seeds), "must be at least 1"))
        if self.stop_time is not None and not (self.stop_time > 0 and math.isfinite(self.stop_time)):
            problems.append(Problem("--stop-time", str(self.stop_time), "must be a positive number of seconds"))
        if self.seed_params is not None and self.seeds is None:
            problems.append(Problem("--seed-param", ", ".join(f"{i}.{n}" for i, n in self.seed_params),
                                    "only used with --seeds N; add --seeds"))
        count = self.case_count()
        if count > MAX_CASES:
            problems.append(Problem("--grid, --seeds", f"{count} cases", f"more than the {MAX_CASES} one campaign "
                                    "may hold", "split it into several campaigns"))
        labels = [axis.label for axis in self.grid]
        for label in sorted({x for x in labels if labels.count(x) > 1}):
            problems.append(Problem("--grid", label, "given twice; give each parameter one value list"))
        for axis in self.grid:
            if (axis.instance, axis.name) in self.fixed:
                problems.append(Problem("--grid", axis.label, "also given with --param; use one or the other"))
        return problems

    def _system_problems(self, index):
        """Problems of the targets and seeds against one system's FMUs."""
        entry = self.systems[index]
        where = f"system '{entry.label}'"
        targets = [("--param", (i, n), [v]) for (i, n), v in self.fixed.items()]
        targets += [("--grid", (axis.instance, axis.name), axis.values) for axis in self.grid]
        if self.seed_params is not None:
            targets += [("--seed-param", target, [0]) for target in self.seed_params]
        problems = []
        for option, (instance, name), values in targets:
            problems += target_problems(self.variables(index), option, instance, name, values, where,
                                        entry.system.components)
        seeds = self.seed_targets(index)
        if self.seeds is not None and not seeds:
            problems.append(Problem("--seeds", str(self.seeds),
                                    f"{where} has no parameter named '{SEED_PARAMETER}'; name the parameters "
                                    f"to vary with --seed-param INSTANCE.PARAM"))
        swept = {(axis.instance, axis.name) for axis in self.grid} | set(self.fixed)
        for target in seeds:
            if target in swept and self.seed_params is None:
                problems.append(Problem("--grid/--param", f"{target[0]}.{target[1]}",
                                        "is a seed parameter set per replicate by --seeds; drop it, or give "
                                        "--seed-param for the other seed parameters"))
            elif target in swept:
                problems.append(Problem("--seed-param", f"{target[0]}.{target[1]}",
                                        "is also given with --grid/--param; use one or the other"))
        return problems

    # -- cases --------------------------------------------------------------------
    def case_count(self):
        """How many cases the campaign has (systems × grid points × seeds), without making them."""
        count = len(self.systems) * (1 if self.seeds is None else max(self.seeds, 0))
        for axis in self.grid:
            count *= len(axis.values)
        return count

    def cases(self):
        """Every case, in case-index order (systems × grid × seeds)."""
        combos = list(itertools.product(*[axis.values for axis in self.grid]))
        replicates = [None] if self.seeds is None else list(range(self.seeds))
        total = len(self.systems) * len(combos) * len(replicates)
        width = max(4, len(str(total - 1)))
        namespace = self.namespace() if self.seeds is not None else None
        cases = []
        index = 0
        for system_index in range(len(self.systems)):
            seed_targets = self.seed_targets(system_index)
            for values in combos:
                for k in replicates:
                    overrides = dict(self.fixed)
                    for axis, value in zip(self.grid, values):
                        overrides[(axis.instance, axis.name)] = value
                    seeds = {}
                    if k is not None:
                        for instance, name in seed_targets:
                            seed = derive_seed(namespace, self.base_seed, k, f"{instance}.{name}")
                            seeds[f"{instance}.{name}"] = seed
                            overrides[(instance, name)] = seed
                    cases.append(Case(index, f"{index:0{width}d}", system_index, tuple(values), k, seeds,
                                      overrides))
                    index += 1
        return cases

    # -- identity -------------------------------------------------------------------
    def definition(self):
        """A JSON-able description of what the campaign computes (for campaign.json and resume)."""
        return {
            "systems": [{"label": s.label, "name": s.system.name, "path": s.path,
                         "digest": system_digest(s.system, self._digests), "stop_time": self.stop_time_of(i),
                         "seed_params": [f"{a}.{b}" for a, b in self.seed_targets(i)]}
                        for i, s in enumerate(self.systems)],
            "grid": [{"param": axis.label, "values": list(axis.values)} for axis in self.grid],
            "fixed": {f"{i}.{n}": v for (i, n), v in self.fixed.items()},
            "seeds": self.seeds,
            "base_seed": self.base_seed,
            "seed_derivation": seed_derivation(self.namespace()),
            "stop_time": self.stop_time,
        }

    def digest(self):
        """SHA-256 of :meth:`definition` without the systems' paths (they change the rerun commands only)."""
        definition = self.definition()
        for system in definition["systems"]:
            system.pop("path")
        text = json.dumps(definition, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()


def unique_problems(problems):
    """``problems`` without repeats (same text), in order."""
    seen, result = set(), []
    for problem in problems:
        if str(problem) not in seen:
            seen.add(str(problem))
            result.append(problem)
    return result


def target_problems(variables, option, instance, name, values, where, components):
    """Why ``instance.name`` (given with ``option``) cannot take ``values`` in one system; [] when it can.

    ``variables`` is :meth:`Campaign.variables` of the system, ``where`` names
    it in the messages. A name that is not a parameter is one line in the
    words ``run --param`` uses (:mod:`orchestrator.run.execution`): what is
    wrong, the closest names, then what there is.
    """
    shown = f"{instance}.{name}"
    if instance not in variables:
        return [Problem(option, shown, f"{where} has no instance '{instance}'{did_you_mean(instance, variables)}",
                        f"instances: {', '.join(c.name for c in components)}")]
    parameters = sorted(n for n, v in variables[instance].items() if v.causality == "parameter")
    variable = variables[instance].get(name)
    if variable is None or variable.causality != "parameter":
        wrong = (f"instance '{instance}' has no parameter '{name}'" if variable is None else
                 f"'{name}' is {article(variable.causality)} {variable.causality} of '{instance}', not a parameter")
        return [Problem(option, shown, f"{where}: {wrong}{did_you_mean(name, parameters, containing=True)}",
                        parameter_list(parameters, next(c for c in components if c.name == instance)))]
    problems = []
    for value in values:
        why = value_problem(variable, value)
        if why:
            problems.append(Problem(option, shown, f"value {value!r}: {why}"))
    return problems


def article(word):
    """``"an"`` before ``word`` if it starts with a vowel (an output, an input), else ``"a"``."""
    return "an" if word[:1].lower() in "aeiou" else "a"


#: Up to this many parameters are listed in a message; beyond, it says how to list them.
LISTED_PARAMETERS = 15


def parameter_list(parameters, component):
    """What a message about a name that is not a parameter of ``component`` ends with: its parameters,
    or, when there are more than :data:`LISTED_PARAMETERS`, how to list them."""
    if len(parameters) <= LISTED_PARAMETERS:
        return f"its parameters: {', '.join(parameters) or 'none'}"
    fmu = component.source or Path(component.fmu).name
    return f"`python -m orchestrator describe` on {fmu} lists its {len(parameters)} parameters"


def value_problem(variable, value):
    """Why ``value`` does not fit the FMI type of ``variable`` (an fmpy variable), or None
    (the rules of :mod:`orchestrator.fmi.values`, which ``run --param`` and the SSV check share)."""
    if not fmi_value_problem(variable.type, value):
        return None
    return f"expected {EXPECTED.get(variable.type, 'a value of its type')}"


class FileDigests:
    """SHA-256 of files, each computed once per (path, size, modification time)."""

    def __init__(self):
        self._known = {}

    def __call__(self, path):
        path = Path(path)
        stat = path.stat()
        key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
        if key not in self._known:
            self._known[key] = hashlib.sha256(path.read_bytes()).hexdigest()
        return self._known[key]


def system_digest(system, file_digest=None):
    """SHA-256 over what a system computes: FMU bytes, bindings, connections, steps, experiment.

    Parameters
    ----------
    system : System
    file_digest : callable, optional
        ``path -> hex digest`` (e.g. a :class:`FileDigests`); default: a fresh one.
    """
    file_digest = file_digest or FileDigests()
    digest = hashlib.sha256()
    for component in system.components:
        digest.update(json.dumps([component.name, file_digest(component.fmu), component.step_size,
                                  sorted(component.parameters.items())], default=str).encode())
    digest.update(json.dumps([[c.source, c.target] for c in system.connections]).encode())
    digest.update(json.dumps([system.base_step, system.start_time, system.stop_time]).encode())
    if system.step_order:  # a sequential exchange computes something else (a Jacobi system's digest is as before)
        digest.update(json.dumps(["step_order", list(system.step_order)]).encode())
    return digest.hexdigest()


def label_systems(systems, paths=None):
    """Wrap systems as :class:`CampaignSystem`, labelled by name (made unique by path stem or number)."""
    paths = paths or [None] * len(systems)
    names = [s.name for s in systems]
    entries = []
    for i, (system, path) in enumerate(zip(systems, paths)):
        label = system.name
        if names.count(label) > 1:
            stem = Path(path).stem if path else ""
            label = stem if stem and [Path(p).stem if p else "" for p in paths].count(stem) == 1 else f"{label}#{i + 1}"
        entries.append(CampaignSystem(label, system, str(path) if path else None))
    return entries


def default_out_dir(campaign):
    """``reports/<system labels>_sweep`` (made one safe path component): where a campaign goes without ``--out``."""
    from ..results.folder import safe_name

    names = "_".join(dict.fromkeys(entry.label for entry in campaign.systems))
    return Path("reports") / safe_name(f"{names}_sweep")  # the labels come from files: one safe component
