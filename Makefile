# The two set-up commands of the README: `make demo` (the main job) and `make test`.
VENV ?= .venv
export MUJOCO_GL ?= egl

$(VENV)/.installed: pyproject.toml scripts/setup.sh
	VENV=$(VENV) bash scripts/setup.sh

.PHONY: demo test lint
demo: $(VENV)/.installed
	$(VENV)/bin/siege-mj demo --out reports/demo

test: $(VENV)/.installed
	$(VENV)/bin/python -m pytest -q

lint: $(VENV)/.installed
	$(VENV)/bin/ruff format --check . && $(VENV)/bin/ruff check .
