# rled-control: the two commands of the README.
#   make demo  — set up .venv, install, run the paper's case 1, write out/
#   make test  — set up .venv with the test extras, lint (ruff), type-check (mypy), pytest
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP_RUN := $(VENV)/.installed-run
STAMP_TEST := $(VENV)/.installed-test
OUT ?= out

.PHONY: demo test lint typecheck pytest install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(STAMP_TEST): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(STAMP_RUN)

install: $(STAMP_RUN)

demo: $(STAMP_RUN)
	$(BIN)/rled-control run configs/paper_case1.yaml --out $(OUT)/paper_case1 --html $(OUT)/paper_case1.html
	@echo "demo: summary, trajectory and figures in $(OUT)/paper_case1/; playback in $(OUT)/paper_case1.html"

lint: $(STAMP_TEST)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

typecheck: $(STAMP_TEST)
	$(BIN)/mypy rled_control

pytest: $(STAMP_TEST)
	$(BIN)/python -m pytest -q

test: lint typecheck pytest

clean:
	rm -rf $(OUT) .pytest_cache .mypy_cache .ruff_cache
