# Two commands on a fresh machine: `make demo` (the main job) and `make test`.
# Each creates .venv and installs the project from pyproject.toml first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean clean-cache

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/sea-mujoco reproduce --out out/paper

test: $(STAMP)
	$(BIN)/ruff check sea_mujoco tasks tests scripts
	$(BIN)/ruff format --check sea_mujoco tasks tests scripts
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m pytest -n auto

bench: $(STAMP)
	$(BIN)/sea-mujoco bench --out out/bench.json

# numba's cache=True does not notice when a compiled function in another file changes
# (safety._approach_set keeps the _rows of approach.py it was compiled with).
clean-cache:
	find sea_mujoco -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) out build dist *.egg-info
