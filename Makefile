# Two commands do everything on a fresh machine: `make demo` (the main job) and `make test`.
# Both install the project and its dev tools from the committed lock (uv.lock) into .venv.
PYTHON ?= python3
UV_VERSION := 0.13.15
TOOLS := .tools
UV := $(TOOLS)/bin/uv
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench lock results clean

# uv itself is pinned here; everything else comes from uv.lock (`uv sync --locked` never re-resolves, and stops if pyproject.toml changed without it).
$(UV):
	$(PYTHON) -m venv $(TOOLS)
	$(TOOLS)/bin/pip install --quiet --disable-pip-version-check uv==$(UV_VERSION)

$(STAMP): $(UV) uv.lock pyproject.toml
	UV_PROJECT_ENVIRONMENT=$(VENV) $(UV) sync --locked --extra dev --python $(PYTHON)
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/comc reproduce --quick

lint: $(STAMP)
	$(BIN)/ruff check src tests scripts
	$(BIN)/mypy

test: lint
	$(BIN)/pytest -m "not slow"

bench: $(STAMP)
	$(BIN)/python scripts/bench_planner.py

# Re-resolve every dependency to its newest allowed release, on purpose; commit the new uv.lock.
lock: $(UV)
	$(UV) lock --upgrade

# Rebuild every results folder in dependency order (resumable; `comc regenerate --help`).
results: $(STAMP)
	$(BIN)/comc regenerate

clean:
	rm -rf $(VENV) $(TOOLS) .pytest_cache .mypy_cache .ruff_cache
