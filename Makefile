# The two commands of the README: `make demo` (set up + plan a builtin scene) and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.clamber-installed

.PHONY: setup demo test bench clean

$(STAMP): pyproject.toml docs/examples/clamber-example-plugin/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test]"
	$(BIN)/python -m pip install -q -e docs/examples/clamber-example-plugin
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
