"""One case of a campaign alone: the exact ``python -m orchestrator run …`` command that repeats it."""

import shlex


def is_missing(value):
    """Whether a table value is absent: None, NaN or pandas' NA."""
    import pandas as pd

    return value is None or bool(pd.isna(value))


def plain(value):
    """numpy scalars → Python scalars (anything else unchanged)."""
    return value.item() if hasattr(value, "item") else value


def format_value(value):
    """A value as ``python -m orchestrator run --param`` reads it back exactly."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(int(value)) if value.is_integer() and abs(value) < 2 ** 53 else repr(value)
    return str(value)


def rerun_command(info, row, out=None):
    """The command that repeats one case alone, or None for a system built in Python (no path).

    Parameters
    ----------
    info : dict
        ``campaign.json``.
    row : dict or pandas.Series
        One row of the campaign table.
    out : str, optional
        Results folder of the rerun (default ``reports/<system>_case_<case id>``).
    """
    systems = {s["label"]: s for s in info["systems"]}
    system = systems[row["system"]]
    if not system.get("path"):
        return None
    parts = ["python", "-m", "orchestrator", "run", system["path"]]
    params = dict(info.get("fixed", {}))
    for axis in info.get("grid", []):
        params[axis["param"]] = row[axis["param"]]
    for target in system.get("seed_params", []):
        value = row.get(target) if hasattr(row, "get") else row[target]
        if not is_missing(value):
            params[target] = int(value)
    for target, value in params.items():
        parts += ["--param", f"{target}={format_value(plain(value))}"]
    if info.get("stop_time") is not None:
        parts += ["--stop-time", format_value(float(info["stop_time"]))]
    parts += ["--out", out or f"reports/{system['name']}_case_{row['case_id']}"]
    return " ".join(shlex.quote(p) for p in parts)
