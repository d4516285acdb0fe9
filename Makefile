# Two entry points do all set-up on a fresh clone:
#   make run    install into .venv, then run the paper's suite (bench run --suite aoi)
#   make test   install into .venv, then lint, type-check and run the tests
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

$(STAMP): pyproject.toml examples/plugin-dwa/pyproject.toml examples/plugin-attack/pyproject.toml examples/plugin-defense/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e ".[test,ray]" -e examples/plugin-dwa -e examples/plugin-attack -e examples/plugin-defense
	touch $(STAMP)

.PHONY: install run test
install: $(STAMP)

run: $(STAMP)
	$(BIN)/bench run --suite aoi

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/pytest -q -n 2  # two processes: most tests wait on subprocesses

.PHONY: docs
docs: $(STAMP)  # rewrite the figures the READMEs quote from the committed runs
	$(BIN)/python tests/docs_figures.py --write
