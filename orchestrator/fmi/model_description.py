"""An FMU's model description, read safely: the archive checked, its XML parsed without entities, FMI 2.0 only.

Every part of the master that opens an FMU (the SSP checks, the builder, a slave, the probe) reads its
``modelDescription.xml`` through :func:`load_model_description`.
"""

import tempfile
from pathlib import Path

from ..archive import DEFAULT_LIMITS, check_fmu_archive, file_identity, parse_xml, read_file_bounded, read_member
from ..errors import InputError, Problem

#: Model descriptions :func:`load_model_description` read from FMU files in this process: ``(identity, limits) ->``.
_READ = {}


def load_model_description(fmu, display=None, limits=DEFAULT_LIMITS):
    """The fmpy ``ModelDescription`` of an FMU file (or extracted FMU folder), read safely.

    The archive passes :func:`~orchestrator.archive.check_fmu_archive`; its
    ``modelDescription.xml`` is parsed with :func:`~orchestrator.archive.parse_xml` (no
    DOCTYPE, no entities) before fmpy reads and schema-validates it. An FMU
    file read once is not read again in the same process while its path, size
    and modification time stay the same (the description is shared: do not
    change it). Raises :class:`InputError`.
    """
    fmu = Path(fmu)
    key = None
    if fmu.is_file():
        key = (file_identity(fmu), limits)
        if key in _READ:
            return _READ[key]
    description = _read_model_description(fmu, display, limits)
    if key is not None:
        _READ[key] = description
    return description


def _read_model_description(fmu, display, limits):
    from fmpy import read_model_description

    shown = display if display is not None else str(fmu)
    if fmu.is_dir():
        data = read_file_bounded(fmu / "modelDescription.xml", f"{shown}/modelDescription.xml", limits)
        where = f"{shown}/modelDescription.xml"
    else:
        if not fmu.exists():
            raise InputError.single(shown, "file", "does not exist", "build the FMUs with `make fmus`")
        check_fmu_archive(fmu, shown, limits)
        data = read_member(fmu, "modelDescription.xml", shown, limits)
        where = f"{shown} (modelDescription.xml)"
    parse_xml(data, where, limits, "fmiModelDescription")
    with tempfile.TemporaryDirectory(prefix="orchestrator_md_") as folder:
        copy = Path(folder) / "modelDescription.xml"
        copy.write_bytes(data)
        try:
            description = read_model_description(str(copy), validate=True)
        except Exception as error:  # fmpy raises bare Exception / ValidationError with any text
            text = "; ".join(getattr(error, "problems", None) or [str(error)])
            raise InputError.single(where, "fmiModelDescription", f"is not a valid FMI model description: {text}",
                                    "rebuild the FMU")
    problems = []
    if description.fmiVersion != "2.0":
        problems.append(Problem(where, "fmiModelDescription", f"is FMI {description.fmiVersion}, not FMI 2.0",
                                "use FMI 2.0 co-simulation FMUs"))
    if description.coSimulation is None:
        problems.append(Problem(where, "fmiModelDescription", "has no CoSimulation element",
                                "use a co-simulation FMU"))
    if problems:
        raise InputError(problems)
    return description
