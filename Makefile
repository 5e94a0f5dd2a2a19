# robocage: the two commands a newcomer needs.
#   make demo   set up .venv (if needed) and run the main job on the embedded default -> out/
#   make test   set up or update .venv and run the test suite without the @slow tests
#               (<= 3 min on 2 cores once installed; the documented snippets are parsed, not run)
#   make test-all  every test, the slow ones too (the documented snippets run as written, the
#               wheel, the strict docs build); CI runs make test, then make test-slow (the rest)
# Development: make lint (ruff + mypy), make docs (API reference, strict), make wheel-check
# (wheel in a clean venv), make bench; make test-fast is make test.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test test-all test-slow test-fast lint docs schemas wheel wheel-check bench clean venv

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[all,test,dev,docs]"
	$(PY) -m robocage.warmup
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(PY) -m robocage demo --out out

# two workers, one test file each at a time (a file's module fixtures are built once)
TEST := $(PY) -m pytest -q -n 2 --dist loadfile

test: $(STAMP)
	$(TEST) -m "not slow"

test-all: $(STAMP)
	$(TEST)

test-slow: $(STAMP)
	$(TEST) -m slow

test-fast: test

lint: $(STAMP)
	$(PY) -m ruff check src tests benchmarks
	$(PY) -m mypy

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --site-dir out/site

# the published copies of the output schemas (the package's copy is the source)
schemas:
	cp src/robocage/schema/*.schema.json docs/schema/

wheel: $(STAMP)
	rm -rf dist && $(PY) -m build --wheel --outdir dist >/dev/null

# build the wheel, install it into a clean venv and run `robocage plan --shape paper:b`
wheel-check: $(STAMP)
	$(PY) -m pytest -q -p no:cacheprovider tests/test_wheel.py

bench: $(STAMP)
	$(PY) -m benchmarks

clean:
	rm -rf out .pytest_cache dist build
