# The whole set-up: `make demo` and `make test`. Everything installs into .venv.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup test demo docs clean wheel-check

setup: $(STAMP)

UV := uv==0.13.15
# torch first, by pip: pip reads every find-links and index of its configuration (pip.conf and
# PIP_*), where a local CPU build of the lock's torch lies; uv reads none of pip.conf and could
# fetch the registry's CUDA build instead. Then uv installs the rest of the lock about ten times
# faster than pip would (the same packages); where uv cannot be had or fails, pip installs it.
# No installer compiles bytecode (compiling every file of torch, Ray, MLflow ... took 55 s of a
# 71 s set-up on 2 cores): the last step imports what decloco's commands import, with bytecode
# written even where PYTHONDONTWRITEBYTECODE is set, so no process compiles them again (without
# it, each would: twice the import time), and `make test` writes the rest as the tests import it.
WRITE_BYTECODE := env -u PYTHONDONTWRITEBYTECODE
FIND_LINKS = $(if $(PIP_FIND_LINKS),$(subst $() ,$(comma),$(strip $(PIP_FIND_LINKS))))
comma := ,

# Reinstall only when the project's dependencies change.
$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile -c constraints.txt torch
	( $(BIN)/python -m pip install --quiet --no-compile '$(UV)' && \
	  UV_FIND_LINKS='$(FIND_LINKS)' $(BIN)/uv pip install --quiet -p $(BIN)/python -c constraints.txt \
	    -e '.[test,warp,docs,trackers]' ) || \
	  $(BIN)/python -m pip install --quiet --no-compile -c constraints.txt -e '.[test,warp,docs,trackers]'
	$(WRITE_BYTECODE) $(BIN)/python -c 'import decloco.cli, decloco.api, decloco.evolution.training, decloco.trackers, decloco.reporting.study'
	touch $(STAMP)

# .ci/viewer-deps installs what the viewer's end-to-end test needs, or says in one line why it skips.
# Two workers, one per core, each running whole files (module fixtures are built once); the 10
# slowest tests are listed at the end.
test: setup
	@bash .ci/viewer-deps
	$(WRITE_BYTECODE) MUJOCO_GL=egl $(BIN)/python -m pytest -n 2 --dist loadfile --durations=10

demo: setup
	$(WRITE_BYTECODE) MUJOCO_GL=egl $(BIN)/decloco demo

# The built wheel in a clean venv, with no clone beside it: bodies, evaluate, demo (a few minutes).
wheel-check: setup
	bash .ci/wheel-check

# The manual (mkdocs.yml, docs/) as HTML in site/; any warning (a broken link or anchor) fails it.
docs: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) build site src/*.egg-info .pytest_cache
