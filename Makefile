# Two-command setup (see README):
#   make protocol   create .venv from the lock file, run the paper protocol (1,200 trials) and print its report
#   make test       create .venv from the lock file, run the default tests
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := requirements/lock.txt
# The lock is compiled by uv; this version of it (a tool, not a dependency of the package).
UV_VERSION := 0.13.15
TOOLS := .cache/tools

.PHONY: protocol test test-slow bench lock drift test-latest browser clean

# Every dependency at the locked version and hash, then the package itself without
# dependencies (so nothing unlocked can slip in). setuptools is in the lock, so the
# editable build needs no download either.
$(STAMP): $(LOCK) pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --require-hashes --no-deps -r $(LOCK)
	$(BIN)/pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

protocol: $(STAMP)
	$(BIN)/handover-sim protocol paper --out runs/paper --workers 2 --resume

test: $(STAMP) browser
	$(BIN)/python -m pytest -n 2 -q

test-slow: $(STAMP) browser
	$(BIN)/python -m pytest -n 2 -q -m slow

# Debian's Chromium for the browser tests (tests/viz/test_browser.py); skipped quietly
# where apt-get is not available or we are not root (the tests then skip with the reason).
browser:
	@if ! command -v chromium >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  echo "installing Debian's chromium for the browser tests"; \
	  (apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	    || echo "could not install chromium: the browser tests will skip, saying so"; \
	fi

bench: $(STAMP)
	$(BIN)/handover-sim bench loop
	$(BIN)/handover-sim robot --bench
	$(BIN)/handover-sim bench policies
	$(BIN)/handover-sim bench protocol
	$(BIN)/handover-sim bench setup
	$(BIN)/handover-sim bench store

# Refresh the lock file from pyproject.toml and requirements/constraints.txt (see
# requirements/README.md for when, and what the commit message must say).
lock:
	$(PYTHON) -m venv $(TOOLS)
	$(TOOLS)/bin/pip install --quiet uv==$(UV_VERSION)
	$(TOOLS)/bin/uv pip compile pyproject.toml --all-extras --universal --python-version 3.11 \
	  --generate-hashes -c requirements/constraints.txt -o $(LOCK)

# The drift report: the newest versions pyproject.toml allows, in a separate
# environment (.venv-latest), run the regression experiment and compare it with the
# reference table recorded in the locked environment. It informs; it does not fail.
drift:
	rm -rf .venv-latest
	$(PYTHON) -m venv .venv-latest
	.venv-latest/bin/pip install --quiet --upgrade --upgrade-strategy eager -e '.[test,train]'
	-.venv-latest/bin/handover-sim reference drift --out runs/drift-latest

test-latest: drift

clean:
	rm -rf $(VENV) .venv-latest .pytest_cache
