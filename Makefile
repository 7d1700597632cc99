# The whole set-up: `make demo` and `make test`. Everything installs into .venv.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup test demo clean

setup: $(STAMP)

# Reinstall only when the project's dependencies change.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,warp]'
	touch $(STAMP)

test: setup
	MUJOCO_GL=egl $(BIN)/python -m pytest

demo: setup
	MUJOCO_GL=egl $(BIN)/decloco demo

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
