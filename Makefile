# rled-control: the two commands of the README.
#   make demo  — set up .venv, install, run the paper's case 1, write out/
#   make test  — set up .venv with the test extras, lint (ruff), type-check (mypy), docs, pytest
#   make docs  — the documentation site (Sphinx, warnings as errors) into docs/_build/html
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP_RUN := $(VENV)/.installed-run
STAMP_TEST := $(VENV)/.installed-test
STAMP_DOCS := $(VENV)/.installed-docs
OUT ?= out
# MathJax for the docs, offline: one file of the npm registry's package, version and hash pinned
MATHJAX_VERSION := 3.2.2
MATHJAX_SHA512 := 06df9249553c7811b6ef30a155ec0e89c62ced7b1db78d2a9b8f94a47c97ee4d3f3bd36588f73ec7bee4d7f144b0fb2328f64626fb5164cd6f3be81e5b43a11b
MATHJAX_TGZ := build/npm/mathjax-$(MATHJAX_VERSION).tgz
MATHJAX_JS := docs/_static/mathjax/tex-svg-full.js
DOCS_OUT := docs/_build/html

.PHONY: demo test lint typecheck pytest docs install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(STAMP_TEST): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(STAMP_RUN) $(STAMP_DOCS)

$(STAMP_DOCS): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $@ $(STAMP_RUN)

$(MATHJAX_TGZ):
	@command -v npm >/dev/null || { echo "make docs: npm is needed to fetch MathJax (Debian: apt-get install npm)" >&2; exit 2; }
	mkdir -p $(@D)
	npm pack --silent --pack-destination $(@D) mathjax@$(MATHJAX_VERSION) >/dev/null
	echo "$(MATHJAX_SHA512)  $@" | sha512sum --check --quiet || { rm -f $@; exit 1; }

$(MATHJAX_JS): $(MATHJAX_TGZ)
	mkdir -p $(@D)
	tar -xzf $< -O package/es5/tex-svg-full.js > $@.part && mv $@.part $@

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

docs: $(STAMP_DOCS) $(MATHJAX_JS)
	$(BIN)/python -m sphinx -W --keep-going -q -j auto -b html docs $(DOCS_OUT)
	@echo "docs: $(DOCS_OUT)/index.html"

test: lint typecheck docs pytest

clean:
	rm -rf $(OUT) .pytest_cache .mypy_cache .ruff_cache docs/_build docs/_generated
