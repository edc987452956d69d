# Two entry points on a fresh machine:  `make demo` (main job)  and  `make test` (test suite).
# Both create the virtual environment when it is missing, from the committed lock
# (requirements.txt: every version pinned, resolved for Python 3.11 on Linux x86_64).
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
# CPU machines: torch 2.13.0 (a local CPU wheel here), installed first with the lock as constraints.
# With a (CUDA) torch already in the venv, nothing is reinstalled.
TORCH_SPEC ?= torch==2.13.0
LOCK        = requirements.txt
# pip itself is pinned by the lock too, so that the resolver is the same everywhere.
PIP_SPEC   ?= $(shell grep -E '^pip==' $(LOCK) 2>/dev/null || echo pip)

.PHONY: demo test test-all venv lock lockcheck lint clean

$(VENV)/.installed: pyproject.toml $(LOCK)
	@$(PYTHON) tools/lockcheck.py
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q "$(PIP_SPEC)"
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install -q -c $(LOCK) "$(TORCH_SPEC)"
	$(PY) -m pip install -q -r $(LOCK)
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	$(PY) -m pip check
	touch $@

venv: $(VENV)/.installed

# One line and a failure when requirements.txt was resolved for other dependency tables.
lockcheck:
	@$(PYTHON) tools/lockcheck.py

# Re-resolve every pin from pyproject.toml (newest releases within its ranges), for Python 3.11.
# torch is resolved as TORCH_SPEC gives it but left out of the lock (the rule above installs it).
lock:
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q "$(PIP_SPEC)" "$$(grep -E '^pip-tools==' $(LOCK) 2>/dev/null || echo pip-tools)"
	echo "$(TORCH_SPEC)" > $(VENV)/torch-constraint.txt
	$(PY) -m piptools compile -q --extra dev --allow-unsafe --strip-extras --no-emit-index-url \
	    --no-emit-find-links -c $(VENV)/torch-constraint.txt -o $(VENV)/lock.txt pyproject.toml
	{ echo "# pyproject-deps-sha256: $$($(PYTHON) tools/lockcheck.py --print-hash)"; \
	  echo "# Written by 'make lock'; 'make test' fails when pyproject.toml's dependencies change without it."; \
	  echo "# torch is installed by the Makefile first ($(TORCH_SPEC)), with this file as constraints."; \
	  sed -E -e 's/^(torch==.*)$$/# \1  (installed by the Makefile rule, not from this file)/' \
	      -e 's#$(VENV)/torch-constraint.txt#<TORCH_SPEC>#g' -e '/^namr-rrt @ /,+1d' \
	      -e 's#--output-file=$(VENV)/lock.txt#--output-file=$(LOCK)#' $(VENV)/lock.txt; } > $(LOCK)
	@echo "wrote $(LOCK); run 'make test' in a fresh venv (rm -rf $(VENV)) before committing it"

lint: $(VENV)/.installed
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

demo: $(VENV)/.installed
	$(PY) -m bench experiment=demo

test: lockcheck $(VENV)/.installed
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy plugin bench
	$(PY) -m pytest -q -m "not slow"

test-all: lockcheck $(VENV)/.installed
	$(PY) -m pytest -q

clean:
	rm -rf $(VENV) outputs multirun
