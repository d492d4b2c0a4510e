"""The FMI 2.0 value rules, once: what a value given for a variable of each FMI type means.

Every place that reads a value from a user (``run --param``, a campaign's
``--grid``/``--param``, a Python override), from an SSV or from an SSD asks
here, so the same value gets the same answer everywhere
(``tests/test_fmi_values.py``):

* :func:`coerce` turns a value into what the FMU is given (``float``,
  ``int``, ``bool`` or ``str``) or raises :class:`ValueError` saying why not;
  :func:`value_problem` is the same rule as text (``""`` when the value fits).
* A text is read as the command line reads it (:func:`read_text`): a number if it
  reads as one (``"1"`` and ``"1.0"`` are the number 1), else the text itself.
* ``Real``: a finite number (not ``True``/``False``).
* ``Integer`` and ``Enumeration``: a whole number in the range of
  ``fmi2Integer`` (a 32-bit C ``int``; a larger one would be cut to its low
  32 bits without a word).
* ``Boolean``: ``True``/``False``, the numbers 0 and 1, or the words ``true`` and
  ``false`` (any case).
* ``String``: any text (a number is given as its text).

It also holds :func:`exchange_kind` (which FMI call family exchanges a variable
of a type between FMUs), :func:`variable_unit` and :func:`did_you_mean`, the
"did you mean" of every message that names an unknown name.
"""

import difflib
import math

#: fmi2Integer is a 32-bit C int.
FMI2_INTEGER_MIN, FMI2_INTEGER_MAX = -2 ** 31, 2 ** 31 - 1

#: The types whose values the master exchanges through connections and records, in the order a slave's
#: buffers hold them (Real first, then Integer, then Boolean; an Enumeration is exchanged as an Integer).
EXCHANGED_KINDS = ("Real", "Integer", "Boolean")

#: What a value of each type must be, for messages that say what was expected.
EXPECTED = {"Real": "a number", "Integer": f"a whole number from {FMI2_INTEGER_MIN} to {FMI2_INTEGER_MAX}",
            "Enumeration": f"a whole number from {FMI2_INTEGER_MIN} to {FMI2_INTEGER_MAX}",
            "Boolean": "true or false (or 1 or 0)", "String": "a text"}

_BOOLEAN_WORDS = {"true": True, "false": False}


def read_text(text):
    """A value as typed on a command line: a float if it reads as a number, else the text unchanged.

    Examples
    --------
    >>> read_text("1"), read_text("0.5"), read_text("true")
    (1.0, 0.5, 'true')
    """
    try:
        return float(text)
    except ValueError:
        return text


def coerce(fmi_type, value):
    """``value`` as given to an FMU variable of ``fmi_type``; :class:`ValueError` (the reason) if it does not fit.

    Parameters
    ----------
    fmi_type : str
        ``"Real"``, ``"Integer"``, ``"Enumeration"``, ``"Boolean"`` or ``"String"``.
    value : bool, int, float or str

    Returns
    -------
    float, int, bool or str

    Raises
    ------
    ValueError
        Its text reads after the value's ``repr``: ``"is not a whole number"``.
    """
    if fmi_type == "String":
        if isinstance(value, bool):
            raise ValueError("is not a text")
        return value if isinstance(value, str) else repr(value) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        word = value.strip().lower()
        if fmi_type == "Boolean" and word in _BOOLEAN_WORDS:
            return _BOOLEAN_WORDS[word]
        value = read_text(value)
        if isinstance(value, str):
            raise ValueError("is not true or false" if fmi_type == "Boolean"
                             else f"is not {with_article(fmi_type)} value")
    if fmi_type == "Boolean":
        if isinstance(value, bool):
            return value
        if isinstance(value, (int, float)) and value in (0, 1):
            return bool(value)
        raise ValueError("is not true or false")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"is not {with_article(fmi_type)} value")
    if fmi_type == "Real":
        try:
            number = float(value)
        except OverflowError:  # an int beyond the largest double
            raise ValueError("is not a finite number") from None
        if not math.isfinite(number):
            raise ValueError("is not a finite number")
        return number
    if fmi_type in ("Integer", "Enumeration"):
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError("is not a finite number")
        if value != int(value):
            raise ValueError("is not a whole number")
        if not FMI2_INTEGER_MIN <= value <= FMI2_INTEGER_MAX:
            raise ValueError(f"is outside the range of an fmi2Integer ({FMI2_INTEGER_MIN} to {FMI2_INTEGER_MAX})")
        return int(value)
    raise ValueError(f"cannot be given: the FMI type {fmi_type!r} is not supported")


def with_article(fmi_type):
    """``"a Real"``, ``"an Integer"``, ``"an output"``: a name as a message reads it."""
    return f"{'an' if fmi_type[:1].upper() in 'AEIOU' else 'a'} {fmi_type}"


def value_problem(fmi_type, value):
    """Why ``value`` cannot be given to a variable of ``fmi_type`` (``"is not a whole number"``), or ``""``."""
    try:
        coerce(fmi_type, value)
    except ValueError as error:
        return str(error)
    return ""


def exchange_kind(fmi_type):
    """The kind of :data:`EXCHANGED_KINDS` a connection of ``fmi_type`` exchanges, or None (a String)."""
    if fmi_type == "Enumeration":
        return "Integer"
    return fmi_type if fmi_type in EXCHANGED_KINDS else None


def variable_unit(variable):
    """An FMU variable's unit: its own, else its declared type's, else ``""``."""
    unit = getattr(variable, "unit", None)
    declared = getattr(variable, "declaredType", None)
    return unit or (getattr(declared, "unit", None) if declared is not None else None) or ""


def did_you_mean(name, candidates, containing=False):
    """``" (did you mean 'x'?)"`` for the closest of ``candidates`` to ``name``, or ``""``.

    Parameters
    ----------
    name : str
        What was typed.
    candidates : iterable of str
        The names it may have meant.
    containing : bool
        Prefer candidates that contain ``name`` (case-insensitive, 3 characters
        or more): a parameter given by the end of its name (``sigma`` for
        ``disturbance_sigma``) is too short for a close match.
    """
    candidates = list(candidates)
    close = [c for c in candidates if len(name) > 2 and name.lower() in c.lower()][:3] if containing else []
    close = close or difflib.get_close_matches(name, candidates, n=3, cutoff=0.6)
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
