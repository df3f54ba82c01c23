# The two commands of the README work on a machine with nothing but Python:
# every target bootstraps .venv on first use (and again when pyproject.toml changes).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test bench fuzz lint clean

# make fuzz SECONDS=N [TARGET=name ...]: the whole run's time box, and which targets
SECONDS ?= 60
TARGET ?=

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q -e '.[dev,cluster]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/quadgs

test: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/quadgs bench --json bench.json

fuzz: $(STAMP)
	$(BIN)/python -m tools.fuzz --seconds $(SECONDS) $(foreach t,$(TARGET),--target $(t))

lint: $(STAMP)
	$(BIN)/ruff check protocol firmware_sim groundstation tests tools

clean:
	rm -rf $(VENV) build *.egg-info bench.json fuzz-out
