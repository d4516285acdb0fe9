# Two entry points do all set-up on a fresh clone:
#   make run    install into .venv, then run the paper's suite (bench run --suite aoi)
#   make test   install into .venv, then lint, type-check, build the docs site, run the tests
#   make arena-check   Planner Arena, in headless Chromium, shows an exported run
#   make lock   re-resolve pyproject.toml's ranges in a fresh venv and rewrite requirements.lock
# The venv is installed from requirements.lock (every package pinned): the environment
# the committed references were made in. pyproject.toml keeps the ranges for other envs.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

LOCAL  := -e ".[test,ray,arena]" -e examples/plugin-dwa -e examples/plugin-attack -e examples/plugin-defense

$(STAMP): requirements.lock pyproject.toml examples/plugin-dwa/pyproject.toml examples/plugin-attack/pyproject.toml examples/plugin-defense/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0  # the CPU build on disk, before anything asks for torch
	$(BIN)/pip install -q -r requirements.lock
	$(BIN)/pip install -q --no-deps $(LOCAL)
	$(BIN)/pip check
	touch $(STAMP)

.PHONY: install run test arena-check lock
install: $(STAMP)

run: $(STAMP)
	$(BIN)/bench run --suite aoi

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict  # any warning fails
	$(BIN)/pytest -q -n 2  # two processes: most tests wait on subprocesses

lock:  # fresh venv, pyproject's ranges resolved today, every version written down
	rm -rf build/lock-venv
	$(PYTHON) -m venv build/lock-venv
	build/lock-venv/bin/pip install -q --upgrade pip
	build/lock-venv/bin/pip install -q torch==2.13.0
	build/lock-venv/bin/pip install -q $(LOCAL)
	{ echo "# The whole environment \`make\` installs (pip install -r requirements.lock); made by"; \
	  echo "# \`make lock\` from pyproject.toml's ranges with $$(build/lock-venv/bin/python -V) on $$(uname -m)."; \
	  echo "# Its SHA-256 is in every run manifest (\`lock\`). torch is the CPU build (+cpu wheels)."; \
	  build/lock-venv/bin/pip freeze --exclude-editable | grep -v '^#'; } > requirements.lock
	rm -rf build/lock-venv

arena-check: $(STAMP)  # Planner Arena in headless Chromium shows an exported run
	$(BIN)/python tests/arena_browser_check.py

.PHONY: docs docs-site
docs-site: $(STAMP)  # the docs site: docs/ -> build/site/, any warning an error
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict
docs: $(STAMP)  # rewrite the figures the READMEs quote from the committed runs
	$(BIN)/python tests/docs_figures.py --write
