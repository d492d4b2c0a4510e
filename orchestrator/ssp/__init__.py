"""The SSP layer of the master: read, check and write SSP 1.0 systems.

* :func:`read_system` -- an ``.ssp`` archive, an unpacked folder or an ``.ssd``
  file to a :class:`~orchestrator.model.system.System` (hardened against hostile
  files; every problem in one :class:`~orchestrator.errors.InputError`).
* :func:`validate_system` / :func:`check_system` -- semantic checks (FMUs,
  connections, step sizes, algebraic loops).
* :func:`write_ssd`, :func:`write_ssv`, :func:`write_sources`,
  :func:`write_ssp` -- a system to SSP files, deterministically.

The zip and XML limits shared with the FMUs are in :mod:`orchestrator.archive`, and reading an FMU's model
description in :mod:`orchestrator.fmi.model_description`.
"""

from .reader import read_system
from .validate import SourceInfo, UnitDefinition, algebraic_loops, check_system, source_info, validate_system
from .writer import (ssd_bytes, ssp_bytes, ssv_bytes, unit_definitions_from_fmus, write_sources, write_ssd,
                     write_ssp, write_ssv)

__all__ = [
    "SourceInfo", "UnitDefinition", "algebraic_loops", "check_system", "read_system", "source_info", "ssd_bytes",
    "ssp_bytes", "ssv_bytes", "unit_definitions_from_fmus", "validate_system", "write_sources", "write_ssd",
    "write_ssp", "write_ssv",
]
