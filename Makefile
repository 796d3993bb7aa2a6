# The two set-up commands of the README: `make run` and `make test`. Each creates .venv and
# installs what it needs on first use.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: run test install lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -e ".[rl,test]"
	touch $(STAMP)

install: $(STAMP)

# The main job on the default scenario: TQbot trots 20 s on flat ground (replay, plots and
# metrics under out/walk), and the station's system diagram under out/diagrams.
run: $(STAMP)
	$(VENV)/bin/tqbot walk
	$(VENV)/bin/tqbot diagram --out out/diagrams

# The whole test suite (notebooks included).
test: $(STAMP)
	LCM_DEFAULT_URL=memq:// $(VENV)/bin/python -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf out .pytest_cache
