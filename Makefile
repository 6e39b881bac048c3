PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
DEMO := data/demo

.PHONY: setup test test-slow test-all lint bench demo clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-dev.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	# pip 23 backtracks for >10 min over hebo's pins; pip 26 resolves the set in <1 min.
	$(PY) -m pip install -q --upgrade "pip>=26"
	$(PY) -m pip install -q -r requirements.txt -r requirements-dev.txt
	$(PY) -m pip install -q --no-deps hebo==0.3.6
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

test: setup
	$(VENV)/bin/ruff check cfplan tests scripts examples
	$(VENV)/bin/pytest -q -m "not slow" -n 2 --dist loadfile

test-slow: setup
	$(VENV)/bin/pytest -q -m slow

test-all: setup
	$(VENV)/bin/pytest -q

lint: setup
	$(VENV)/bin/ruff check cfplan tests scripts examples

bench: setup
	$(PY) scripts/benchmarks/run_all.py

CF := $(VENV)/bin/cfplan
SMOKE := --config configs/smoke.yaml
EX := cfplan/assets/examples

demo: setup
	# afresh each time: an earlier demo's files, made with other settings, would be refused
	rm -rf $(DEMO) && mkdir -p $(DEMO)
	$(CF) gen-scenes --n 8 --seed 0 --out $(DEMO)/train.h5 $(SMOKE)
	$(CF) gen-scenes --n 3 --seed 1 --out $(DEMO)/test.h5 $(SMOKE)
	$(CF) show-scene $(DEMO)/train.h5 --index 0 --out $(DEMO)/scene_0.png
	$(CF) label --scenes $(DEMO)/train.h5 --out $(DEMO)/labels.h5 --evals 16 --batch 8 --workers 2 $(SMOKE)
	$(CF) label --scenes $(DEMO)/test.h5 --out $(DEMO)/test_labels.h5 --evals 16 --batch 8 --workers 2 $(SMOKE)
	$(CF) train --scenes $(DEMO)/train.h5 --labels $(DEMO)/labels.h5 --out $(DEMO)/model.pt --epochs 30 --batch 4 --device cpu $(SMOKE)
	$(CF) tune-fixed --scenes $(DEMO)/train.h5 --out $(DEMO)/fixed.yaml --evals 16 --batch 8 $(SMOKE)
	$(CF) evaluate --scenes $(DEMO)/test.h5 --model $(DEMO)/model.pt --fixed $(DEMO)/fixed.yaml --labels $(DEMO)/test_labels.h5 --out $(DEMO)/report $(SMOKE)
	# the shipped model (models/), as a user gets it: no --model, no --gains
	$(CF) plan --depth $(EX)/depth_0.png --camera $(EX)/camera_0.yaml --candidates 8 --pick first --out $(DEMO)/plan_depth_0 \
	  --goal $$($(PY) -c "import yaml; print(*yaml.safe_load(open('$(EX)/task_0.yaml'))['goal'])") \
	  --start-q $$($(PY) -c "import yaml; print(*yaml.safe_load(open('$(EX)/task_0.yaml'))['start_q'])") \
	  || [ $$? -eq 1 ]  # 1: planned, but unsafe or short of the goal (the line above says which)
	# the closed loop on the shipped recorded stream (examples/stream, scripts/tools/make_stream.py)
	$(CF) run --stream examples/stream --gif --out $(DEMO)/stream_run
	@echo
	@echo "demo outputs in $(DEMO)/:"
	@echo "  scenes      train.h5, test.h5 (picture: scene_0.png)"
	@echo "  labels      labels.h5, test_labels.h5"
	@echo "  checkpoint  model.pt (last epoch: model.last.pt); best fixed gains: fixed.yaml"
	@echo "  report      report/report.md, report/results.h5, report/*.png"
	@echo "  trajectory  plan_depth_0/trajectory.csv, summary.json, trajectory.png"
	@echo "  closed loop stream_run/commands.csv, trajectory.csv, summary.json, map.gif"

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
