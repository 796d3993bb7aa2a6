# The two set-up commands of the README: `make run` and `make test`. Each creates .venv and
# installs what it needs on first use: `make run` the package alone (the main job needs no
# torch, ray or test tools), `make test` also the learning extras, the test and docs tools.
PYTHON ?= python3.11
VENV := .venv
BASE := $(VENV)/.installed-base
ALL := $(VENV)/.installed-all

.PHONY: run test install docs lint clean

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip

# --no-compile: pip byte-compiles every installed file otherwise (drake's and torch's Python
# trees: ~18 s of a 46 s base install measured here); Python compiles what it imports.
$(BASE): pyproject.toml | $(VENV)/bin/python
	$(VENV)/bin/pip install --quiet --no-compile -e .
	touch $(BASE)

$(ALL): pyproject.toml | $(VENV)/bin/python
	$(VENV)/bin/pip install --quiet --no-compile -e ".[rl,mujoco,test,docs]"
	touch $(ALL) $(BASE)

install: $(ALL)

# The main job on the default scenario: TQbot trots 20 s on flat ground (replay, plots and
# metrics under out/walk), and the station's system diagram under out/diagrams.
run: $(BASE)
	$(VENV)/bin/tqbot walk
	$(VENV)/bin/tqbot diagram --out out/diagrams

# The whole test suite (notebooks and the docs build included): one pytest process per core
# at once, each a shard balanced by tests/durations.json (tests/run_shards.py; one process:
# TQBOT_TEST_SHARDS=1 make test).
test: $(ALL)
	LCM_DEFAULT_URL=memq:// $(VENV)/bin/python tests/run_shards.py -q

# The documentation site (Sphinx, MyST, autodoc) under docs/_build/html.
docs: $(ALL)
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs docs/_build/html

lint: $(ALL)
	$(VENV)/bin/ruff check .

clean:
	rm -rf out .pytest_cache docs/_build
