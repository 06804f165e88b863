# Two commands on a fresh machine: `make demo` (the main job) and `make test`.
# Each creates .venv and installs the project from pyproject.toml first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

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

clean:
	rm -rf $(VENV) out build dist *.egg-info
