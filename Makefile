# Two-command setup (see README):
#   make protocol   create .venv, install, run the main job and print its table
#   make test       create .venv, install with test extras, run the default tests
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: protocol test test-slow bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

protocol: $(STAMP)
	$(BIN)/handover-sim robot --check

test: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q -m slow

bench: $(STAMP)
	$(BIN)/handover-sim robot --bench

clean:
	rm -rf $(VENV) .pytest_cache
