"""Tables kept one record per line (a campaign's ``cases.jsonl``): after an interruption they end in a torn line.

A process killed while appending leaves the last line without its newline.
Reading skips it, but appending after it would glue the next record onto the
torn bytes, and that record would be lost in turn (and its case run twice).
:func:`cut_torn_tail` cuts the file back to the end of its last complete line
before anything is appended.
"""

import os

#: Bytes read at a time while searching backwards for the last newline (any size gives the same cut).
SEARCH_BLOCK = 1 << 16


def cut_torn_tail(path):
    """Cut ``path`` back to the end of its last complete line; return the number of bytes removed (0: none).

    A missing file is left missing.
    """
    try:
        size = os.path.getsize(path)
    except FileNotFoundError:
        return 0
    if size == 0:
        return 0
    with open(path, "r+b") as handle:
        keep = size
        while keep > 0:  # search backwards for the last newline
            start = max(0, keep - SEARCH_BLOCK)
            handle.seek(start)
            block = handle.read(keep - start)
            if keep == size and block.endswith(b"\n"):
                return 0
            newline = block.rfind(b"\n")
            if newline >= 0:
                keep = start + newline + 1
                break
            keep = start
        handle.truncate(keep)
        handle.flush()
        os.fsync(handle.fileno())
    return size - keep
