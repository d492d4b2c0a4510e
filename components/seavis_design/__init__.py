"""Build-time design code of the SeaVis co-simulation.

Linearisation, LQR and PID design and tuning, and the closed-loop design
simulations that check them. This package may use scipy and python-control; it
is never shipped in an FMU. What it designs reaches the FMUs only as build
artefacts (the gain tables written by ``components/build_fmus.py``), which the
run-time cores in ``seavis_core`` (numpy only) read.
"""
