# The two newcomer commands: `make demo` (install + main job) and `make test` (install + test suite).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
PYTEST_ARGS ?=
# where pip gets torch from; empty: pip's configured index (see install)
TORCH_INDEX ?=

.PHONY: install demo test test-fast clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

# torch first and pinned, so the project's install never picks another torch. Which build it is depends on
# the index: the CPU wheel only where the configured pip index serves one (a local index set up so); on the
# stock PyPI index torch==2.13.0 is the CUDA build (several GB). For the CPU wheel from there:
#   make install TORCH_INDEX=https://download.pytorch.org/whl/cpu
install: $(BIN)/python
	$(BIN)/pip install $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX) )torch==2.13.0
	$(BIN)/pip install -e ".[test]"

demo: install
	$(BIN)/quasinav-demo --out results/demo

test: install
	$(BIN)/python -m pytest -n 2 $(PYTEST_ARGS)

test-fast: install
	$(BIN)/python -m pytest -n 2 -m "not slow" $(PYTEST_ARGS)

clean:
	rm -rf $(VENV) .pytest_cache
