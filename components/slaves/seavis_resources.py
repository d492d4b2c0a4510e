"""The import header of every SeaVis slave script: use this FMU's own copy of the shared modules.

pythonfmu runs every FMU of a process in one interpreter and puts each FMU's
``resources/`` first on ``sys.path`` when it instantiates it. Modules that
every FMU carries (``seavis_core``, the slave kit) would still come from the
module cache, i.e. from whichever FMU imported them first: possibly another
build, or an extraction a tool has deleted since. A slave script therefore
starts with::

    from seavis_resources import use_own_copy
    use_own_copy(__file__)

and imports the kit and the cores after it. This module has no state and no
dependencies, so whichever FMU's copy of it is cached does the same thing.
"""

import os
import sys

#: Top-level modules that every SeaVis FMU carries its own copy of.
SHARED_MODULES = ("seavis_core", "seavis_slavekit")


def use_own_copy(script_file):
    """Make the next imports of :data:`SHARED_MODULES` load them from ``script_file``'s folder.

    Parameters
    ----------
    script_file : str
        Path of the calling slave script (its ``__file__``), inside its FMU's ``resources/``.
    """
    folder = os.path.dirname(os.path.abspath(script_file))
    if sys.path[:1] != [folder]:
        sys.path.insert(0, folder)
    for name in [m for m in sys.modules if m.split(".")[0] in SHARED_MODULES]:
        del sys.modules[name]
