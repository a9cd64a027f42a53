# selfcal: `make test` runs the test suite, `make audit` writes audit_reports/,
# `make docs` builds the API reference into docs/_build/html.
# Each creates .venv from pyproject.toml when it is missing (or older than pyproject.toml).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.selfcal-installed
# pytest-xdist workers of `make test`: one per core by default
TEST_WORKERS ?= auto

.PHONY: test audit bench codegen check-codegen lint docs clean

# The install goes through uv (from PyPI, into the venv) where it can be had: it resolves the
# same versions as pip and installs them in parallel, about 16 s against pip's 41 s on a fresh
# 2-core machine, bytecode compiled as pip does; pip does it where uv cannot be installed.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	if $(PY) -m pip install --quiet uv; then \
		$(VENV)/bin/uv pip install --quiet --python $(PY) --compile-bytecode -e '.[test]'; \
	else \
		$(PY) -m pip install --quiet --upgrade pip && $(PY) -m pip install --quiet -e '.[test]'; \
	fi
	@# the editable package's own bytecode, once: where PYTHONDONTWRITEBYTECODE is set (as on
	@# these machines) every process would compile it again (0.2 s each: the audit's pool
	@# workers, the tests' command-line runs); a source edited later is compiled in memory as before
	$(PY) -m compileall -q -j 0 selfcal symbolic > /dev/null
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m symbolic.codegen --check
	$(PY) -m ruff check selfcal symbolic tests bench
	@# mypy (one process, about 20 s from a fresh clone) runs beside the suite and is waited for:
	@# either failing fails the target, mypy's report printed after the suite's
	$(PY) -m mypy > $(VENV)/mypy.log 2>&1 & mypy=$$!; \
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadgroup --durations=25; tests=$$?; \
	wait $$mypy; typed=$$?; cat $(VENV)/mypy.log; \
	test $$tests -eq 0 && test $$typed -eq 0

audit: $(STAMP)
	$(PY) -m selfcal audit --out audit_reports

bench: $(STAMP)
	$(PY) bench/run.py
	$(PY) bench/precision.py
	$(PY) bench/kernels.py
	$(PY) bench/chain.py
	$(PY) bench/covariance.py
	$(PY) bench/bundle.py
	$(PY) bench/resampling.py
	$(PY) bench/certified.py
	$(PY) bench/svd.py
	$(PY) bench/audit.py

codegen: $(STAMP)
	$(PY) -m symbolic.codegen

docs: $(STAMP)
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html

lint: $(STAMP)
	$(PY) -m ruff check selfcal symbolic tests bench
	$(PY) -m mypy

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis .mypy_cache .ruff_cache docs/_build
