# seahinf: set-up, main job, tests. Every target creates the virtual environment if needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test oracle lint bench bench-quick clean

PIP := $(BIN)/pip install --quiet --disable-pip-version-check --no-input

$(STAMP): pyproject.toml constraints.txt
	@echo "setting up $(VENV): seahinf and its test tools (pip install -e '.[dev]' at the versions of constraints.txt), once"
	@$(PYTHON) -m venv $(VENV)
	@$(PIP) -c constraints.txt --upgrade pip
	@$(PIP) -c constraints.txt -e '.[dev]'
	@touch $(STAMP)

run: $(STAMP)  ## design and compare the paper's three cases into out/compare/
	$(BIN)/seahinf compare

test: $(STAMP)  ## lint, then the test suite on 2 workers (pytest-xdist; 1.7x faster on 2 cores)
	$(BIN)/ruff check .
	$(BIN)/pytest -n 2

oracle: $(STAMP)  ## the larger seeded oracle families (not part of make test)
	$(BIN)/pytest -n 2 -m oracle

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: $(STAMP)  ## benchmarks (not part of make test), results in benchmarks/results/
	$(BIN)/python benchmarks/run.py

bench-quick: $(STAMP)  ## the speed goals only, small and fast (a smoke check, under a minute)
	$(BIN)/python benchmarks/run.py --quick

clean:
	rm -rf $(VENV) out .pytest_cache
