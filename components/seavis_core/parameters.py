"""Declaring model parameters once: value, SI unit and description together.

Each core's parameter dataclass uses :func:`param` for its fields; the FMU
slaves iterate :func:`parameter_specs` to declare every parameter with its unit
and description, so that nothing is listed twice.
"""

from dataclasses import field, fields
from typing import Any, Optional


def param(default: Any, unit: Optional[str], description: str) -> Any:
    """A dataclass field carrying its SI ``unit`` (None for a Boolean or String) and ``description``.

    Typed ``Any`` so that type checkers (and mypyc, which compiles the cores, see
    ``components/build_fmus.py``) take the field for its default value.
    """
    return field(default=default, metadata={"unit": unit, "description": description})


def parameter_specs(parameters_class):
    """Yield ``(name, default, unit, description)`` for every field of a parameter dataclass."""
    for f in fields(parameters_class):
        yield f.name, f.default, f.metadata.get("unit", "1"), f.metadata.get("description", f.name)
