"""Manipulator: changes applied to a running system (libcosim's ``cosim/manipulator``).

* :mod:`.manipulators` -- the manipulator interface and the scheduled parameter change.
"""
