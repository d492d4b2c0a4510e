"""The compiled part of the master (orchestrator/algorithm/tickloop.c); everything else is in pyproject.toml."""

from setuptools import Extension, setup

setup(ext_modules=[Extension("orchestrator.algorithm.tickloop", ["orchestrator/algorithm/tickloop.c"],
                             depends=["orchestrator/algorithm/shortest_double.h"],
                             extra_compile_args=["-O2", "-std=c99", "-Wall", "-Wextra", "-Wno-unused-parameter",
                                                 "-Wno-missing-field-initializers", "-Wno-cast-function-type"])])
