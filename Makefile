# The two commands of README.md: `make demo` and `make test`.
# Both create .venv when it is missing and install optiloc with everything it needs.

PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.optiloc-installed
DEMO_DIR ?= demo-output

export MPLBACKEND = Agg

.PHONY: demo test lint typecheck unit bench fuzz integrity design readme clean

$(BIN)/python:
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "optiloc needs Python >= 3.11; set PYTHON=python3.11 (or newer)")'
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	$(BIN)/optiloc compile
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/optiloc demo --out $(DEMO_DIR)

lint: $(STAMP)
	$(BIN)/ruff check src tests tools
	$(BIN)/ruff format --check src tests tools

typecheck: $(STAMP)
	$(BIN)/mypy

# CI (CI set) runs every test; a local `make test` leaves out those marked slow (the demo, the tour,
# README's slow tables): `make test SLOW=1` runs them too.
PYTEST_SELECT = $(if $(or $(CI),$(SLOW)),,-m "not slow")
# one test process per core (pytest-xdist), each long test stolen by an idle worker: on 2 cores the
# suite takes 6.7 min instead of 10
PYTEST_WORKERS ?= auto

# the report's test opens it in a real browser: Debian's chromium, installed once when missing (as root,
# or through sudo)
CHROMIUM ?= /usr/bin/chromium
SUDO = $(if $(filter 0,$(shell id -u)),,sudo)
APT_INSTALL = $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium

$(CHROMIUM):
	@echo "installing Debian's chromium for the report's browser test"
	$(APT_INSTALL) || { $(SUDO) apt-get update -qq && $(APT_INSTALL); }

unit: $(STAMP) $(CHROMIUM)
	$(BIN)/pytest -q -n $(PYTEST_WORKERS) --dist worksteal $(PYTEST_SELECT)

test: lint typecheck unit

bench: $(STAMP)
	$(BIN)/optiloc bench $(if $(wildcard $(BENCH_RUN)),--compare $(BENCH_RUN)) --save $(BENCH_RUN)
	$(BIN)/python tools/readme.py --write bench-solve bench-video bench-tdoa bench-rss bench-sweep

BENCH_RUN = docs/bench/latest.json

# the long fuzz run: mutated input files through every command that reads them (tests/test_fuzz.py
# runs a bounded one); prints the counts per category, format and mutation, exits 1 on a failure
FUZZ_CASES ?= 100000

fuzz: $(STAMP)
	$(BIN)/python tools/fuzz.py --cases $(FUZZ_CASES)

# the integrity Monte Carlo behind README's integrity table: 10^5 epochs a case, about 2.5 hours on 2 cores
INTEGRITY_EPOCHS ?= 100000
INTEGRITY_CASES = aoa:0:reflection aoa:1:reflection aoa:1:random aoa:2:reflection aoa:2:random \
	pose:0:reflection pose:1:reflection pose:1:random pose:2:reflection pose:2:random
integrity: $(STAMP)
	@mkdir -p docs/integrity
	for case in $(INTEGRITY_CASES); do \
		set -- $$(echo $$case | tr : ' '); \
		$(BIN)/optiloc integrity --solver $$1 --blunders $$2 --kind $$3 --epochs $(INTEGRITY_EPOCHS) \
			--seed $$((2 + $$2)) --save docs/integrity/$$1_$$2_$$3.json || exit 1; \
	done
	$(BIN)/python tools/readme.py --write integrity

# the office design behind README's design block: the search and a 1,000-trial check, about 2 minutes
design: $(STAMP)
	@mkdir -p docs/design
	$(BIN)/optiloc design office --save docs/design/office.json
	$(BIN)/python tools/readme.py --write design-office

readme: $(STAMP)
	$(BIN)/python tools/readme.py --write

clean:
	rm -rf $(VENV) $(DEMO_DIR) .mypy_cache .pytest_cache .ruff_cache .hypothesis
