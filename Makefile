# SeaVis co-simulation. `make report` sets everything up and runs the headline
# scenario; `make test` sets up and runs the test suite (what CI runs).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PY     := $(BIN)/python
FMU_NAMES := Environment ROTV ROTVReference Sensors Servos LQR PID
FMU_FILES := $(FMU_NAMES:%=fmus/%.fmu)
FMU3_FILES := $(FMU_NAMES:%=fmus3/%.fmu)
CORE_SOURCES := $(wildcard components/seavis_core/*.py components/seavis_core/*.pxd components/seavis_core/data/* components/seavis_design/*.py) components/slaves/seavis_slavekit.py components/slaves/seavis_resources.py components/build_fmus.py

# Packages only the build needs (requirements-build.lock), never an FMU at run time.
BUILD_ONLY := scipy|control|mypy|mypy_extensions|librt|ast_serialize|pathspec|Cython|pythonfmu3

.PHONY: setup fmus ssp fmus3 ssp3 report paper test benchmark lock clean check-pages sanitize

# The exact versions CI used: requirements.lock (run time and tests), requirements-build.lock
# (the build extra: scipy and python-control, for designing the gain tables, and mypy and Cython, which
# compile the hot core modules into the FMUs). `make lock` rewrites both.
setup: $(VENV)/.installed

# setup.py and the C sources: `pip install -e .` compiles the two extensions, the step loop
# (orchestrator/algorithm/tickloop.c, lockstep.c) and the CSV text (orchestrator/observer/csv_text.c with
# shortest_double.h) (gcc and the Python headers).
C_SOURCES := orchestrator/algorithm/tickloop.c orchestrator/algorithm/lockstep.c orchestrator/algorithm/tickloop.h \
             orchestrator/observer/csv_text.c orchestrator/observer/shortest_double.h
$(VENV)/.installed: pyproject.toml requirements.lock setup.py $(C_SOURCES)
	@$(PYTHON) -c "import os, sysconfig; raise SystemExit(not os.path.exists(os.path.join(sysconfig.get_paths()['include'], 'Python.h')))" \
	  && { command -v cc || command -v gcc; } >/dev/null 2>&1 \
	  || { echo "installing a C compiler and the Python headers for orchestrator/algorithm/tickloop.c (apt-get)"; \
	       apt-get update -qq && apt-get install -y -qq gcc libc6-dev python3-dev >/dev/null; }
	@# Ecos (ecospy, a test peer: tests/test_interop_ecos.py) loads Debian's libtbb12.
	@ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12' \
	  || { echo "installing libtbb12 for Ecos (ecospy) (apt-get)"; \
	       apt-get update -qq && apt-get install -y -qq libtbb12 >/dev/null; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -r requirements.lock
	$(BIN)/pip install --quiet --no-deps -e .
	touch $@

$(VENV)/.build-installed: $(VENV)/.installed requirements-build.lock
	$(BIN)/pip install --quiet -r requirements-build.lock
	touch $@

lock: $(VENV)/.build-installed
	$(BIN)/pip freeze --exclude-editable | grep -viE '^($(BUILD_ONLY))==' > requirements.lock
	$(BIN)/pip freeze --exclude-editable | grep -iE '^($(BUILD_ONLY))==' > requirements-build.lock

fmus: $(FMU_FILES) ssp

# FMU_BUILD_OPTIONS=--pure-python builds FMUs without the mypyc-compiled core modules (same results, slower).
FMU_BUILD_OPTIONS ?=
fmus/%.fmu: $(VENV)/.build-installed $(CORE_SOURCES) components/slaves/seavis_*_fmu.py
	$(PY) components/build_fmus.py --dest fmus $(FMU_BUILD_OPTIONS) $*

ssp: $(FMU_FILES)
	$(PY) -m orchestrator build-ssp

# FMI 3.0 builds of the same components (pythonfmu3, components/build_fmus.py --fmi 3) into fmus3/, and the
# systems of ssp/ with them into ssp/fmi3/ (SSP 1.0 archives; their sources are ssp/<name>/'s).
fmus3: $(FMU3_FILES) ssp3

fmus3/%.fmu: $(VENV)/.build-installed $(CORE_SOURCES) components/slaves/seavis_*_fmu.py
	$(PY) components/build_fmus.py --fmi 3 --dest fmus3 $(FMU_BUILD_OPTIONS) $*

ssp3: $(FMU3_FILES)
	$(PY) -m orchestrator build-ssp --fmus fmus3 --ssp-dir ssp/fmi3

report: fmus
	$(PY) -m orchestrator run ssp/ledges.ssp --overwrite

paper: fmus
	$(PY) -m orchestrator paper

test: fmus fmus3
	$(PY) -m pytest

benchmark: fmus
	$(PY) benchmarks/run_benchmarks.py

# The C extensions (the step loop, orchestrator/algorithm/tickloop.c and lockstep.c, and the CSV text,
# orchestrator/observer/csv_text.c) built with AddressSanitizer and UndefinedBehaviorSanitizer into a copy of the
# tree (build/sanitize/, so the work tree's extensions are left alone), where the native-loop, process-split,
# Integer/Boolean exchange, slave-surface and float-text tests run with the sanitizer runtimes preloaded: the test
# process, the stepping processes it forks and the masters its tests start (their working folder is the copy) all
# load the sanitized extensions. Any report ends the run with a non-zero status. Leaks are not checked (CPython's
# own allocations).
SANITIZE_DIR := build/sanitize
SANITIZE_RUNTIMES = $(shell gcc -print-file-name=libasan.so) $(shell gcc -print-file-name=libubsan.so)
SANITIZE_CC = gcc -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined \
  -std=c99 -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers -Wno-cast-function-type -fPIC -shared \
  -I$$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
EXT_SUFFIX = $$($(PY) -c 'import sysconfig; print(sysconfig.get_config_var("EXT_SUFFIX"))')
sanitize: fmus
	rm -rf $(SANITIZE_DIR) && mkdir -p $(SANITIZE_DIR)
	cp -r orchestrator tests components pyproject.toml $(SANITIZE_DIR)/
	ln -s $(CURDIR)/fmus $(CURDIR)/ssp $(SANITIZE_DIR)/
	rm -f $(SANITIZE_DIR)/orchestrator/algorithm/tickloop*.so $(SANITIZE_DIR)/orchestrator/observer/csv_text*.so
	$(SANITIZE_CC) orchestrator/algorithm/tickloop.c orchestrator/algorithm/lockstep.c \
	  -o $(SANITIZE_DIR)/orchestrator/algorithm/tickloop$(EXT_SUFFIX)
	$(SANITIZE_CC) orchestrator/observer/csv_text.c -o $(SANITIZE_DIR)/orchestrator/observer/csv_text$(EXT_SUFFIX)
	cd $(SANITIZE_DIR) && export LD_PRELOAD="$(SANITIZE_RUNTIMES)" ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 \
	  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 && \
	  $(CURDIR)/$(PY) -c 'import sys, orchestrator.algorithm.tickloop as t, orchestrator.observer.csv_text as c; \
	    wrong = [m.__file__ for m in (t, c) if "/$(SANITIZE_DIR)/" not in m.__file__]; \
	    sys.exit("the sanitized extensions are not the ones imported: " + ", ".join(wrong) if wrong else 0)' && \
	  $(CURDIR)/$(PY) -m pytest tests/test_native_loop.py tests/test_process_split.py tests/test_integer_boolean.py \
	    tests/test_slave_surface.py tests/test_float_text.py -q -p no:cacheprovider

# Every page the project writes (run, compare, generic, campaign and paper reports, from real runs into
# build/pages/) rendered in headless Chromium at 1400 px and 390 px and checked: no sideways scrolling, readable
# text, a working viewport tag, links that resolve, no raw JSON null (tests/page_check.py). Installs Debian's
# chromium if it is missing. Screenshots to look at: build/pages/screenshots/.
check-pages: fmus
	command -v chromium >/dev/null 2>&1 || { $(if $(filter 0,$(shell id -u)),,sudo) apt-get update && \
		$(if $(filter 0,$(shell id -u)),,sudo) apt-get install -y --no-install-recommends chromium; }
	$(PY) tests/page_check.py --write build/pages --screenshots build/pages/screenshots

clean:
	rm -rf fmus fmus3 ssp/*.ssp ssp/fmi3 reports build

# Mutation testing (issue 25; not in CI, too slow: CI runs the fixed sample of tests/test_mutant_sample.py):
# mutmut 3 (the version of pyproject's mutation extra) on a copy of HEAD in build/mutation/, never on this work
# tree; results in build/mutation/report.md and results.json, recorded in docs/TESTING.md.
# MUTANTS="servo sensors" picks modules (default: all, see `python tests/mutation_run.py --list`);
# MUTANT_JOBS mutants at once (default 1).
.PHONY: mutants
MUTANTS ?=
MUTANT_JOBS ?= 1
mutants: fmus
	$(BIN)/pip install --quiet 'mutmut==3.10.0'
	$(PY) tests/mutation_run.py --max-children $(MUTANT_JOBS) $(MUTANTS)
