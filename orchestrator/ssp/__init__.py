"""The SSP layer of the master: read, check and write SSP 1.0 systems.

* :func:`read_system` -- an ``.ssp`` archive, an unpacked folder or an ``.ssd``
  file to a :class:`~orchestrator.system.System` (hardened against hostile
  files; every problem in one :class:`~orchestrator.errors.InputError`).
* :func:`validate_system` / :func:`check_system` -- semantic checks (FMUs,
  connections, step sizes, algebraic loops).
* :func:`write_ssd`, :func:`write_ssv`, :func:`write_sources`,
  :func:`write_ssp` -- a system to SSP files, deterministically.
* :func:`check_fmu_archive`, :func:`extract_archive` -- the zip checks, for the
  master to apply to FMUs before fmpy opens them.
"""

from .archive import DEFAULT_LIMITS, Limits, check_fmu_archive, extract_archive, inspect_archive, parse_xml
from .reader import read_system
from .validate import (SourceInfo, UnitDefinition, algebraic_loops, check_system, load_model_description,
                       source_info, validate_system)
from .writer import (ssd_bytes, ssp_bytes, ssv_bytes, unit_definitions_from_fmus, write_sources, write_ssd,
                     write_ssp, write_ssv)

__all__ = [
    "DEFAULT_LIMITS", "Limits", "SourceInfo", "UnitDefinition", "algebraic_loops", "check_fmu_archive",
    "check_system", "extract_archive", "inspect_archive", "load_model_description", "parse_xml", "read_system",
    "source_info", "ssd_bytes", "ssp_bytes", "ssv_bytes", "unit_definitions_from_fmus", "validate_system",
    "write_sources", "write_ssd", "write_ssp", "write_ssv",
]
