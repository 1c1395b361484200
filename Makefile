# Two entry points for a new user (see README.md):
#   make all    set up .venv and run the main job (writes out/report/)
#   make test   set up .venv and run the test suite's default tiers (all but slow)
#   make test TIERS=loop   one tier (unit, loop, graph, slow); TIERS= runs every tier
#   make test JOBS=0       in one process (JOBS: pytest-xdist workers, default 3)
#   make test-examples   install the example plug-in (examples/pi_controller) and run its tests
PYTHON ?= python3.11
VENV ?= .venv
OUT ?= out/report
TIERS ?= not slow
# 3 workers on 2 cores: much of the suite waits (node processes starting, real-time and DDS
# waits), and a third worker fills that time (README, Two commands: measured with 2 and 3)
JOBS ?= 3
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
KERNELS := $(VENV)/.kernels

EXAMPLES := examples/pi_controller

.PHONY: all setup test test-examples report clean

all: report

setup: $(KERNELS)

$(STAMP): requirements.txt setup.py package.xml dualfuel_ros/control/builtin.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation --use-pep517 -e .
	touch $(STAMP)

# numba's compiled kernels (cached on disk beside their sources): compiled here, once, after the
# install and after any change of a kernel's source, not in every process of the next run at once
$(KERNELS): $(STAMP) dualfuel_ros/engine/kernel.py dualfuel_ros/control/analysis_kernel.py
	$(BIN)/python -c "from dualfuel_ros.control.combustion_analysis import warm_kernels; warm_kernels()"
	$(BIN)/python -c "from dualfuel_ros.engine import kernel; kernel.kernel_info()"  # plant kernel
	touch $(KERNELS)

report: $(KERNELS)
	$(BIN)/dualfuel report --out $(OUT)

# The tests of TIERS in two passes: all but the serial ones (pytest.ini) on JOBS pytest-xdist
# workers, tests that share a module's run on one worker; then the serial ones (they measure the
# wall clock) alone, collected from the files that mark any. Status 5 (no test selected in a
# pass) is not a failure. Python writes its bytecode caches (__pycache__/) even where the
# environment sets PYTHONDONTWRITEBYTECODE: otherwise every pytest worker and every process a
# test starts (node executables, dualfuel run, dask workers) compiles the package's sources
# again, and every worker rewrites the test modules' asserts again.
ONLY = $(if $(strip $(TIERS)),($(TIERS)) and )
SERIAL_FILES = $(shell grep -l "mark\.serial" test/test_*.py)
PYTEST = env -u PYTHONDONTWRITEBYTECODE $(BIN)/python -m pytest
test: $(KERNELS)
	$(PYTEST) -q -n $(JOBS) --dist loadgroup --no-loadscope-reorder \
		-m "$(ONLY)not serial" test || [ $$? -eq 5 ]
	$(if $(SERIAL_FILES),$(PYTEST) -q -m "$(ONLY)serial" $(SERIAL_FILES) || [ $$? -eq 5 ])

test-examples: $(KERNELS)
	for ex in $(EXAMPLES); do \
		$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps \
			--no-build-isolation ./$$ex && $(BIN)/python -m pytest -q $$ex/tests || exit 1; \
	done

clean:
	rm -rf $(VENV) out build install log
