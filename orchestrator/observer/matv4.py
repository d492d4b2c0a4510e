"""Results as MAT v4 files in the layout OpenModelica and Dymola write (``results.mat``).

OpenModelica's simulation runtime (``simulation_result_mat4.cpp``) and its
reader (``read_matlab4.c``, used by OMEdit's plot view and ``readSimulationResult``)
define the layout, which Dymola shares ("binTrans", version 1.1). A file is six
MAT v4 matrices, in this order, each a 20-byte header (five little-endian
32-bit integers: type, rows, columns, imaginary flag, name length), the name
with its NUL, then the values column by column:

``Aclass`` (text, 4 × 11)
    the rows ``Atrajectory``, ``1.1``, an empty row and ``binTrans``.
``name`` (text, longest name + 1 × variables)
    one column per variable, NUL-padded: ``time`` first.
``description`` (text, longest + 1 × variables)
    ``"description [unit]"`` as OpenModelica writes it (the description alone
    when there is no unit; time is ``"Simulation time [s]"``).
``dataInfo`` (int32, 4 × variables)
    per variable: the matrix (0 = time, 1 = ``data_1``, 2 = ``data_2``), the
    1-based row in it (negative: the negated alias), interpolation (0,
    linear) and extrapolation (-1 undefined outside the run for time, 0
    constant for the others), as OpenModelica writes them.
``data_1`` (double, 1 × 2)
    the time-invariant values: only time, at the first and the last row recorded.
``data_2`` (double, variables × rows)
    one column per recorded time point (``time`` then every variable), so a
    run appends each block of rows at the end of the file and only the
    column count in ``data_2``'s header (and ``data_1``'s last time) change.

Names and descriptions are UTF-8 bytes, as OpenModelica writes them.
"""

import struct

import numpy as np

#: MAT v4 type codes (little-endian IEEE: the thousands digit is 0).
DOUBLE, INT32, TEXT = 0, 20, 51
#: The Aclass rows of a result file in the OpenModelica/Dymola layout.
ACLASS = ("Atrajectory", "1.1", "", "binTrans")
#: Time's description as OpenModelica writes it.
TIME_DESCRIPTION = "Simulation time [s]"
HEADER = struct.Struct("<5i")
#: The matrices of a result file, in their order.
MATRICES = ("Aclass", "name", "description", "dataInfo", "data_1", "data_2")
_ELEMENT_SIZE = {DOUBLE: 8, INT32: 4, TEXT: 1}


class MatFormatError(ValueError):
    """A file that is not a result in this layout (what is wrong, in a few words)."""


def matrix_header(name, type_code, rows, columns):
    """The header and name of one MAT v4 matrix (``bytes``)."""
    label = name.encode("ascii") + b"\0"
    return HEADER.pack(type_code, rows, columns, 0, len(label)) + label


def text_matrix(name, texts):
    """A text matrix with one NUL-padded column per string (the "binTrans" orientation)."""
    encoded = [text.encode("utf-8") for text in texts]
    width = max(len(text) for text in encoded) + 1
    return matrix_header(name, TEXT, width, len(encoded)) + b"".join(text.ljust(width, b"\0") for text in encoded)


def aclass_matrix():
    """``Aclass``: four rows of 11 characters, stored column by column."""
    rows = [row.encode("ascii").ljust(11, b"\0") for row in ACLASS]
    return matrix_header("Aclass", TEXT, 4, 11) + bytes(rows[i][j] for j in range(11) for i in range(4))


def description_with_unit(description, unit):
    """``"description [unit]"`` as OpenModelica writes a variable's description (no brackets without a unit)."""
    return f"{description} [{unit}]" if unit else description


def header_bytes(columns, start_time):
    """Everything before ``data_2``'s values, for ``columns`` (dicts with name, unit, description; time first).

    Returns
    -------
    bytes, int, int
        The bytes, the offset of ``data_1``'s last time and the offset of
        ``data_2``'s column count (the two numbers a growing file changes).
    """
    names = [column["name"] for column in columns]
    descriptions = [TIME_DESCRIPTION] + [description_with_unit(c.get("description") or "", c.get("unit") or "")
                                         for c in columns[1:]]
    info = np.array([[0, 1, 0, -1]] + [[2, index + 1, 0, 0] for index in range(1, len(columns))], dtype="<i4")
    head = (aclass_matrix() + text_matrix("name", names) + text_matrix("description", descriptions)
            + matrix_header("dataInfo", INT32, 4, len(columns)) + info.tobytes())
    data_1 = matrix_header("data_1", DOUBLE, 1, 2)
    last_time_at = len(head) + len(data_1) + 8
    head += data_1 + np.array([start_time, start_time], dtype="<f8").tobytes()
    count_at = len(head) + 8  # type, rows, then the column count
    return head + matrix_header("data_2", DOUBLE, len(columns), 0), last_time_at, count_at


