"""Algebraic loops of a system: cycles that a fixed-step co-simulation master cannot solve.

Our master is a fixed-step co-simulation master: at each communication point
it reads the outputs every slave computed in its last ``doStep`` and sets them
as inputs; it never iterates within a communication point. A cycle of
connections is therefore only an algebraic loop if *every* component on it
passes an input straight through to an output within the same instant. We
take that from the FMI 2.0 ``ModelStructure``: an output has direct
feedthrough from an input only if its ``<Unknown>`` element *explicitly* lists
that input in ``dependencies``. Every ``dependenciesKind`` counts (``dependent``,
``constant``, ``fixed``, ``tunable``, ``discrete`` all describe *how* the
output depends on the input at the same instant, not whether it does). An
``<Unknown>`` without a ``dependencies`` attribute formally means "may depend
on everything"; pythonfmu writes every output that way, even though its
slaves compute outputs only in ``doStep``. Treating that as feedthrough would
make every feedback loop through slaves that step (plant -> sensor ->
regulator -> plant) "algebraic", so we treat a missing ``dependencies`` as *no declared*
feedthrough. An algebraic loop is then a cycle in the graph whose edges are
the connections (output -> input) and the declared feedthroughs (input ->
output) -- one problem per strongly connected component, naming one cycle.
"""

from typing import Dict, List


def feedthrough(description) -> Dict[str, set]:
    """Output name -> the input names it *explicitly* declares a direct dependency on.

    See the module docstring: a missing ``dependencies`` attribute declares none.
    """
    result = {}
    for unknown in description.outputs:
        if unknown.dependencies is None:
            continue
        inputs = {variable.name for variable in unknown.dependencies if variable.causality == "input"}
        if inputs:
            result[unknown.variable.name] = inputs
    return result


def _strongly_connected(nodes, edges):
    """Tarjan's algorithm, iterative; the components with a cycle."""
    index = {}
    low = {}
    on_stack = set()
    stack = []
    result = []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(edges.get(root, ())))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(edges.get(child, ()))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                members = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    members.append(member)
                    if member == node:
                        break
                if len(members) > 1 or node in edges.get(node, ()):
                    result.append(members)
    return result


def _one_cycle(members, edges):
    """One cycle through the strongly connected ``members``, as a list of nodes."""
    inside = set(members)
    start = min(members)
    previous = {start: None}
    queue = [start]
    while queue:
        node = queue.pop(0)
        for child in sorted(edges.get(node, ())):
            if child not in inside:
                continue
            if child == start:
                path = [node]
                while previous[path[-1]] is not None:
                    path.append(previous[path[-1]])
                return list(reversed(path)) + [start]
            if child not in previous:
                previous[child] = node
                queue.append(child)
    return sorted(members)


def algebraic_loops(system, descriptions) -> List[List[str]]:
    """The algebraic loops of ``system`` as cycles of ``instance.connector`` (see the module docstring)."""
    edges = {}
    for connection in system.connections:
        edges.setdefault(connection.source, set()).add(connection.target)
    for name, description in descriptions.items():
        for output, inputs in feedthrough(description).items():
            for input_name in inputs:
                edges.setdefault(f"{name}.{input_name}", set()).add(f"{name}.{output}")
    nodes = sorted(set(edges) | {target for targets in edges.values() for target in targets})
    return [_one_cycle(members, edges) for members in _strongly_connected(nodes, edges)]
