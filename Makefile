# robocage: the two commands a newcomer needs.
#   make demo   set up .venv (if needed) and run the main job on the embedded default -> out/
#   make test   set up or update .venv and run the test suite (every test, as CI does)
# Development: make test-fast (skips @slow), make lint (ruff + mypy), make docs (API reference,
# strict), make wheel-check (wheel in a clean venv), make bench.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test test-fast lint docs schemas wheel wheel-check bench clean venv

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[all,test,dev,docs]"
	$(PY) -m robocage.warmup
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(PY) -m robocage demo --out out

test: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile

test-fast: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile -m "not slow"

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
