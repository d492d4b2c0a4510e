"""This master's SSD annotation of a sequential (Gauss-Seidel) order of exchange, read as untrusted input.

SSP 1.0 and the OSP annotations say nothing about the order in which a master
exchanges values: libcosim and our master both run a Jacobi scheme (every input
of base tick ``k`` is an output as it was at ``t_k``; docs/MASTER.md, "Order of
exchange"). A system whose reference was simulated sequentially declares it in
an annotation of this master's own type in ``ssd:DefaultExperiment``, beside
the OSP one, listing every component once in the order to step them::

    <ssd:DefaultExperiment startTime="0.0" stopTime="25.0">
      <ssd:Annotations>
        <ssc:Annotation type="com.opensimulationplatform"> ... </ssc:Annotation>
        <ssc:Annotation type="org.fmi-ssp-orchestrator.exchange">
          <orx:SequentialExchange>
            <orx:Step component="source"/>
            <orx:Step component="filter"/>
            ...
          </orx:SequentialExchange>
        </ssc:Annotation>
      </ssd:Annotations>
    </ssd:DefaultExperiment>

(``orx`` is the namespace :data:`EXCHANGE_NS`, declared on the root element
like the others.) Other masters ignore an annotation type they do not know, as
SSP intends, and run such a file Jacobi (docs/INTEROP.md).

The reader takes the element apart (:func:`read_step_order`: the XML's
shape); :func:`step_order_problems` checks the order against the system's
components (every name a component, each exactly once, all of them), for a
system read from a file and one built in Python alike.
"""

from typing import List, Optional, Tuple

from ..errors import Problem

#: The ``ssc:Annotation`` type: a reverse domain name of this master, not of an application.
EXCHANGE_ANNOTATION = "org.fmi-ssp-orchestrator.exchange"
#: The namespace of the annotation's elements, and the prefix the writer declares for it.
EXCHANGE_NS = "urn:fmi-ssp-orchestrator:exchange"
EXCHANGE_PREFIX = "orx"
SEQUENTIAL_TAG = f"{{{EXCHANGE_NS}}}SequentialExchange"
STEP_TAG = f"{{{EXCHANGE_NS}}}Step"
#: How problems name the element (the SSD's own prefix for the namespace may differ).
SEQUENTIAL_NAME = f"{EXCHANGE_PREFIX}:SequentialExchange"
STEP_NAME = f"{EXCHANGE_PREFIX}:Step"
EXAMPLE = f'<{SEQUENTIAL_NAME}><{STEP_NAME} component="NAME"/>...</{SEQUENTIAL_NAME}>'


def _children(element):
    return [child for child in element if isinstance(child.tag, str)]


def _shown(tag):
    """``orx:Name`` for a tag in :data:`EXCHANGE_NS`, else the tag as lxml gives it."""
    prefix = f"{{{EXCHANGE_NS}}}"
    return f"{EXCHANGE_PREFIX}:{tag[len(prefix):]}" if tag.startswith(prefix) else tag


def read_step_order(annotations, at, problem) -> Tuple[Tuple[str, ...], Optional[int]]:
    """The step order the annotations of type :data:`EXCHANGE_ANNOTATION` of ``ssd:DefaultExperiment`` declare.

    Parameters
    ----------
    annotations : list of lxml elements
        The ``ssc:Annotation`` elements of that type (none: Jacobi).
    at : callable
        ``at(element, text)``: ``text`` with the element's line.
    problem : callable
        ``problem(element_text, message, hint)`` records a problem.

    Returns
    -------
    tuple of str, int or None
        The component names in order (``()`` when none is declared or the
        element is malformed, which is reported), and the line of
        ``orx:SequentialExchange``.
    """
    if not annotations:
        return (), None
    shown = f'ssc:Annotation type="{EXCHANGE_ANNOTATION}"'
    if len(annotations) > 1:
        problem(at(annotations[1], shown), "is given twice in ssd:DefaultExperiment", "give one")
        return (), None
    children = _children(annotations[0])  # the schema allows one element in an annotation
    if not children:
        problem(at(annotations[0], shown), "declares no order of exchange", f"put {EXAMPLE} in it")
        return (), None
    sequential = children[0]
    if sequential.tag != SEQUENTIAL_TAG:
        problem(at(sequential, _shown(sequential.tag)), f"is not an element of the {EXCHANGE_ANNOTATION} annotation",
                f"use {EXAMPLE}")
        return (), None
    order, ok = [], True
    for child in _children(sequential):
        if child.tag != STEP_TAG:
            problem(at(child, _shown(child.tag)), f"is not an element of {SEQUENTIAL_NAME}",
                    f'list the components as <{STEP_NAME} component="NAME"/>')
            ok = False
        elif child.get("component") is None:
            problem(at(child, STEP_NAME), "has no component attribute", f'name the component: <{STEP_NAME} '
                    'component="NAME"/>')
            ok = False
        else:
            order.append(child.get("component"))
    if ok and not order:
        problem(at(sequential, SEQUENTIAL_NAME), "lists no component",
                f'list every component once, in the order to step them: <{STEP_NAME} component="NAME"/>')
        ok = False
    return (tuple(order) if ok else ()), sequential.sourceline


def step_order_problems(system, file, element) -> List[Problem]:
    """At most one problem with ``system.step_order``: names that are no component, a name given twice, or
    components it leaves out (in that order of precedence); ``[]`` for a good order or none."""
    order = list(system.step_order)
    if not order:
        return []
    names = [component.name for component in system.components]
    listing = f"list each of {', '.join(names)} once, in the order to step them"
    unknown = [name for name in order if name not in names]
    if unknown:
        what = ", ".join(repr(name) for name in unknown)
        return [Problem(file, element, f"lists {what}, which {'is' if len(unknown) == 1 else 'are'} not "
                        f"{'a component' if len(unknown) == 1 else 'components'} of system '{system.name}'",
                        listing)]
    twice = sorted({name for name in order if order.count(name) > 1}, key=order.index)
    if twice:
        return [Problem(file, element, f"lists {', '.join(repr(name) for name in twice)} more than once", listing)]
    missing = [name for name in names if name not in order]
    if missing:
        return [Problem(file, element, f"leaves out {', '.join(repr(name) for name in missing)}", listing)]
    return []
