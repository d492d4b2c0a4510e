"""The compiled parts of the master; everything else is in pyproject.toml.

Two extensions, one job each: the step loop (orchestrator/algorithm/: tickloop.c, the stepping, and lockstep.c,
the lockstep between stepping processes, which works on the loop's own slaves and buffers) and the CSV text of
the results (orchestrator/observer/csv_text.c with shortest_double.h), which the observers use without the loop.
"""

from setuptools import Extension, setup

WARNINGS = ["-O2", "-std=c99", "-Wall", "-Wextra", "-Wno-unused-parameter", "-Wno-missing-field-initializers",
            "-Wno-cast-function-type"]

setup(ext_modules=[
    Extension("orchestrator.algorithm.tickloop",
              ["orchestrator/algorithm/tickloop.c", "orchestrator/algorithm/lockstep.c"],
              depends=["orchestrator/algorithm/tickloop.h"], extra_compile_args=WARNINGS),
    Extension("orchestrator.observer.csv_text", ["orchestrator/observer/csv_text.c"],
              depends=["orchestrator/observer/shortest_double.h"], extra_compile_args=WARNINGS),
])
