# Two entry points do all set-up on a fresh clone:
#   make run    install into .venv, then run the paper's suite (bench run --suite aoi)
#   make test   install into .venv, then lint, type-check, build the docs site, run the tests
#   make arena-check   Planner Arena, in headless Chromium, shows an exported run
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

$(STAMP): pyproject.toml examples/plugin-dwa/pyproject.toml examples/plugin-attack/pyproject.toml examples/plugin-defense/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e ".[test,ray,arena]" -e examples/plugin-dwa -e examples/plugin-attack -e examples/plugin-defense
	touch $(STAMP)

.PHONY: install run test arena-check
install: $(STAMP)

run: $(STAMP)
	$(BIN)/bench run --suite aoi

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -q
	$(BIN)/pytest -q -n 2  # two processes: most tests wait on subprocesses

arena-check: $(STAMP)  # Planner Arena in headless Chromium shows an exported run
	$(BIN)/python tests/arena_browser_check.py

.PHONY: docs docs-site
docs-site: $(STAMP)  # the docs site: docs/ -> build/site/, any warning an error
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict
docs: $(STAMP)  # rewrite the figures the READMEs quote from the committed runs
	$(BIN)/python tests/docs_figures.py --write
