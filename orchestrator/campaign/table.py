"""The campaign's rows and tables: ``cases.jsonl`` (one line per finished case), ``metrics.parquet`` / ``.csv``.

A row has the case's description (id, index, system label, one column per
grid parameter, the seed index and the seeds), its outcome (status, error,
end time [s], wall time [s]) and the metric columns of the case's
application, in that order. The table is rebuilt from the rows sorted by case
index, so the same campaign gives the same table, except ``wall_time_s``,
whatever the worker count, cluster or completion order.
"""

import gzip
import json
import math
import os
from pathlib import Path

from ..errors import InputError, Problem
from .line_table import cut_torn_tail
from ..results.folder import is_partial_name, write_file_atomically

CASES_FILE = "cases.jsonl"
CAMPAIGN_FILE = "campaign.json"
TABLE_PARQUET = "metrics.parquet"
TABLE_CSV = "metrics.csv"
RUNS_DIR = "runs"

#: Status of a case: it ran to the stop time / it ran and failed / its task never returned / Ctrl-C or SIGTERM
#: stopped it. ``--resume`` keeps completed and failed cases and runs the others again.
COMPLETED, FAILED, LOST, INTERRUPTED = "completed", "failed", "lost", "interrupted"
#: The statuses of a case that ``--resume`` counts as done.
DONE_STATUSES = (COMPLETED, FAILED)
#: Columns every row has, before the swept values (``system``, grid columns, seeds) and the metrics.
NON_METRIC_COLUMNS = ("case_id", "case_index", "system", "seed_index", "status", "error", "end_time_s",
                      "wall_time_s")
#: Columns that are allowed to differ between two runs of the same campaign.
NONDETERMINISTIC_COLUMNS = ("wall_time_s",)
#: The outcome columns, after the case's description.
OUTCOME_COLUMNS = ("status", "error", "end_time_s", "wall_time_s")


def case_row(campaign, case, result):
    """The table row of ``case`` from its worker ``result`` (:func:`~.worker.run_case`)."""
    row = {"case_id": case.case_id, "case_index": case.index, "system": campaign.systems[case.system].label}
    for axis, value in zip(campaign.grid, case.grid_values):
        row[axis.label] = value
    if campaign.seeds is not None:
        row["seed_index"] = case.seed_index
        row.update(case.seeds)
    row.update({"status": result["status"], "error": result.get("error"), "end_time_s": result.get("end_time_s"),
                "wall_time_s": round(float(result.get("wall_time_s", math.nan)), 4)})
    row.update(result.get("metrics", {}))
    return row


def write_case_files(out_dir, case, result, row):
    """``OUT/runs/<case id>/``: the case's ``results.csv`` and ``run.json``, and ``metrics.json`` if completed."""
    folder = Path(out_dir) / RUNS_DIR / case.case_id
    folder.mkdir(parents=True, exist_ok=True)
    # Each file replaced whole: a case run again (--resume) never leaves rows of its earlier run in the file.
    (folder / "metrics.json").unlink(missing_ok=True)
    write_file_atomically(folder / "results.csv", gzip.decompress(result["csv_gz"]))
    write_file_atomically(folder / "run.json", result["run_info"])
    if result["status"] == COMPLETED:
        write_file_atomically(folder / "metrics.json", json.dumps(
            {k: v for k, v in row.items() if k not in ("error",)}, indent=2, default=str) + "\n")


class CaseLog:
    """The rows done so far: ``cases.jsonl``, appended and flushed to disk per case.

    Parameters
    ----------
    path : str or Path
    fresh : bool
        Start the file empty (else append to it).
    """

    def __init__(self, path, fresh):
        self.path = Path(path)
        self.rows = {}
        if not fresh:  # a row cut short by a kill must not swallow the next one appended
            cut_torn_tail(self.path)
        self._file = open(self.path, "w" if fresh else "a", encoding="utf-8")

    @staticmethod
    def read(path, cases=None):
        """``{case id: row}`` of a ``cases.jsonl`` (the last line for a case wins).

        The file is untrusted: a line cut off, not JSON or not a row is
        skipped, and so is (with ``cases``, ``{case id: Case}``) a row of no
        case of the campaign or with another case index: such a case is run
        again. Bytes that are not UTF-8 spoil their line only.
        """
        rows = {}
        path = Path(path)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return rows
        for line in data.decode("utf-8", errors="replace").splitlines():
            try:
                row = json.loads(line)
            except ValueError:  # the line an interruption cut short
                continue
            if not isinstance(row, dict) or not all(isinstance(row.get(key), str) for key in ("case_id", "status")):
                continue
            if cases is not None:
                case = cases.get(row["case_id"])
                if case is None or row.get("case_index") != case.index:
                    continue
            rows[row["case_id"]] = row
        return rows

    def add(self, row):
        """Record one row; it is on disk when this returns (an interruption keeps it)."""
        self.rows[row["case_id"]] = row
        self._file.write(json.dumps(row, allow_nan=True) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self):
        self._file.close()


