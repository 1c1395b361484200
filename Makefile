# Two entry points for a new user (see README.md):
#   make all    set up .venv and run the main job (writes out/report/)
#   make test   set up .venv and run the test suite's default tiers (all but slow)
#   make test TIERS=loop   one tier (unit, loop, graph, slow); TIERS= runs every tier
#   make test-examples   install the example plug-in (examples/pi_controller) and run its tests
PYTHON ?= python3.11
VENV ?= .venv
OUT ?= out/report
TIERS ?= not slow
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

EXAMPLES := examples/pi_controller

.PHONY: all setup test test-examples report clean

all: report

setup: $(STAMP)

$(STAMP): requirements.txt setup.py package.xml dualfuel_ros/control/builtin.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation --use-pep517 -e .
	$(BIN)/python -c "from dualfuel_ros.control.combustion_analysis import warm_kernels; warm_kernels()"
	touch $(STAMP)

report: $(STAMP)
	$(BIN)/dualfuel report --out $(OUT)

test: $(STAMP)
	$(BIN)/python -m pytest -q -m "$(TIERS)" test

test-examples: $(STAMP)
	for ex in $(EXAMPLES); do \
		$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps \
			--no-build-isolation ./$$ex && $(BIN)/python -m pytest -q $$ex/tests || exit 1; \
	done

clean:
	rm -rf $(VENV) out build install log
