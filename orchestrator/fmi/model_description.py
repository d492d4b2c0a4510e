"""An FMU's model description, read safely: the archive checked, its XML parsed without entities, FMI 2.0 or 3.0.

Every part of the master that opens an FMU (the SSP checks, the builder, a slave, the probe) reads its
``modelDescription.xml`` through :func:`load_model_description`.

An FMI 3.0 description comes back with its variables typed as the master exchanges them
(:func:`as_exchanged_types`): everything downstream (the SSP checks, the exchange plan, the value rules
of :mod:`orchestrator.fmi.values`) then treats an FMI 3.0 ``Float64`` as an FMI 2.0 ``Real``, which is
also the SSP 1.0 connector type of both.
"""

import tempfile
from pathlib import Path

from ..archive import DEFAULT_LIMITS, check_fmu_archive, file_identity, parse_xml, read_file_bounded, read_member
from ..errors import InputError, Problem

#: The FMI 3.0 types that hold the values of an FMI 2.0 type (and SSP 1.0 connector type), as that type.
#: Boolean and String keep their names. An FMI 3.0 Enumeration is an Int64, which the master does not
#: exchange: it is renamed so that it is refused by that name, not taken for an FMI 2.0 Enumeration.
FMI3_AS_FMI2_TYPES = {"Float64": "Real", "Int32": "Integer", "Enumeration": "Enumeration (Int64)"}
#: The FMI 3.0 type of each renamed type, to show an FMU's variables as it declares them.
FMI3_TYPE_NAMES = {fmi2: fmi3 for fmi3, fmi2 in FMI3_AS_FMI2_TYPES.items()}


def is_fmi3(description):
    """Whether the fmpy ``ModelDescription`` ``description`` is FMI 3.0's."""
    return str(description.fmiVersion).startswith("3.")


def as_exchanged_types(description):
    """``description``, its FMI 3.0 variables typed as the FMI 2.0 type of the same values (in place).

    ``Float64`` becomes ``Real`` and ``Int32`` ``Integer`` (:data:`FMI3_AS_FMI2_TYPES`); other FMI 3.0
    types keep their names (``Float32``, ``Int64``, ``Binary``, ...), which the master refuses by name. An
    FMI 2.0 description, or one already converted, is returned unchanged.

    Parameters
    ----------
    description : fmpy.model_description.ModelDescription

    Returns
    -------
    fmpy.model_description.ModelDescription
        The same object.
    """
    if is_fmi3(description):
        for variable in description.modelVariables:
            variable.type = FMI3_AS_FMI2_TYPES.get(variable.type, variable.type)
    return description


def fmu_type_name(description, variable):
    """The type of ``variable`` as its FMU declares it (``Float64`` in an FMI 3.0 FMU, ``Real`` in FMI 2.0)."""
    return FMI3_TYPE_NAMES.get(variable.type, variable.type) if is_fmi3(description) else variable.type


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
    if description.fmiVersion not in ("2.0", "3.0"):
        problems.append(Problem(where, "fmiModelDescription",
                                f"is FMI {description.fmiVersion}, not FMI 2.0 or 3.0",
                                "use FMI 2.0 or 3.0 co-simulation FMUs"))
    if description.coSimulation is None:
        problems.append(Problem(where, "fmiModelDescription", "has no CoSimulation element",
                                "use a co-simulation FMU"))
    if problems:
        raise InputError(problems)
    return as_exchanged_types(description)
