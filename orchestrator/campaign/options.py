"""The campaign's command-line options as objects: ``--grid``, ``--param`` and ``--seed-param`` texts."""

import math

from ..errors import InputError, Problem
from ..run.overrides import overrides_from, parse_value
from .definition import GridAxis


def parse_target(text, option):
    """``instance.param`` → ``(instance, param)``, or :class:`InputError` naming ``option``."""
    instance, dot, name = text.strip().partition(".")
    if not dot or not instance or not name.strip() or "=" in text:
        raise InputError([Problem(option, text, "expected INSTANCE.PARAM, e.g. noise.seed")])
    return instance, name.strip()


def parse_grid(texts):
    """``["instance.param=v1,v2,…", …]`` → list of :class:`GridAxis` (every problem in one InputError)."""
    axes, problems = [], []
    for text in texts:
        target, sep, values = text.partition("=")
        instance, dot, name = target.strip().partition(".")
        if not sep or not dot or not instance or not name.strip():
            problems.append(Problem("--grid", text, "expected INSTANCE.PARAM=V1,V2,…, e.g. lag.tau=0.05,0.1,0.2"))
            continue
        items = [item.strip() for item in values.split(",")]
        if not values.strip() or any(not item for item in items):
            problems.append(Problem("--grid", text, "malformed value list (empty value); give comma-separated "
                                                    "values, e.g. =0,0.2,0.4"))
            continue
        parsed = [parse_value(item) for item in items]
        if any(isinstance(v, float) and not math.isfinite(v) for v in parsed):
            problems.append(Problem("--grid", text, "values must be finite numbers"))
            continue
        duplicates = sorted({str(v) for v in parsed if parsed.count(v) > 1})
        if duplicates:
            problems.append(Problem("--grid", text, f"value {duplicates[0]} appears twice; give each value once"))
            continue
        axes.append(GridAxis(instance, name.strip(), parsed, items))
    if problems:
        raise InputError(problems)
    return axes


def parse_options(grid=(), params=(), seed_params=()):
    """Parse ``--grid``, ``--param`` and ``--seed-param`` texts; every problem in one :class:`InputError`.

    Returns
    -------
    tuple
        ``(grid axes, {(instance, name): value}, seed targets or None)``.
    """
    problems = []
    axes, fixed, targets = [], {}, []
    try:
        axes = parse_grid(list(grid))
    except InputError as error:
        problems += error.problems
    try:
        fixed = overrides_from(list(params))
    except InputError as error:
        problems += error.problems
    for text in seed_params:
        try:
            targets.append(parse_target(text, "--seed-param"))
        except InputError as error:
            problems += error.problems
    if problems:
        raise InputError(problems)
    return axes, fixed, (list(dict.fromkeys(targets)) if targets else None)
