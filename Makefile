# The two commands of the README: `make demo` (set up + plan a builtin scene) and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.clamber-installed

.PHONY: setup demo test bench clean

# The core and each plugin are separate distributions (docs/packaging.md); one pip call installs them all,
# editable, with the test tools: the suite tests every plugin.
DISTRIBUTIONS := . plugins/clamber_kinematics plugins/clamber_dynamics plugins/clamber_library plugins/clamber_capturability \
                 plugins/clamber_traversability docs/examples/clamber-example-plugin

$(STAMP): $(DISTRIBUTIONS:%=%/pyproject.toml)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test]" $(addprefix -e ,$(filter-out .,$(DISTRIBUTIONS)))
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/clamber plan env=rubble_corridor out=plan.json plot=plan.png time_limit=30
	$(BIN)/clamber validate plan.json

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/clamber bench

clean:
	rm -rf $(VENV) build dist outputs multirun bench-results plan.json plan.png
