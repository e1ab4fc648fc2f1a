# The two commands of the README: `make demo` and `make test`.
# torch is installed first and pinned: an unpinned torch pulls several GB of CUDA wheels.
VENV ?= .venv
PYTHON ?= python3
TORCH_SPEC ?= torch==2.13.0
STAMP := $(VENV)/.installed
# numpy's OpenBLAS threads fight over a small machine's cores on the simulator's many small
# matrix products (10x slower under load); one thread per process is faster here.
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: demo test lint slow benchmarks clean docs

$(STAMP): pyproject.toml
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet "$(TORCH_SPEC)"
	$(VENV)/bin/pip install --quiet -e ".[dev,gym,docs]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/activetouch demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/python -m pytest

slow: $(STAMP)
	$(VENV)/bin/python -m pytest -m slow

# the API reference and the tutorials as HTML, in build/docs (ignored); warnings are errors
docs: $(STAMP)
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs build/docs

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
