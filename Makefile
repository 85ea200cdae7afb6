# The two set-up commands of the README: `make demo` (the main job) and `make test`.
VENV ?= .venv
export MUJOCO_GL ?= egl

$(VENV)/.installed: pyproject.toml scripts/setup.sh
	VENV=$(VENV) bash scripts/setup.sh

.PHONY: demo test lint
demo: $(VENV)/.installed
	$(VENV)/bin/siege-mj demo --out reports/demo

# Two pytest workers (pytest-xdist) on the project's 2-core machines, the longest tests first
# (tests/conftest.py); PYTEST_WORKERS=auto takes every core (each worker holds torch and MuJoCo:
# about 1 GB).
PYTEST_WORKERS ?= 2

test: $(VENV)/.installed
	$(VENV)/bin/python -m pytest -q -n $(PYTEST_WORKERS) --dist worksteal

lint: $(VENV)/.installed
	$(VENV)/bin/ruff format --check . && $(VENV)/bin/ruff check .
