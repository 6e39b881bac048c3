PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
DEMO := data/demo

.PHONY: setup test test-all lint bench demo clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-dev.txt pyproject.toml
	bash scripts/ensure_system_libs.sh
	$(PYTHON) -m venv $(VENV)
	# pip 23 backtracks for >10 min over hebo's pins; pip 26 resolves the set in <1 min.
	$(PY) -m pip install -q --upgrade "pip>=26"
	$(PY) -m pip install -q -r requirements.txt -r requirements-dev.txt
	$(PY) -m pip install -q --no-deps hebo==0.3.6
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

test: setup
	$(VENV)/bin/ruff check cfplan tests scripts
	$(VENV)/bin/pytest -q -m "not slow"

test-all: setup
	$(VENV)/bin/pytest -q

lint: setup
	$(VENV)/bin/ruff check cfplan tests scripts

bench: setup
	$(PY) scripts/bench_perception.py
	$(PY) scripts/bench_gen_scenes.py
	$(PY) scripts/bench_rollout.py

demo: setup
	mkdir -p $(DEMO)
	$(VENV)/bin/cfplan gen-scenes --n 4 --seed 0 --out $(DEMO)/scenes.h5 --config configs/smoke.yaml
	$(VENV)/bin/cfplan show-scene $(DEMO)/scenes.h5 --index 0 --out $(DEMO)/scene_0.png
	$(VENV)/bin/cfplan plan --scenes $(DEMO)/scenes.h5 --index 0 --out $(DEMO)/plan_0 --config configs/smoke.yaml
	@echo "demo outputs: $(DEMO)/scenes.h5, $(DEMO)/scene_0.png, $(DEMO)/plan_0/"

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
