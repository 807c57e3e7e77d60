# Two-command setup (see README):
#   make protocol   create .venv, install, run the paper protocol (360 trials) and print its report
#   make test       create .venv, install with the test and cluster (Ray) extras, run the default tests
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: protocol test test-slow bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,cluster]'
	touch $(STAMP)

protocol: $(STAMP)
	$(BIN)/handover-sim protocol paper --out runs/paper --workers 2 --resume

test: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q -m slow

bench: $(STAMP)
	$(BIN)/handover-sim bench loop
	$(BIN)/handover-sim robot --bench
	$(BIN)/handover-sim bench policies
	$(BIN)/handover-sim bench protocol
	$(BIN)/handover-sim bench store

clean:
	rm -rf $(VENV) .pytest_cache
