"""Reading the build-time tables an FMU ships in its resources (JSON written by ``seavis_design.gain_tables``)."""

import json
import os
from typing import Any, Union

#: A path accepted by the table readers.
TablePath = Union[str, "os.PathLike[str]"]


def read_table(path: TablePath, table_format: str) -> dict[str, Any]:
    """A build-time table shipped in an FMU's resources (JSON dict), checked to be of ``table_format``."""
    with open(path, encoding="utf-8") as handle:
        table = json.load(handle)
    if table.get("format") != table_format:
        raise ValueError(f"{path}: not a {table_format} table")
    return table

