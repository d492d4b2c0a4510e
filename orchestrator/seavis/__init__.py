"""The SeaVis application on top of the generic master.

Everything that knows the SeaVis system lives in this package: the ICD's
names (:mod:`.icd`), metrics per terrain segment (:mod:`.metrics`), the
SeaVis report (:mod:`.report`), the systems of the paper (:mod:`.scenarios`),
the paper reproduction (:mod:`.paper`) and the campaign metrics. The master
finds :data:`APPLICATION` through the ``orchestrator.applications`` entry
point and uses it for every system whose outputs carry the ICD's columns.
"""

from .application import APPLICATION, SeaVisApplication

__all__ = ["APPLICATION", "SeaVisApplication"]
