# railvib: two commands on a fresh machine.
#   make study   installs railvib into .venv and runs the reference study (results in study/)
#   make test    installs railvib with its test tools and runs the Rust and Python tests
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: install study test bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

install: $(BIN)/python
	$(BIN)/pip install --quiet '.[test]'

study: install
	$(BIN)/railvib study stiffness-step --out study

test: install
	scripts/install-test-browser.sh
	cargo test --quiet -p railvib-core
	$(BIN)/python -m pytest -q -n auto

bench: install
	$(BIN)/python benchmarks/bench.py

clean:
	rm -rf $(VENV) target study
