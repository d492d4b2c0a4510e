"""Campaigns: Monte Carlo runs and parameter sweeps of independent co-simulations of any system, on Dask.

A campaign is the product of

* one or more **systems** (the system is one more dimension, so variants of a
  system are compared in one campaign),
* a **grid**: ``instance.param`` → list of values (``--grid``), taken as a
  Cartesian product in the order given,
* **seeds**: ``N`` replicates (``--seeds N``), replicate ``k = 0 … N−1``,

plus fixed overrides (``--param``) applied to every case. Replicate ``k`` sets
every *seed parameter* (``--seed-param``; by default every parameter called
``seed`` of every component whose FMU has one) to a seed derived from the base
seed, ``k`` and the parameter's name (:mod:`.seeds`). Without ``--seeds`` the
seed parameters keep the system's values and each grid point runs once.

Every finished case is one row: its description, its outcome (status, error,
end time, wall time) and the campaign metrics of the system's application
(:meth:`~orchestrator.run.application.GenericApplication.campaign_metrics`; none
for a system no installed application knows). A case that runs and fails is
recorded with status ``failed`` and its error, its metric columns empty
(partial runs stay out of the distributions); a case whose task never came
back (its worker died) is ``lost``, and ``--resume`` retries it.

The modules, one job each:

* :mod:`.definition`: :class:`Campaign` and its cases, checked against the FMUs;
* :mod:`.seeds`: the derived seeds;
* :mod:`.options`: the command-line options (``--grid``, ``--param``, ``--seed-param``);
* :mod:`.worker`: what travels to and runs on a Dask worker;
* :mod:`.table`: rows, ``cases.jsonl`` and the tables;
* :mod:`.engine`: connecting to Dask and :func:`run_campaign`;
* :mod:`.rerun`: the command that repeats one case alone;
* :mod:`.report`: ``report.html`` (imported on its own: it needs matplotlib).

``docs/CLUSTER.md`` describes the command, the outputs and running on a cluster.
"""

from .definition import (Campaign, CampaignSystem, Case, FileDigests, GridAxis, default_out_dir, label_systems,
                         system_digest)
from .engine import (CONNECT_TIMEOUT, DEFAULT_WORKERS, WORKER_TIMEOUT, CampaignResult, connect, run_campaign)
from .options import parse_grid, parse_options, parse_target
from .rerun import format_value, rerun_command
from .seeds import SEED_PARAMETER, derive_seed
from .table import (CAMPAIGN_FILE, CASES_FILE, COMPLETED, FAILED, LOST, NON_METRIC_COLUMNS,
                    NONDETERMINISTIC_COLUMNS, RUNS_DIR, TABLE_CSV, TABLE_PARQUET, build_frame, write_tables)
from .worker import CampaignBundle, execute, make_bundle, materialise, probe_worker, run_case

__all__ = [
    "CAMPAIGN_FILE", "CASES_FILE", "COMPLETED", "CONNECT_TIMEOUT", "DEFAULT_WORKERS", "FAILED", "LOST",
    "NONDETERMINISTIC_COLUMNS", "NON_METRIC_COLUMNS", "RUNS_DIR", "SEED_PARAMETER", "TABLE_CSV", "TABLE_PARQUET",
    "WORKER_TIMEOUT", "Campaign", "CampaignBundle", "CampaignResult", "CampaignSystem", "Case", "FileDigests",
    "GridAxis", "build_frame", "connect", "default_out_dir", "derive_seed", "execute", "format_value",
    "label_systems", "make_bundle", "materialise", "parse_grid", "parse_options", "parse_target", "probe_worker",
    "rerun_command", "run_campaign", "run_case", "system_digest", "write_tables",
]
