# make demo: the demo farm (server + simulated fleet) on http://127.0.0.1:8000
# make test: lint and the whole suite;  make bench: the benchmarks' figures
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export FLEET_VAR_DIR ?= $(CURDIR)/var

.PHONY: demo test bench serve lint clean

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "needs $(PYTHON) (Python 3.11)"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	FLEET_PROFILE=demo $(BIN)/python scripts/demo.py

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports
	FLEET_PROFILE=test $(BIN)/pytest

bench: $(STAMP)
	FLEET_PROFILE=dev $(BIN)/python -m bench

serve: $(STAMP)
	bash deploy/serve.sh

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) var
