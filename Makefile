# The two commands of the README: `make demo` and `make test`.
# torch is installed first and pinned: an unpinned torch pulls several GB of CUDA wheels.
VENV ?= .venv
PYTHON ?= python3
TORCH_SPEC ?= torch==2.13.0
STAMP := $(VENV)/.installed
# The library sets its own thread limits (activetouch/threads.py), whatever OPENBLAS_NUM_THREADS
# says. constraints.txt pins every other package to the versions the bit-exact tests were
# written against; `make constraints` refreshes it from this venv.
CONSTRAINTS := constraints.txt

.PHONY: demo test lint slow benchmarks clean constraints docs

$(STAMP): pyproject.toml $(CONSTRAINTS)
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet "$(TORCH_SPEC)"
	$(VENV)/bin/pip install --quiet -c $(CONSTRAINTS) -e ".[dev,cluster,gym,docs]"
	touch $(STAMP)

# after upgrading packages in the venv (e.g. pip install -U botorch), record their versions
constraints:
	echo "# pip constraints for make's install; regenerate with: make constraints" > $(CONSTRAINTS).new
	$(VENV)/bin/pip freeze --exclude-editable \
		| grep -v -i -E '^(torch|activetouch)[ =@]' >> $(CONSTRAINTS).new
	mv $(CONSTRAINTS).new $(CONSTRAINTS)

demo: $(STAMP)
	$(VENV)/bin/activetouch demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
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