def _read_matrix_header(handle, offset):
    raw = handle.read(HEADER.size)
    if len(raw) < HEADER.size:
        raise MatFormatError(f"it ends inside a matrix header at byte {offset}")
    type_code, rows, columns, imaginary, name_length = HEADER.unpack(raw)
    if type_code not in _ELEMENT_SIZE or imaginary or rows < 0 or columns < 0 or not 0 < name_length <= 64:
        raise MatFormatError(f"the matrix at byte {offset} is not a little-endian real MAT v4 matrix this layout uses")
    name = handle.read(name_length)
    if len(name) < name_length or name[-1:] != b"\0":
        raise MatFormatError(f"the matrix name at byte {offset} is cut or not NUL-terminated")
    return name[:-1].decode("ascii", "replace"), type_code, rows, columns


def _texts(values, rows, columns):
    table = np.frombuffer(values, dtype=np.uint8).reshape(columns, rows)
    try:
        return [bytes(column).rstrip(b"\0 ").decode("utf-8") for column in table]
    except UnicodeDecodeError:
        raise MatFormatError("a name or description is not UTF-8") from None


def read_layout(path):
    """The names, descriptions and data of a result file in this layout (``binTrans`` only).

    Returns
    -------
    dict
        ``names``, ``descriptions``, ``info`` (int array, variables × 4),
        ``data_1`` (variables of ``data_1`` × 2), and ``data_2`` as
        ``(offset, rows, width)``: ``rows`` time points of ``width`` doubles
        from byte ``offset`` (read them with :func:`read_rows`). Bytes after
        ``data_2`` (a run killed between writing a block and counting it)
        are ignored, as OpenModelica's reader does.

    Raises
    ------
    MatFormatError
    OSError
    """
    found = {}
    with open(path, "rb") as handle:
        for expected in MATRICES:
            offset = handle.tell()
            name, type_code, rows, columns = _read_matrix_header(handle, offset)
            if name != expected:
                raise MatFormatError(f"matrix {name!r} where {expected!r} belongs (not the OpenModelica layout)")
            size = rows * columns * _ELEMENT_SIZE[type_code]
            if expected == "data_2":
                if type_code != DOUBLE:
                    raise MatFormatError("data_2 does not hold doubles")
                found[expected] = (handle.tell(), columns, rows)
                handle.seek(0, 2)
                if handle.tell() - found[expected][0] < size:
                    raise MatFormatError(f"data_2 holds fewer bytes than its header's {columns} rows need")
                break
            values = handle.read(size)
            if len(values) < size:
                raise MatFormatError(f"it ends inside matrix {expected!r}")
            found[expected] = (type_code, rows, columns, values)
    return _interpret(found)


def _interpret(found):
    type_code, rows, columns, values = found["Aclass"]
    table = np.frombuffer(values, dtype=np.uint8).reshape(columns, rows).T if type_code == TEXT else None
    aclass = [bytes(row).rstrip(b"\0 ").decode("ascii", "replace") for row in table] if table is not None else []
    if (type_code, rows, columns) != (TEXT, 4, 11) or aclass[:2] != ["Atrajectory", "1.1"] or aclass[3] != "binTrans":
        raise MatFormatError("its Aclass is not Atrajectory 1.1 binTrans")
    names = _texts(*_text_of(found, "name"))
    descriptions = _texts(*_text_of(found, "description"))
    type_code, rows, columns, values = found["dataInfo"]
    if type_code != INT32 or rows != 4 or columns != len(names) or len(descriptions) != len(names):
        raise MatFormatError("name, description and dataInfo do not describe the same variables")
    info = np.frombuffer(values, dtype="<i4").reshape(columns, 4)
    type_code, rows, columns, values = found["data_1"]
    if type_code != DOUBLE or (rows and columns not in (1, 2)):
        raise MatFormatError("data_1 is not a matrix of doubles with 1 or 2 columns")
    data_1 = np.frombuffer(values, dtype="<f8").reshape(columns, rows).T if rows else np.empty((0, 2))
    return {"names": names, "descriptions": descriptions, "info": info, "data_1": data_1, "data_2": found["data_2"]}


def _text_of(found, name):
    type_code, rows, columns, values = found[name]
    if type_code != TEXT:
        raise MatFormatError(f"{name} is not a text matrix")
    return values, rows, columns


def read_rows(path, layout, first, count):
    """``count`` time points of ``data_2`` from row ``first``: an array of rows × width doubles."""
    offset, rows, width = layout["data_2"]
    count = max(0, min(count, rows - first))
    with open(path, "rb") as handle:
        handle.seek(offset + first * width * 8)
        values = np.fromfile(handle, dtype="<f8", count=count * width)
    return values.reshape(count, width).astype(np.float64, copy=False)


def column_sources(layout):
    """Where each variable's values are: ``[(name, matrix, row, sign)]`` from ``dataInfo`` (time first).

    Raises
    ------
    MatFormatError
        A variable that points outside its matrix.
    """
    width = layout["data_2"][2]
    sources = []
    for name, (matrix, index, _, _) in zip(layout["names"], layout["info"]):
        row = abs(int(index)) - 1
        limit = width if matrix in (0, 2) else len(layout["data_1"])
        if matrix not in (0, 1, 2) or not 0 <= row < limit:
            raise MatFormatError(f"dataInfo of {name!r} points outside data_{2 if matrix != 1 else 1}")
        sources.append((name, 2 if matrix == 0 else int(matrix), row, -1.0 if index < 0 else 1.0))
    return sources
