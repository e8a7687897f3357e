# Two commands for a new user: `make demo` and `make test`. Both bootstrap everything first.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.solarslam-installed
DEMO_DIR ?= demo_out

.PHONY: setup test demo lint clean

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/install_system_libs.sh
	bash scripts/install_system_libs.sh
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

test: setup
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check slam frontends evaluation scripts tests

demo: setup
	bash scripts/demo.sh $(DEMO_DIR)

clean:
	rm -rf $(VENV) $(DEMO_DIR) build *.egg-info
