# Every target creates .venv when it is missing and installs the project into it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# the base install (lip-sync, say, the front end: no torch, scikit-learn or pandas) and, for the tests, all
RUNTIME_STAMP := $(VENV)/.vsynth-runtime
STAMP := $(VENV)/.vsynth-installed
# torch is pinned: on the development machines this version is a CPU build on local disk.
# Elsewhere, see README "Choosing a CPU or CUDA build of torch".
TORCH_SPEC ?= torch==2.13.0

.PHONY: demo test test-fast bench lipsync-model default-model wheel-check clean-venv

$(RUNTIME_STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[speech]"
	touch $(RUNTIME_STAMP)

$(STAMP): $(RUNTIME_STAMP)
	$(PY) -m pip install --quiet "$(TORCH_SPEC)"
	$(PY) -m pip install --quiet -e ".[dev,speech]"
	touch $(STAMP)

# the base install is all the demo needs: the built-in speaker's model is shipped (reports/models)
demo: $(RUNTIME_STAMP)
	$(VENV)/bin/vsynth frontend "Steve collects rare and novel coins."
	mkdir -p out
	$(VENV)/bin/vsynth say "Steve collects rare and novel coins." -o out/demo.mp4 --export out/demo.csv
	@echo "demo: the talking lower face is in out/demo.mp4 (AAM track in out/demo.csv)"

# one worker per core (pytest-xdist), a test file per worker at a time so that each file's fixtures are built once;
# TEST_WORKERS=0 runs everything in this process
TEST_WORKERS ?= auto
test: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --durations=15

# everything but the tests marked slow (end-to-end runs of more than about 1.5 s each)
test-fast: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not slow"

# the shipped lip-sync models (reports/lipsync/models/lipsync-grid-s1 and its live variant -live), rebuilt from GRID speaker s1 (CC BY 4.0)
GRID ?= ../shared/data/grid_s1
lipsync-model: $(STAMP)
	$(PY) -m reports.lipsync.build $(GRID)

# the shipped default model of vsynth say (reports/models/builtin-dnn-ph), retrained on the built-in speaker
default-model: $(STAMP)
	$(PY) -m reports.speaker

# the wheel, installed with the base dependencies alone into a fresh environment outside the tree, runs the
# commands people run (.ci/wheel-check)
wheel-check: $(RUNTIME_STAMP)
	PYTHON=$(PYTHON) .ci/wheel-check

bench: $(STAMP)
	$(PY) bench/run_all.py

clean-venv:
	rm -rf $(VENV)
