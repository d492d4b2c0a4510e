"""The SeaVis application object: which systems it knows, their metrics, report and commands."""

from ..run.application import GenericApplication
from .icd import REQUIRED_COLUMNS

#: Metrics leave out the first second: the tow-speed ramp, before the controller is on.
SETTLE_TIME = 1.0


def output_columns(system):
    """``instance.connector`` of every output connector the system declares."""
    return {f"{c.name}.{k.name}" for c in system.components for k in c.connectors if k.kind == "output"}


class SeaVisApplication(GenericApplication):
    """SeaVis: segment metrics, the SeaVis report, ``build-ssp`` and ``paper``."""

    name = "seavis"

    def applies_to(self, system):
        return self.applies_to_columns(output_columns(system))

    def applies_to_columns(self, columns):
        return set(REQUIRED_COLUMNS) <= set(columns)

    def metrics(self, series):
        from .metrics import compute_metrics

        return compute_metrics(series, settle_time=SETTLE_TIME)

    def campaign_metrics(self, series):
        from .campaign import case_metrics

        return case_metrics(series, settle_time=SETTLE_TIME)

    def campaign_seed_namespace(self):
        from .campaign import SEED_NAMESPACE

        return SEED_NAMESPACE

    def campaign_column_title(self, column):
        from .campaign import column_title

        return column_title(column)

    def campaign_headline_columns(self, columns):
        from .campaign import headline_columns

        return headline_columns(columns)

    def campaign_column_sections(self, columns):
        from .campaign import column_sections

        return column_sections(columns)

    def write_report(self, path, runs, title=None):
        from .report import write_report

        return write_report(path, runs, title=title)

    def named_systems(self):
        from .scenarios import SCENARIOS, build_system

        return {name: (lambda fmu_dir, name=name: build_system(name, fmu_dir)) for name in SCENARIOS}

    def as_system(self, value, fmu_dir):
        from .scenarios import Scenario, icd_system

        return icd_system(value, fmu_dir) if isinstance(value, Scenario) else value

    def add_commands(self, subparsers):
        from .commands import add_commands

        return add_commands(subparsers)


APPLICATION = SeaVisApplication()
