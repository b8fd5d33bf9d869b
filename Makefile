# `make run`, `make test` and `make docs` work on a fresh machine with python3 and make.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
OUT    ?= out
# test processes (pytest-xdist; a module stays in one process, its fixtures built once)
TEST_JOBS ?= 2

.PHONY: run test bench docs install install-test clean clean-numba

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# Stamps re-run the install whenever pyproject.toml changes.
$(VENV)/.installed: pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed

$(VENV)/.installed-docs: pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e '.[docs]'
	touch $@ $(VENV)/.installed

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

run: $(VENV)/.installed
	$(VENV)/bin/robofdc reproduce --scale quick --out $(OUT)/reproduce

# The report test opens the report in headless Chromium (Debian packages).
test: $(VENV)/.installed-test
	sh tools/ensure_chromium.sh || echo "chromium unavailable: the browser test will skip"
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadfile

# The documentation site (mkdocs.yml): docs/*.md, the API reference from the docstrings,
# the tutorials; open site/index.html. --strict: any warning fails the build.
docs: $(VENV)/.installed-docs
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --site-dir site

bench: $(VENV)/.installed-test
	$(PY) bench/run.py

# numba's on-disk caches: numba does not see a change in a function that a cached kernel
# calls, so a checkout updated in place should drop them (make clean-numba)
clean-numba:
	find src bench tests -name '*.nb[ic]' -delete

clean: clean-numba
	rm -rf $(VENV) $(OUT) .pytest_cache site