def read_campaign_record(path):
    """``campaign.json`` read as untrusted input: the record, or :class:`InputError` in one line.

    Empty, torn, not UTF-8, not JSON, JSON that is no object or an object
    without a campaign's digest and definition: each is one problem naming the
    file and what to do.
    """
    def refused(what):
        return InputError([Problem("--resume", str(path), f"{what}, not the record of a campaign",
                                   "give the --out of an earlier sweep, another --out, or drop --resume")])

    try:
        data = Path(path).read_bytes()
    except OSError as error:
        raise InputError([Problem("--resume", str(path), f"cannot be read: {error.strerror or error}",
                                  "give a folder you can read, or drop --resume")]) from None
    if not data.strip():
        raise refused("is empty")
    try:
        record = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise refused("is not UTF-8 text") from None
    except ValueError as error:
        raise refused(f"is not JSON ({' '.join(str(error).split())[:80]})") from None
    except RecursionError:
        raise refused("is JSON nested too deeply") from None
    if not isinstance(record, dict):
        raise refused(f"holds a JSON {type(record).__name__}")
    if not isinstance(record.get("digest"), str) or not isinstance(record.get("definition", {}), dict):
        raise refused("holds no campaign digest")
    if not isinstance(record.get("invocations", []), list):
        raise refused("holds invocations that are no list")
    return record


def remove_partial_records(out_dir):
    """Remove the temporary files of records a killed campaign was replacing (``.NAME.PID.partial``)."""
    for path in Path(out_dir).iterdir():
        if is_partial_name(path.name):
            path.unlink(missing_ok=True)


def seed_columns(campaign):
    """``instance.param`` of every seed parameter of any of the campaign's systems."""
    return {f"{a}.{b}" for s in range(len(campaign.systems)) for a, b in campaign.seed_targets(s)}


def build_frame(rows, campaign=None):
    """The table as a pandas DataFrame, sorted by case index, columns in a fixed order.

    Metric columns come in the order they first appear in case order; every
    case of an application gives its metrics in one order, so the table's
    order does not depend on completion order.
    """
    import pandas as pd

    rows = sorted(rows, key=lambda r: r["case_index"])
    columns = []
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    leading = [c for c in ("case_id", "case_index", "system") if c in columns]
    seeds = seed_columns(campaign) if campaign is not None else set()
    if campaign is not None:
        leading += [axis.label for axis in campaign.grid]
        if campaign.seeds is not None:
            leading += ["seed_index"] + sorted(seeds)
    leading += [c for c in OUTCOME_COLUMNS if c in columns]
    metrics = [c for c in columns if c not in leading]
    frame = pd.DataFrame([{c: row.get(c) for c in leading + metrics} for row in rows], columns=leading + metrics)
    for column in frame.columns:
        if column in ("case_id", "system", "status", "error"):
            frame[column] = frame[column].astype(object)
        elif column == "seed_index" or column in seeds:
            frame[column] = frame[column].astype("Int64")
        elif column == "case_index":
            frame[column] = frame[column].astype("int64")
        elif column in metrics or column in ("end_time_s", "wall_time_s"):
            frame[column] = pd.to_numeric(frame[column], errors="coerce").astype("float64")
    return frame.reset_index(drop=True)


def write_tables(frame, out_dir):
    """``metrics.parquet`` and ``metrics.csv`` of ``frame`` into ``out_dir``."""
    import io

    out_dir = Path(out_dir)
    parquet = io.BytesIO()
    frame.to_parquet(parquet, index=False)
    write_file_atomically(out_dir / TABLE_PARQUET, parquet.getvalue())  # each table whole, old or new
    write_file_atomically(out_dir / TABLE_CSV, frame.to_csv(index=False))
