"""FMI-agnostic model cores of the SeaVis co-simulation.

Every module here is plain Python with numpy only, so that it can run inside an
FMU's resources on any host Python and be tested without FMI. The FMU slave
scripts in ``components/slaves`` are thin wrappers around these cores.
"""

__version__ = "0.1.0"
