"""Errors raised by the model cores."""


class ParameterError(ValueError):
    """A parameter value that the model cannot run with.

    Parameters
    ----------
    name : str
        The FMU parameter's name, so that the message tells users what to fix.
    message : str
        What is wrong with the value and what would be accepted.
    """

    def __init__(self, name, message):
        self.name = name
        super().__init__(f"parameter '{name}': {message}")


def require_positive(name, value):
    """Raise :class:`ParameterError` unless ``value`` is a finite number > 0."""
    if not (value > 0.0 and value < float("inf")):
        raise ParameterError(name, f"must be a finite number > 0, got {value!r}")
    return value


def require_non_negative(name, value):
    """Raise :class:`ParameterError` unless ``value`` is a finite number >= 0."""
    if not (value >= 0.0 and value < float("inf")):
        raise ParameterError(name, f"must be a finite number >= 0, got {value!r}")
    return value


def require_finite(name, value):
    """Raise :class:`ParameterError` unless ``value`` is a finite number."""
    if not (abs(value) < float("inf")):
        raise ParameterError(name, f"must be a finite number, got {value!r}")
    return value
