"""Which instance and connector names a system may use, and why.

Names end up in ``results.csv`` (column ``instance.connector``), in
``--param instance.name=value``, in ``run.json`` and in HTML reports. The
files are written correctly whatever a name holds (UTF-8, CSV quoting,
escaped HTML), so only what cannot be told apart again is refused:

* an **instance name** is letters (any script), digits, ``_`` and ``-``:
  no ``.`` (it separates the instance from the connector in a column name
  and in ``--param``), no ``=``, no spaces, nothing else;
* a **connector name** may hold any printable character (FMI's structured
  names such as ``der(x)`` or ``a.b[1]``, commas, quotes, ``<``), but no
  control character such as a line break, and no leading or trailing space.
"""

import re

_INSTANCE = re.compile(r"[\w-]+\Z")
INSTANCE_RULE = "instance names are letters, digits, '_' and '-' (a '.' would split result columns and --param)"
CONNECTOR_RULE = "connector names hold no control characters (e.g. line breaks) and no leading or trailing space"


def instance_name_problem(name):
    """Why ``name`` cannot name an instance (text), or ``""``."""
    if not isinstance(name, str) or not name:
        return "has no name"
    if not _INSTANCE.match(name):
        return f"the name {name!r} is not allowed: {INSTANCE_RULE}"
    return ""


def connector_name_problem(name):
    """Why ``name`` cannot name a connector (text), or ``""``."""
    if not isinstance(name, str) or not name:
        return "has no name"
    if not name.isprintable() or name != name.strip():
        return f"the name {name!r} is not allowed: {CONNECTOR_RULE}"
    return ""
