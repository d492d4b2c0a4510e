"""Applications: what a results folder holds beyond the generic one, for the systems they know.

The master is generic: any SSP system runs and gets ``results.csv``,
``run.json`` and the generic ``report.html`` (:class:`GenericApplication`).
An application adds knowledge of one family of systems: its own metrics
(``metrics.json``, also used by campaigns), its own report, and commands of
its own. It says which systems it applies to; the first installed
application that applies to a system is used for it, and ``run.json`` names it.

Applications are found through the entry-point group
``orchestrator.applications`` (``pyproject.toml``), so the master never
imports one by name.
"""

from importlib.metadata import entry_points

ENTRY_POINT_GROUP = "orchestrator.applications"


class GenericApplication:
    """The default application: generic report, no metrics, no commands of its own.

    Subclass it to make an application; override what the family of systems adds.
    """

    #: Written into ``run.json`` as ``"application"``.
    name = "generic"

    def applies_to(self, system):
        """Whether this application knows ``system`` (an :class:`~orchestrator.model.system.System`)."""
        return True

    def applies_to_columns(self, columns):
        """Whether this application knows a results table with these column names."""
        return True

    def metrics(self, series):
        """Metrics of one run as a JSON-ready dict, or None when the application computes none.

        Parameters
        ----------
        series : dict of ndarray
            ``time`` and one column per ``instance.variable`` (SI).
        """
        return None

    def campaign_metrics(self, series):
        """Flat ``{column: float}`` of one campaign case (default: none beyond the generic ones)."""
        return {}

    def campaign_seed_namespace(self):
        """Namespace of the replicate seeds a campaign derives (:mod:`orchestrator.campaign.seeds`).

        Every derived seed depends on it, so an application keeps its own for good.
        """
        return "orchestrator-campaign"

    def campaign_column_title(self, column):
        """``(title, convert)`` of a campaign metric column for reports (default: the name, values unchanged).

        ``convert`` maps the column's SI values (scalar or array) to the unit the title names.
        """
        return column, lambda value: value

    def campaign_headline_columns(self, columns):
        """The metric columns (of ``columns``, table order) a campaign report leads with (default: the first four)."""
        return list(columns)[:4]

    def campaign_column_sections(self, columns):
        """``[(heading, columns)]``: metric columns a campaign report shows in sections of their own (default: none).

        The columns in neither the headline nor a section are listed as the other metrics.
        """
        return []

    def write_report(self, path, runs, title=None):
        """Write the HTML report of one or more :class:`~orchestrator.results.read.RunData`; return its path."""
        from ..report.generic import write_report

        return write_report(path, runs, title=title)

    def named_systems(self):
        """``{name: build(fmu_dir) -> System}``: systems ``export`` knows by name."""
        return {}

    def as_system(self, value, fmu_dir):
        """``value`` (returned by a user's system function) as a System, or ``value`` unchanged."""
        return value

    def add_commands(self, subparsers):
        """Add this application's subcommands; return ``{name: handler(args) -> exit status}``."""
        return {}


GENERIC = GenericApplication()


def installed_applications():
    """Every application registered under :data:`ENTRY_POINT_GROUP`, in name order."""
    found = []
    for entry in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        found.append(entry.load())
    return found


def application_for(system, applications=None):
    """The first application that applies to ``system``, else :data:`GENERIC`."""
    for application in installed_applications() if applications is None else applications:
        if application.applies_to(system):
            return application
    return GENERIC


def application_named(name, applications=None):
    """The application a ``run.json`` names, else :data:`GENERIC`."""
    for application in installed_applications() if applications is None else applications:
        if application.name == name:
            return application
    return GENERIC
