"""FMI-agnostic run-time model cores of the SeaVis co-simulation.

Every module here is plain Python with numpy only, so that it can run inside an
FMU's resources on any host Python and be tested without FMI. The FMU slave
scripts in ``components/slaves`` are thin wrappers around these cores; each FMU
carries only the modules its script imports (``components/build_fmus.py``).
Build-time design code (linearisation, LQR/PID design, closed-loop design
simulations; scipy, python-control) is in ``seavis_design`` and never shipped.
"""

__version__ = "0.1.0"
