"""Parameter overrides as typed on a command line: ``INSTANCE.NAME=VALUE`` → ``{(instance, name): value}``."""

from ..errors import InputError
from .execution import parse_override
from ..fmi.values import read_text


def parse_value(text):
    """A command-line parameter value: a float if it reads as a number, else the text unchanged.

    Parameters
    ----------
    text : str

    Returns
    -------
    float or str
    """
    return read_text(text)  # the one rule (orchestrator/fmi/values.py)


def overrides_from(params):
    """Parse ``["instance.name=value", ...]`` into ``{(instance, name): value}``.

    Parameters
    ----------
    params : iterable of str

    Returns
    -------
    dict
        Values as :func:`parse_value` reads them.

    Raises
    ------
    InputError
        Listing every malformed text (option ``--param``).
    """
    overrides = {}
    problems = []
    for text in params:
        try:
            instance, name, value = parse_override(text)
        except InputError as error:
            problems.extend(error.problems)
            continue
        overrides[(instance, name)] = parse_value(value)
    if problems:
        raise InputError(problems)
    return overrides
